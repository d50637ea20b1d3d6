"""The rate function the integrators call: geometry, then exactly the effects a scene names.

``evaluate_rates`` asks each enabled cell term for (de/da, de/dp) per cell, then turns them and
the junction tensions of the coupling into vertex forces in one scatter pass over the junctions,
with the tension rate of the coupling (zero without it).
"""

from vertex_env._jit import kernel

from ..parameters import MAX_EDGE
from ..geometry import compute_geometry
from . import (AREA, CALL_AREA, CALL_DIRECTORS, CALL_PERIMETER, CALL_SHAPE_TENSION, NEED_SHAPE,
               PERIMETER, SHAPE_TENSION, area, perimeter, shape_tension)


@kernel
def geometry(tissue, pos, geom, work, params, flags):
    """The geometry pass with directors only when an enabled effect needs them."""
    with_shape = (flags & NEED_SHAPE) != 0
    if with_shape:
        work.calls[CALL_DIRECTORS] += 1
    return compute_geometry(tissue, pos, geom, params[MAX_EDGE], with_shape)


@kernel
def cell_terms(tissue, geom, work, params, flags):
    """Per-cell row of ``work.cell_terms``: de/da, de/dp of the enabled elastic terms, and the
    coupling's zeta * director (2 columns): one cache line per cell for the junction pass."""
    use_area = (flags & AREA) != 0
    use_perimeter = (flags & PERIMETER) != 0
    use_tension = (flags & SHAPE_TENSION) != 0
    terms = work.cell_terms
    for c in range(tissue.cell_he.shape[0]):
        da = 0.0
        dp = 0.0
        if use_area:
            a, p = area.cell_coefficients(tissue, geom, params, c)
            da += a
            dp += p
        if use_perimeter:
            a, p = perimeter.cell_coefficients(tissue, geom, params, c)
            da += a
            dp += p
        if use_tension:
            shape_tension.prepare_cell(tissue, geom, c, terms)
        terms[c, 0] = da
        terms[c, 1] = dp


@kernel
def junction_forces(alive, he_cell, he_origin, edge, length, terms, tension, use_tension,
                    inv_tau, force, tension_rate):
    """One pass over the junctions: line tension along, pressure difference across, scattered
    to both ends; and d gamma/dt. Plain arrays, so every load can be hoisted and kept."""
    force[:, :] = 0.0
    for j in range(alive.shape[0]):
        if alive[j] == 0:
            tension_rate[j] = 0.0
            continue
        ex = edge[j, 0]
        ey = edge[j, 1]
        inv = 1.0 / length[j]
        tx = ex * inv
        ty = ey * inv
        left = he_cell[2 * j]
        right = he_cell[2 * j + 1]
        along = terms[left, 1] + terms[right, 1]
        normal = 0.5 * (terms[left, 0] - terms[right, 0])
        if use_tension:
            gamma = tension[j]
            along += gamma
            tension_rate[j] = shape_tension.tension_rate(gamma, terms, left, right, tx, ty, inv_tau)
        else:
            tension_rate[j] = 0.0
        fa_x = along * tx
        fa_y = along * ty
        fn_x = -normal * ey
        fn_y = normal * ex
        va = he_origin[2 * j]
        vb = he_origin[2 * j + 1]
        force[va, 0] += fa_x + fn_x
        force[va, 1] += fa_y + fn_y
        force[vb, 0] += fn_x - fa_x
        force[vb, 1] += fn_y - fa_y


@kernel
def evaluate_rates(tissue, geom, work, params, flags, tension, force, tension_rate):
    """Vertex velocities (``force``, overdamped) and d gamma/dt from the geometry in ``geom``.

    Every term of this model acts through junctions: a cell term reports (de/da, de/dp) per
    cell, the coupling a tension per junction; ``junction_forces`` sums them in one pass.
    """
    use_tension = (flags & SHAPE_TENSION) != 0
    if flags & AREA:
        work.calls[CALL_AREA] += 1
    if flags & PERIMETER:
        work.calls[CALL_PERIMETER] += 1
    if use_tension:
        work.calls[CALL_SHAPE_TENSION] += 1
    cell_terms(tissue, geom, work, params, flags)
    inv_tau = shape_tension.rate_constant(params) if use_tension else 0.0
    junction_forces(tissue.junction_alive, tissue.he_cell, tissue.he_origin, geom.edge,
                    geom.length, work.cell_terms, tension, use_tension, inv_tau, force, tension_rate)


@kernel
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


