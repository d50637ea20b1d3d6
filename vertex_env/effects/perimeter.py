"""Perimeter elasticity: e = k_p sum_c (p_c - p0)^2.

A cell term: it reports de/dp_c = 2 k_p (p_c - p0); each junction then carries the line
tension de/dp_L + de/dp_R of its two cells.
"""
from vertex_env._jit import inline_kernel, kernel

from ..parameters import K_P, P0
from . import Parameter

NAME = "perimeter"
FLAG = 2
NEEDS_SHAPE = False
DESCRIPTION = "perimeter elasticity k_p (p - p0)^2"
PARAMETERS = (
    Parameter("p0", 3.2, P0, low=0.0, low_open=True, doc="target shape index"),
    Parameter("k_p", 0.02, K_P, low=0.0, doc="perimeter modulus"),
)
ENERGY = "passive"


@inline_kernel
def cell_coefficients(tissue, geom, params, c):
    """(de/da_c, de/dp_c) of this term."""
    return 0.0, 2.0 * params[K_P] * (geom.perimeter[c] - params[P0])


@kernel
def energy(tissue, geom, params, tension):
    kp = params[K_P]
    p0 = params[P0]
    e = 0.0
    for c in range(geom.perimeter.shape[0]):
        d = geom.perimeter[c] - p0
        e += kp * d * d
    return e
