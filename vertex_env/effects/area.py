"""Area elasticity: e = sum_c (a_c - 1)^2.

A cell term: it reports de/da_c = 2 (a_c - 1); ``compose`` turns the per-cell derivatives into
vertex forces (junction j between cells L and R pushes both its ends with
``0.5 (de/da_L - de/da_R) (-e_y, e_x)``).
"""
from vertex_env._jit import inline_kernel, kernel

NAME = "area"
FLAG = 1
NEEDS_SHAPE = False
DESCRIPTION = "area elasticity (a - 1)^2"
PARAMETERS = ()
ENERGY = "passive"


@inline_kernel
def cell_coefficients(tissue, geom, params, c):
    """(de/da_c, de/dp_c) of this term."""
    return 2.0 * (geom.area[c] - 1.0), 0.0


@kernel
def energy(tissue, geom, params, tension):
    e = 0.0
    for c in range(geom.area.shape[0]):
        d = geom.area[c] - 1.0
        e += d * d
    return e
