"""Multi-threaded passes over one tissue (``Scene(threads=N)``), bit-identical to the serial ones.

Every pass splits its elements into contiguous chunks, one or more per thread, and runs the
serial kernel's own loop (``geometry.junction_block``, ``geometry.cells_geometry``,
``compose.cell_terms``, ``motion.move_vertices``) on each, given slices so that its loop starts
at 0: the same code computes every number, so the results cannot
differ. The one pass that sums into shared entries, the vertex forces, becomes a gather: each
junction stores its two pushes (``compose.junction_pushes``), then each vertex adds those of its
own junctions in increasing junction order (the sorted rows of ``Geometry.vertex_fans``), the
order in which the serial scatter adds them.
Failures are only counted here; when one is found the serial pass is rerun, so the status and
the offender it names are those of a serial run.

The T1 phase changes topology serially, in a fixed order; only its scan for candidates runs
on threads (``scan_chunks``, in ``t1_apply``).

A layer above the physics: it imports geometry, the effects, T1 and the Euler block kernels and
none of them imports it; ``passes`` chooses between it and the serial kernels. ``Simulation``
sets the number
of numba threads around each call; batches of replicas run the serial passes (they are
parallel over replicas instead).
"""
import numpy as np
from numba import prange

from vertex_env._jit import kernel, parallel_kernel

from . import t1
from .effects import CALL_T1_SCAN, SHAPE_TENSION, shape_tension
from .effects.compose import cell_terms, junction_pushes
from .geometry import cell_geometry, cells_geometry, junction_block, junction_geometry
from .mesh.halfedge import COUNTER_HOLDS
from .motion import finish_euler, move_tensions, move_vertices
from .parameters import COLLAPSE, CROSSINGS, DT, L0, OK, REPAIR
from .t1 import insert_by_length, scan_candidates

MAX_CHUNKS = 256  # size of Work.chunk_counts


@kernel
def chunk_bounds(n, k, chunks):
    return (k * n) // chunks, ((k + 1) * n) // chunks


@kernel
def n_chunks(n, chunks):
    """Pieces per loop: ``chunks`` (two per thread of the scene, passed down the step loop;
    ``numba.get_num_threads()`` inside a kernel would stop it from being cached), at most
    ``MAX_CHUNKS`` and never more than the elements."""
    return max(1, min(n, MAX_CHUNKS, chunks))


@parallel_kernel
def junction_chunks(alive, he_origin, he_shift, box, pos, edge, length, max_edge, chunks):
    """Edge vectors and lengths of every junction; returns how many chunks met a broken one."""
    n = alive.shape[0]
    bad = 0
    for k in prange(chunks):
        lo, hi = chunk_bounds(n, k, chunks)
        if junction_block(alive[lo:hi], he_origin[2 * lo:2 * hi], he_shift[2 * lo:2 * hi], box,
                          pos, edge[lo:hi], length[lo:hi], max_edge) >= 0:
            bad += 1
    return bad


@parallel_kernel
def cell_chunks(tissue, pos, geom, with_shape, chunks):
    """Every cell's geometry (and director); returns how many chunks met an inverted cell."""
    n = geom.all_cells.shape[0]
    chunks = n_chunks(n, chunks)
    bad = 0
    for k in prange(chunks):
        lo, hi = chunk_bounds(n, k, chunks)
        if cells_geometry(tissue, pos, geom, with_shape, geom.all_cells[lo:hi], hi - lo) != OK:
            bad += 1
    return bad


@kernel
def compute_geometry(tissue, pos, geom, max_edge, with_shape, chunks):
    """``geometry.compute_geometry`` on threads (same results, same status and diag)."""
    geom.diag[0] = OK
    if junction_chunks(tissue.junction_alive, tissue.he_origin, tissue.he_shift, tissue.box, pos,
                       geom.edge, geom.length, max_edge,
                       n_chunks(tissue.junction_alive.shape[0], chunks)) > 0:
        status = junction_geometry(tissue, pos, geom, max_edge)  # names the first one
        geom.diag[0] = status
        return status
    if cell_chunks(tissue, pos, geom, with_shape, chunks) > 0:
        status = cell_geometry(tissue, pos, geom, with_shape)
        geom.diag[0] = status
        return status
    return OK


@parallel_kernel
def cell_term_chunks(tissue, geom, work, params, flags, chunks):
    n = tissue.cell_he.shape[0]
    chunks = n_chunks(n, chunks)
    for k in prange(chunks):
        lo, hi = chunk_bounds(n, k, chunks)
        cell_terms(tissue, geom, work, params, flags, lo, hi)


@parallel_kernel
def push_chunks(alive, he_cell, edge, length, terms, tension, use_tension, inv_tau, half_force,
                tension_rate, chunks):
    n = alive.shape[0]
    for k in prange(chunks):
        lo, hi = chunk_bounds(n, k, chunks)
        junction_pushes(alive[lo:hi], he_cell[2 * lo:2 * hi], edge[lo:hi], length[lo:hi], terms,
                        tension[lo:hi], use_tension, inv_tau, half_force[2 * lo:2 * hi],
                        tension_rate[lo:hi])


