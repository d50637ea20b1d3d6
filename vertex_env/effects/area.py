"""Area elasticity: e = sum_c (a_c - 1)^2.

Each half-edge e of cell c adds 0.5 * (e_y, -e_x) to dA_c/dr at both its ends, so junction j
between cells A (left of half-edge 2j) and B pushes both its vertices with
``-(a_A - a_B) * (e_y, -e_x)``: one coefficient per junction, normal to it.
"""
from numba import njit


@njit(cache=True)
def add_junction_forces(tissue, geom, params, tension, along, normal):
    """Add this term's coefficient to ``normal`` (force = normal_j * (-e_y, e_x) on both ends)."""
    for j in range(tissue.junction_alive.shape[0]):
        if tissue.junction_alive[j] == 0:
            continue
        a_left = geom.area[tissue.he_cell[2 * j]]
        a_right = geom.area[tissue.he_cell[2 * j + 1]]
        normal[j] += a_left - a_right


@njit(cache=True)
def energy(tissue, geom, params, tension):
    e = 0.0
    for c in range(geom.area.shape[0]):
        d = geom.area[c] - 1.0
        e += d * d
    return e
