"""Shape-tension coupling (the paper's active term).

Junction j carries a tension gamma_j that relaxes towards
``gamma0_j = -(1/2) [zeta_L cos 2theta_L + zeta_R cos 2theta_R]`` with time ``tau``, where theta
is the angle between the junction and a cell's director; the force is ``-gamma_j grad l_j``
(a line tension along the junction). With the director stored as (cos 2psi, sin 2psi) and the
junction's unit vector t, ``cos 2theta = (t_x^2 - t_y^2) cos 2psi + 2 t_x t_y sin 2psi``: no
trigonometry. A director-less cell stores (0, 0) and so contributes nothing.

Per cell it prepares ``zeta_c * director_c`` once, in columns 2 and 3 of the per-cell terms
(see ``compose``), so each junction reads one cache line per cell.
"""
from vertex_env._jit import inline_kernel, kernel

from ..parameters import TAU, ZETA
from . import Parameter

NAME = "shape_tension"
FLAG = 4
NEEDS_SHAPE = True
DESCRIPTION = "junction tensions relaxing to the shape-coupled target (active)"
PARAMETERS = (
    # zeta is per cell (tissue.zeta, Simulation.set_zeta); the scene's value fills every cell
    Parameter("zeta", -0.18, ZETA, doc="activity of every cell"),
    Parameter("tau", 1.0, TAU, low=0.0, low_open=True, doc="relaxation time of the tensions"),
)
ENERGY = "line"


@inline_kernel
def prepare_cell(tissue, geom, c, terms):
    terms[c, 2] = tissue.zeta[c] * geom.director[c, 0]
    terms[c, 3] = tissue.zeta[c] * geom.director[c, 1]


@inline_kernel
def rate_constant(params):
    return 1.0 / params[TAU]


@inline_kernel
def target_tension(zc, zs, tx, ty):
    """gamma0 of a junction with unit vector (tx, ty) between cells whose zeta * director
    columns sum to (zc, zs)."""
    c2 = tx * tx - ty * ty
    s2 = 2.0 * tx * ty
    return -0.5 * (c2 * zc + s2 * zs)


@inline_kernel
def tension_rate(gamma, zc, zs, tx, ty, inv_tau):
    """d gamma_j / dt = -(gamma_j - gamma0_j) / tau."""
    return (target_tension(zc, zs, tx, ty) - gamma) * inv_tau


@inline_kernel
def on_merge(tissue, params, j):
    """A merged junction's slot is free: its tension is 0 until a resolution takes it."""
    tissue.tension[j] = 0.0


@inline_kernel
def on_resolve(tissue, params, k):
    """The junction a resolution creates starts with tension 0."""
    tissue.tension[k] = 0.0


@kernel
def energy(tissue, geom, params, tension):
    """The line-tension sum  sum_j gamma_j l_j  (not a true energy: reported as in Fig. 1c)."""
    e = 0.0
    for j in range(tissue.junction_alive.shape[0]):
        if tissue.junction_alive[j] != 0:
            e += tension[j] * geom.length[j]
    return e
