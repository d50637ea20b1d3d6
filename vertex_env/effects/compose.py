"""The rate function the integrators call: geometry, then exactly the effects a scene names.

``evaluate_rates`` turns the per-junction coefficients of the enabled effects into vertex forces
in one scatter pass, and the tension rate of the shape-tension coupling (zero without it).
"""

from numba import njit

from ..parameters import MAX_EDGE
from ..geometry import compute_geometry
from . import (AREA, CALL_AREA, CALL_DIRECTORS, CALL_PERIMETER, CALL_SHAPE_TENSION, NEED_SHAPE,
               PERIMETER, SHAPE_TENSION, area, perimeter, shape_tension)


@njit(cache=True)
def geometry(tissue, pos, geom, work, params, flags):
    """The geometry pass with directors only when an enabled effect needs them."""
    with_shape = (flags & NEED_SHAPE) != 0
    if with_shape:
        work.calls[CALL_DIRECTORS] += 1
    return compute_geometry(tissue, pos, geom, params[MAX_EDGE], with_shape)


@njit(cache=True)
def scatter_forces(tissue, geom, along, normal, force):
    force[:, :] = 0.0
    for j in range(tissue.junction_alive.shape[0]):
        if tissue.junction_alive[j] == 0:
            continue
        ex = geom.edge[j, 0]
        ey = geom.edge[j, 1]
        inv = 1.0 / geom.length[j]
        fa_x = along[j] * ex * inv
        fa_y = along[j] * ey * inv
        fn_x = -normal[j] * ey
        fn_y = normal[j] * ex
        a = tissue.he_origin[2 * j]
        b = tissue.he_origin[2 * j + 1]
        force[a, 0] += fa_x + fn_x
        force[a, 1] += fa_y + fn_y
        force[b, 0] += fn_x - fa_x
        force[b, 1] += fn_y - fa_y


@njit(cache=True)
def evaluate_rates(tissue, geom, work, params, flags, tension, force, tension_rate):
    """Vertex velocities (``force``, overdamped) and d gamma/dt from the geometry in ``geom``."""
    along = work.along
    normal = work.normal
    along[:] = 0.0
    normal[:] = 0.0
    if flags & AREA:
        work.calls[CALL_AREA] += 1
        area.add_junction_forces(tissue, geom, params, tension, along, normal)
    if flags & PERIMETER:
        work.calls[CALL_PERIMETER] += 1
        perimeter.add_junction_forces(tissue, geom, params, tension, along, normal)
    if flags & SHAPE_TENSION:
        work.calls[CALL_SHAPE_TENSION] += 1
        shape_tension.add_junction_forces(tissue, geom, params, tension, along, normal)
        shape_tension.tension_rate(tissue, geom, params, tension, tension_rate)
    else:
        tension_rate[:] = 0.0
    scatter_forces(tissue, geom, along, normal, force)


@njit(cache=True)
def energies(tissue, geom, params, flags, tension):
    """(passive e_VM of the enabled elastic terms, sum_j gamma_j l_j)."""
    passive = 0.0
    if flags & AREA:
        passive += area.energy(tissue, geom, params, tension)
    if flags & PERIMETER:
        passive += perimeter.energy(tissue, geom, params, tension)
    line = 0.0
    if flags & SHAPE_TENSION:
        line = shape_tension.energy(tissue, geom, params, tension)
    return passive, line


