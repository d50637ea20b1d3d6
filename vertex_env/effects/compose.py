"""The rate function the integrators call: geometry, then exactly the effects a scene names.
Serial, and knows nothing of threads: ``parallel`` runs the block kernels below (``cell_terms``,
``junction_pushes``) on threads, and ``passes`` chooses between the two.

``evaluate_rates`` asks each enabled cell term for (de/da, de/dp) per cell, then turns them and
the junction tensions of the coupling into vertex forces in one scatter pass over the junctions,
with the tension rate of the coupling (zero without it).
"""

from numba import literal_unroll

from vertex_env._jit import inline_kernel, kernel

from ..parameters import MAX_EDGE
from ..geometry import compute_geometry
from . import (AREA, CALL_AREA, CALL_DIRECTORS, CALL_PERIMETER, CALL_SHAPE_TENSION, EFFECTS,
               NEED_SHAPE, PERIMETER, SHAPE_TENSION, shape_tension)


@kernel
def _no_hook(tissue, params, j):
    pass


@kernel
def _no_energy(tissue, geom, params, tension):
    return 0.0


# the registry as compile-time tuples of (bit, kernel): ``literal_unroll`` unrolls each loop
# over them, so an effect whose bit is off costs one test per call (hoisted out of the loops)
CELL_TERMS = tuple((e.FLAG, e.cell_coefficients) for e in EFFECTS
                   if hasattr(e, "cell_coefficients"))
PASSIVE_ENERGIES = tuple((e.FLAG, e.energy) for e in EFFECTS if e.ENERGY == "passive") or (
    (0, _no_energy),)
LINE_ENERGIES = tuple((e.FLAG, e.energy) for e in EFFECTS if e.ENERGY == "line") or (
    (0, _no_energy),)
MERGE_HOOKS = tuple((e.FLAG, e.on_merge) for e in EFFECTS if hasattr(e, "on_merge")) or (
    (0, _no_hook),)
RESOLVE_HOOKS = tuple((e.FLAG, e.on_resolve) for e in EFFECTS if hasattr(e, "on_resolve")) or (
    (0, _no_hook),)


@inline_kernel
def count_geometry(work, flags):
    """Whether the geometry pass computes directors (an enabled effect needs them); counts
    the director passes. Shared by the serial pass below and the threaded one."""
    with_shape = (flags & NEED_SHAPE) != 0
    if with_shape:
        work.calls[CALL_DIRECTORS] += 1
    return with_shape


@inline_kernel
def geometry(tissue, pos, geom, work, params, flags):
    """The geometry pass, with directors only when an enabled effect needs them."""
    with_shape = count_geometry(work, flags)
    return compute_geometry(tissue, pos, geom, params[MAX_EDGE], with_shape)


@kernel
def cell_terms(tissue, geom, work, params, flags, lo, hi):
    """Rows lo..hi-1 of ``work.cell_terms``: de/da, de/dp summed over the enabled cell terms of
    the registry (in its order), and the coupling's zeta * director (2 columns): one cache line
    per cell for the junction pass."""
    use_tension = (flags & SHAPE_TENSION) != 0
    terms = work.cell_terms
    for c in range(lo, hi):
        da = 0.0
        dp = 0.0
        for term in literal_unroll(CELL_TERMS):
            if flags & term[0]:
                a, p = term[1](tissue, geom, params, c)
                da += a
                dp += p
        if use_tension:
            shape_tension.prepare_cell(tissue, geom, c, terms)
        terms[c, 0] = da
        terms[c, 1] = dp


@inline_kernel
def junction_push(ex, ey, length, along, normal, gamma, zc, zs, use_tension, inv_tau):
    """What junction j does to its two ends: a line tension ``along`` (+ gamma with the
    coupling) along it, the pressure difference ``normal`` across it; returns the pushes on its
    origin and on its end and d gamma/dt. Scalars only: a helper taking arrays would make numba
    count references on every call (four times slower)."""
    inv = 1.0 / length
    tx = ex * inv
    ty = ey * inv
    rate = 0.0
    if use_tension:
        along += gamma
        rate = shape_tension.tension_rate(gamma, zc, zs, tx, ty, inv_tau)
    fa_x = along * tx
    fa_y = along * ty
    fn_x = -normal * ey
    fn_y = normal * ex
    return fa_x + fn_x, fa_y + fn_y, fn_x - fa_x, fn_y - fa_y, rate


