"""Shape-tension coupling (the paper's active term).

Junction j carries a tension gamma_j that relaxes towards
``gamma0_j = -(1/2) [zeta_A cos 2theta_A + zeta_B cos 2theta_B]`` with time ``tau``, where theta is
the angle between the junction and a cell's director; the force is ``-gamma_j grad l_j``.
With the director stored as (cos 2psi, sin 2psi) and the junction's unit vector t,
``cos 2theta = (t_x^2 - t_y^2) cos 2psi + 2 t_x t_y sin 2psi``: no trigonometry. A director-less
cell stores (0, 0) and so contributes nothing.
"""
from numba import njit

from ..parameters import TAU


@njit(cache=True)
def add_junction_forces(tissue, geom, params, tension, along, normal):
    """The current tension acts as a line tension along each junction."""
    for j in range(tissue.junction_alive.shape[0]):
        if tissue.junction_alive[j] == 0:
            continue
        along[j] += tension[j]


@njit(cache=True)
def target_tension(tissue, geom, j):
    length = geom.length[j]
    tx = geom.edge[j, 0] / length
    ty = geom.edge[j, 1] / length
    c2 = tx * tx - ty * ty
    s2 = 2.0 * tx * ty
    left = tissue.he_cell[2 * j]
    right = tissue.he_cell[2 * j + 1]
    cos_left = c2 * geom.director[left, 0] + s2 * geom.director[left, 1]
    cos_right = c2 * geom.director[right, 0] + s2 * geom.director[right, 1]
    return -0.5 * (tissue.zeta[left] * cos_left + tissue.zeta[right] * cos_right)


@njit(cache=True)
def tension_rate(tissue, geom, params, tension, rate):
    """d gamma_j / dt = -(gamma_j - gamma0_j) / tau."""
    inv_tau = 1.0 / params[TAU]
    for j in range(tissue.junction_alive.shape[0]):
        if tissue.junction_alive[j] == 0:
            rate[j] = 0.0
            continue
        rate[j] = (target_tension(tissue, geom, j) - tension[j]) * inv_tau


@njit(cache=True)
def energy(tissue, geom, params, tension):
    """The line-tension sum  sum_j gamma_j l_j  (not a true energy: reported as in Fig. 1c)."""
    e = 0.0
    for j in range(tissue.junction_alive.shape[0]):
        if tissue.junction_alive[j] != 0:
            e += tension[j] * geom.length[j]
    return e
