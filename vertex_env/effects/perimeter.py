"""Perimeter elasticity: e = k_p sum_c (p_c - p0)^2.

Junction j lies on the perimeters of its two cells, so it acts as a line tension
``2 k_p (p_A - p0) + 2 k_p (p_B - p0)`` along itself.
"""
from numba import njit

from ..parameters import K_P, P0


@njit(cache=True)
def add_junction_forces(tissue, geom, params, tension, along, normal):
    """Add this term's line tension to ``along`` (force = along_j * t on the origin, -t on the end)."""
    kp2 = 2.0 * params[K_P]
    p0 = params[P0]
    for j in range(tissue.junction_alive.shape[0]):
        if tissue.junction_alive[j] == 0:
            continue
        p_left = geom.perimeter[tissue.he_cell[2 * j]]
        p_right = geom.perimeter[tissue.he_cell[2 * j + 1]]
        along[j] += kp2 * (p_left + p_right - 2.0 * p0)


@njit(cache=True)
def energy(tissue, geom, params, tension):
    kp = params[K_P]
    p0 = params[P0]
    e = 0.0
    for c in range(geom.perimeter.shape[0]):
        d = geom.perimeter[c] - p0
        e += kp * d * d
    return e