@kernel
def junction_forces(alive, he_cell, he_origin, edge, length, terms, tension, use_tension,
                    inv_tau, force, tension_rate):
    """One pass over the junctions, scattering each one's pushes to both ends in junction
    order (the threaded gather, ``parallel.gather_forces``, adds them in the same order); and d gamma/dt."""
    force[:, :] = 0.0
    for j in range(alive.shape[0]):
        if alive[j] == 0:
            tension_rate[j] = 0.0
            continue
        left = he_cell[2 * j]
        right = he_cell[2 * j + 1]
        ax, ay, bx, by, rate = junction_push(
            edge[j, 0], edge[j, 1], length[j], terms[left, 1] + terms[right, 1],
            0.5 * (terms[left, 0] - terms[right, 0]), tension[j],
            terms[left, 2] + terms[right, 2], terms[left, 3] + terms[right, 3], use_tension,
            inv_tau)
        tension_rate[j] = rate
        va = he_origin[2 * j]
        vb = he_origin[2 * j + 1]
        force[va, 0] += ax
        force[va, 1] += ay
        force[vb, 0] += bx
        force[vb, 1] += by


@kernel
def junction_pushes(alive, he_cell, edge, length, terms, tension, use_tension, inv_tau,
                    half_force, tension_rate):
    """A block of junctions (slices, see ``geometry.junction_block``): each one's pushes stored
    per half-edge (row 2j on its origin, 2j + 1 on its end) instead of scattered, for the
    threaded gather; and d gamma/dt."""
    for j in range(alive.shape[0]):
        if alive[j] == 0:
            tension_rate[j] = 0.0
            continue
        left = he_cell[2 * j]
        right = he_cell[2 * j + 1]
        ax, ay, bx, by, rate = junction_push(
            edge[j, 0], edge[j, 1], length[j], terms[left, 1] + terms[right, 1],
            0.5 * (terms[left, 0] - terms[right, 0]), tension[j],
            terms[left, 2] + terms[right, 2], terms[left, 3] + terms[right, 3], use_tension,
            inv_tau)
        half_force[2 * j, 0] = ax
        half_force[2 * j, 1] = ay
        half_force[2 * j + 1, 0] = bx
        half_force[2 * j + 1, 1] = by
        tension_rate[j] = rate


@inline_kernel
def count_rates(work, flags):
    """Count one evaluation of each enabled force term (shared with the threaded twin)."""
    if flags & AREA:
        work.calls[CALL_AREA] += 1
    if flags & PERIMETER:
        work.calls[CALL_PERIMETER] += 1
    if flags & SHAPE_TENSION:
        work.calls[CALL_SHAPE_TENSION] += 1


@inline_kernel
def evaluate_rates(tissue, geom, work, params, flags, tension, force, tension_rate):
    """Vertex velocities (``force``, overdamped) and d gamma/dt from the geometry in ``geom``.

    Every term of this model acts through junctions: a cell term reports (de/da, de/dp) per
    cell, the coupling a tension per junction; ``junction_forces`` sums them in one pass.
    """
    use_tension = (flags & SHAPE_TENSION) != 0
    count_rates(work, flags)
    cell_terms(tissue, geom, work, params, flags, 0, tissue.cell_he.shape[0])
    inv_tau = shape_tension.rate_constant(params) if use_tension else 0.0
    junction_forces(tissue.junction_alive, tissue.he_cell, tissue.he_origin, geom.edge,
                    geom.length, work.cell_terms, tension, use_tension, inv_tau, force, tension_rate)


@kernel
def energies(tissue, geom, params, flags, tension):
    """(passive e_VM of the enabled terms, the line-tension sum sum_j gamma_j l_j)."""
    passive = 0.0
    for term in literal_unroll(PASSIVE_ENERGIES):
        if flags & term[0]:
            passive += term[1](tissue, geom, params, tension)
    line = 0.0
    for term in literal_unroll(LINE_ENERGIES):
        if flags & term[0]:
            line += term[1](tissue, geom, params, tension)
    return passive, line


@kernel
def after_merge(tissue, params, flags, j):
    """What a T1 merge of junction ``j`` does to the enabled effects' state (their hooks)."""
    for hook in literal_unroll(MERGE_HOOKS):
        if flags & hook[0]:
            hook[1](tissue, params, j)


@kernel
def after_resolve(tissue, params, flags, k):
    """What the resolution that creates junction ``k`` does to the enabled effects' state."""
    for hook in literal_unroll(RESOLVE_HOOKS):
        if flags & hook[0]:
            hook[1](tissue, params, k)