@parallel_kernel
def gather_forces(vertex_he, he_prev, fans, half_force, force):
    """force[v] = the pushes of v's out-going half-edges, added in increasing index order (the
    sorted rows of the vertex table), the order in which the serial scatter adds them."""
    big = np.int64(1) << 62
    for v in prange(vertex_he.shape[0]):
        fx = 0.0
        fy = 0.0
        h0 = vertex_he[v]
        if h0 >= 0 and fans[v, 0] != -2:
            for k in range(4):
                h = fans[v, k]
                if h < 0:
                    break
                fx += half_force[h, 0]
                fy += half_force[h, 1]
        elif h0 >= 0:  # more than four half-edges (not a valid tissue): walk the fan in order
            last = -1
            while True:
                best = big
                h = h0
                while True:
                    if last < h < best:
                        best = h
                    h = he_prev[h] ^ 1
                    if h == h0:
                        break
                if best == big:
                    break
                fx += half_force[best, 0]
                fy += half_force[best, 1]
                last = best
        force[v, 0] = fx
        force[v, 1] = fy


@parallel_kernel
def scan_lists(alive, lengths, prev_length, l0, lists, counts, chunks, tissue, edge):
    """``t1.scan_candidates`` on each chunk: chunk k's candidates (local indices, sorted) in
    ``lists[lo:hi]``, their number in ``counts[k]``. Each thread scans the junctions whose
    lengths it has just computed: read from the other core, they cost more than the scan."""
    n = alive.shape[0]
    for k in prange(chunks):
        lo, hi = chunk_bounds(n, k, chunks)
        counts[k] = scan_candidates(alive[lo:hi], lengths[lo:hi], prev_length[lo:hi], l0,
                                    lists[lo:hi], tissue, edge, lo)


@kernel
def scan_chunks(alive, lengths, prev_length, l0, lists, counts, cand, chunks, tissue, edge):
    """The T1 candidates of all junctions, sorted as ``t1.scan_candidates`` sorts them: the
    chunks' sorted lists merged in chunk order by the same stable insertion (ties by index)."""
    scan_lists(alive, lengths, prev_length, l0, lists, counts, chunks, tissue, edge)
    n_all = alive.shape[0]
    total = 0
    for k in range(chunks):
        lo, hi = chunk_bounds(n_all, k, chunks)
        for i in range(counts[k]):
            insert_by_length(cand, total, lo + lists[lo + i], lengths)
            total += 1
    return total


@kernel
def evaluate_rates(tissue, geom, work, params, flags, tension, force, tension_rate, chunks):
    """``compose.evaluate_rates`` on threads (the caller counts the calls,
    ``compose.count_rates``)."""
    use_tension = (flags & SHAPE_TENSION) != 0
    cell_term_chunks(tissue, geom, work, params, flags, chunks)
    inv_tau = shape_tension.rate_constant(params) if use_tension else 0.0
    push_chunks(tissue.junction_alive, tissue.he_cell, geom.edge, geom.length, work.cell_terms,
                tension, use_tension, inv_tau, work.half_force, tension_rate,
                n_chunks(tissue.junction_alive.shape[0], chunks))
    gather_forces(tissue.vertex_he, tissue.he_prev, geom.vertex_fans, work.half_force, force)


@parallel_kernel
def count_non_finite(values):
    bad = 0
    for j in prange(values.shape[0]):
        if not np.isfinite(values[j]):
            bad += 1
    return bad


@parallel_kernel
def euler_moves(pos, prev, force, tension, tension_prev, rate, dt, lx, ly, chunks):
    """Both Euler moves in one threaded region; returns how many vertices left the box."""
    nv = pos.shape[0]
    nj = tension.shape[0]
    outside = 0
    for k in prange(chunks):
        lo, hi = chunk_bounds(nv, k, chunks)
        outside += move_vertices(pos[lo:hi], prev[lo:hi], force[lo:hi], dt, lx, ly)
        lo, hi = chunk_bounds(nj, k, chunks)
        move_tensions(tension[lo:hi], tension_prev[lo:hi], rate[lo:hi], dt)
    return outside


@kernel
def euler_update(tissue, work, params, chunks):
    """``motion.euler_update`` on threads: the same arithmetic, same result."""
    dt = params[DT]
    outside = euler_moves(tissue.pos, work.pos_prev, work.force, tissue.tension,
                          work.tension_prev, work.tension_rate, dt, tissue.box[0],
                          tissue.box[1], n_chunks(tissue.pos.shape[0], chunks))
    finish_euler(tissue, work, dt, outside)


@kernel
def t1_apply(tissue, geom, work, params, flags, pos, chunks):
    """``t1.apply`` with the candidate scan on threads (``scan_chunks``, the same list); steps
    1 and 3 only when they have something to do, as there."""
    changes = 0
    if tissue.counters[COUNTER_HOLDS] > 0:
        changes = t1.resolve_due(tissue, geom, work, params, flags, pos)
        if changes < 0:
            return -1
    if params[CROSSINGS] == REPAIR:
        changes += t1.repair_inversions(tissue, geom, work, params, flags, pos)
    work.calls[CALL_T1_SCAN] += 1
    n = scan_chunks(tissue.junction_alive, geom.length, tissue.prev_length, params[L0],
                    work.chunk_candidates, work.chunk_counts, work.candidates,
                    n_chunks(tissue.junction_alive.shape[0], chunks), tissue, geom.edge)
    if n > 0 or params[CROSSINGS] == COLLAPSE:
        changes += t1.merge_candidates(tissue, geom, work, params, flags, n)
    return changes
