"""The compiled step loop: many steps per call, no Python and no allocation inside.

One step at time t:

1. vertices the last update carried out of the box are wrapped back (edges stay exact through
   the integer shifts);
2. the integrator advances positions and tensions by dt using the enabled effects;
3. geometry of the new positions, which also validates them (finite, every cell of positive
   area, every edge shorter than half the box) and, with the coupling on, the tensions. A state
   that fails is rolled back to the one before the update and the loop stops with a status;
4. the T1 phase (only in scenes with ``t1``), then the geometry of what it changed.

The geometry the next update uses is so always a function of the stored positions (the wrap
comes before it is computed, never between), which is what makes resuming exact.

A step so ends with its T1 phase, and so does a call: the state a call leaves is a tissue (a
junction that shrank through zero in the last update is already collapsed), and the sequence of
operations does not depend on where calls start or end: run(2T) and run(T); run(T) are
bit-identical, and so is save/load in between. (In version-1 checkpoints a step began with its T1
phase; ``Simulation.load`` runs that phase once for such a file, ``finish_step``.) Unless the scene
allows crossings (``Scene.crossings``), a call then checks that every cell is a simple polygon
(``mesh.simplicity``) and stops with ``CROSSING`` if one is not.
"""
from collections import namedtuple

import numpy as np

from vertex_env._jit import inline_kernel, kernel

from .effects import N_CALL_COUNTERS, NEED_SHAPE, SHAPE_TENSION, T1
from .geometry import MAX_SIDES, rebuild_cell_row, refresh_after_events, refresh_fan_rows
from .integrators import ADAPTIVE, EULER, MAX_STAGES, adaptive_update, fixed_rk_update
from .mesh.halfedge import COUNTER_EVENTS, COUNTER_STEP, wrap_vertices
from .mesh.simplicity import self_intersecting_cells
from .motion import NEEDS_WRAP, copy_state
from .parallel import MAX_CHUNKS
from .parameters import (
    ALLOW,
    BAD_EDGE,
    BAD_TENSION,
    BAD_TOPOLOGY,
    CROSSING,
    CROSSINGS,
    INTEGRATOR_SHIFT,
    LOG_FULL,
    MAX_EDGE,
    OK,
    REPAIR,
    TOO_MANY_SIDES,
)
from .passes import (
    contact,
    euler_update,
    evaluate_rates,
    first_non_finite_tension,
    geometry,
    t1_apply,
)

WORK_FIELDS = ("force", "half_force", "tension_rate", "cell_terms", "pos_prev",
               "tension_prev", "saved", "status", "candidates", "touched", "calls", "stage_pos",
               "stage_tension", "k_pos", "k_tension", "chunk_candidates", "chunk_counts",
               "corners", "contact_due", "contact_travel")
Work = namedtuple("Work", WORK_FIELDS)
Work.__doc__ = """Scratch space of the step loop: forces, rates, per-cell force terms, the last
good state (for roll-back),
``status`` = [a vertex left the box], T1 candidates, per-vertex change stamps, and ``calls``,
how many times each effect was evaluated (tests use it to show disabled effects cost nothing),
the stage buffers of the Runge-Kutta schemes, the crossing repair's contact watch
(``corners`` (2, MAX_SIDES), one cell's corners; ``contact_travel``, how far any vertex can
have moved since the work space was fresh; ``contact_due`` (nc), the travel at which each cell
is tested next: zeros test every cell), and ``half_force`` (2 nj, 2), each junction's push on
each of its ends, which the threaded passes gather per vertex, and the per-chunk T1 candidate
lists of the threaded scan."""


def allocate_work(nv: int, nj: int, nc: int, threaded: bool = False) -> Work:
    """Scratch for a tissue of nv vertices, nj junctions, nc cells. The buffers only the threaded
    passes use (``half_force``, the per-chunk candidate lists) are empty unless ``threaded``:
    the same array types, so no second compiled specialisation, and no memory for serial runs."""
    t = 1 if threaded else 0
    work = Work(
        force=np.empty((nv, 2)), half_force=np.empty((2 * nj * t, 2)), tension_rate=np.empty(nj),
        cell_terms=np.empty((nc, 4)), pos_prev=np.empty((nv, 2)), tension_prev=np.empty(nj),
        saved=np.empty(2), status=np.empty(1, np.int64), candidates=np.empty(nj, np.int64),
        touched=np.empty(nv, np.int64), calls=np.empty(N_CALL_COUNTERS, np.int64),
        stage_pos=np.empty((nv, 2)), stage_tension=np.empty(nj),
        k_pos=np.empty((MAX_STAGES, nv, 2)), k_tension=np.empty((MAX_STAGES, nj)),
        chunk_candidates=np.empty(nj * t, np.int64),
        chunk_counts=np.empty(MAX_CHUNKS * t, np.int64),
        corners=np.empty((2, MAX_SIDES)), contact_due=np.empty(nc), contact_travel=np.empty(1),
    )
    reset_work(work)  # the one place that says what a fresh work space holds
    return work


def reset_work(work: Work) -> None:
    """Put ``work``, in place, into the state of a fresh work space (``allocate_work`` uses it):
    zeros, ``status`` = [a vertex may have left the box], no T1 stamps. A restored state then
    steps exactly as a fresh copy of it would (the T1 stamps ``touched`` of another history would
    refuse T1s at the same step numbers, a stale ``status`` would skip the first wrap)."""
    for name in WORK_FIELDS:
        getattr(work, name)[...] = 0
    work.status[...] = 1
    work.touched[...] = -1


@inline_kernel
def validate(tissue, geom, work, params, flags, chunks):
    """Geometry of the current positions; non-OK status if the state is broken."""
    status = geometry(tissue, tissue.pos, geom, work, params, flags, chunks)
    if status == OK and (flags & SHAPE_TENSION):
        j = first_non_finite_tension(tissue.tension, chunks)
        if j >= 0:
            geom.diag[0] = BAD_TENSION
            geom.diag[1] = j
            return BAD_TENSION
    return status


@kernel
def refresh_cell_rows(tissue, geom, first_event):
    """Rebuild the cell-table rows of the cells named by events logged since ``first_event``."""
    for k in range(first_event, min(tissue.counters[COUNTER_EVENTS], tissue.events.shape[0])):
        for col in range(3, 7):
            if not rebuild_cell_row(tissue, geom, np.int64(tissue.events[k, col])):
                geom.diag[1] = np.int64(tissue.events[k, col])
                return False
    return True


@kernel
def rollback(tissue, work):
    copy_state(work.pos_prev, work.tension_prev, tissue.pos, tissue.tension)
    tissue.clock[0] = work.saved[0]
    tissue.counters[COUNTER_STEP] = np.int64(work.saved[1])


@kernel
def advance(tissue, geom, work, params, flags, nsteps, t_end, chunks):
    """Run up to ``nsteps`` steps, stopping at time ``t_end`` (adaptive scheme; fixed-step
    schemes take whole steps and ignore it). Returns (status, steps committed).

    ``chunks``: None for the serial passes, or the number of pieces the threaded passes cut
    each loop into (``Scene.threads`` > 1; ``parallel``), chosen in ``passes``. Same results
    either way."""
    scheme = (flags >> INTEGRATOR_SHIFT) & 15
    log_limit = tissue.events.shape[0] - tissue.pos.shape[0] - 1
    done = 0
    stopped = OK
    # the state a call starts from has had its T1 phase (the last call ended with it)
    status = validate(tissue, geom, work, params, flags, chunks)
    if status != OK:
        return status, 0
    for s in range(nsteps):
        if scheme == ADAPTIVE and tissue.clock[0] >= t_end - 1e-12 * max(1.0, abs(t_end)):
            break
        if work.status[NEEDS_WRAP]:
            wrap_vertices(tissue)
        if scheme == EULER:
            evaluate_rates(tissue, geom, work, params, flags, tissue.tension, work.force,
                           work.tension_rate, chunks)
            euler_update(tissue, work, params, chunks)
        else:
            evaluate_rates(tissue, geom, work, params, flags, tissue.tension, work.k_pos[0],
                           work.k_tension[0], chunks)
            if scheme == ADAPTIVE:
                status = adaptive_update(tissue, geom, work, params, flags, t_end, chunks)
            else:
                status = fixed_rk_update(tissue, geom, work, params, flags, scheme, chunks)
            if status != OK:
                return status, s
        status = validate(tissue, geom, work, params, flags, chunks)
        if status != OK:
            rollback(tissue, work)
            return status, s
        done = s + 1
        status = t1_phase(tissue, geom, work, params, flags, chunks)
        if status != OK:
            return status, done
        if tissue.counters[COUNTER_EVENTS] > log_limit:
            stopped = LOG_FULL
            break
    if done > 0 and params[CROSSINGS] != ALLOW and self_intersecting_cells(
            geom.cell_edges, geom.sides, geom.edge, work.candidates) > 0:
        geom.diag[0] = CROSSING
        geom.diag[1] = work.candidates[0]
        return CROSSING, done
    return stopped, done


@kernel
def finish_step(tissue, geom, work, params, flags, chunks):
    """Geometry, wrap and T1 phase of the current state: what a step of the loop ends with.
    For states written before steps ended so (version-1 checkpoints)."""
    status = validate(tissue, geom, work, params, flags, chunks)
    if status != OK:
        return status
    if work.status[NEEDS_WRAP]:
        wrap_vertices(tissue)
        status = validate(tissue, geom, work, params, flags, chunks)
        if status != OK:
            return status
    return t1_phase(tissue, geom, work, params, flags, chunks)


@inline_kernel
def t1_phase(tissue, geom, work, params, flags, chunks):
    """The T1 phase (scenes with ``t1``) and the geometry of what it changed, then (under
    ``crossings="repair"``) the contact of cells that cross with no junction to collapse
    (``contact.apply``). Returns a status."""
    if flags & T1:
        first_event = tissue.counters[COUNTER_EVENTS]
        changes = t1_apply(tissue, geom, work, params, flags, tissue.pos, chunks)
        if changes < 0:
            return BAD_TOPOLOGY
        if changes > 0:
            if not refresh_cell_rows(tissue, geom, first_event):
                return TOO_MANY_SIDES
            refresh_fan_rows(tissue, geom, first_event)
            status = refresh_after_events(tissue, tissue.pos, geom, first_event,
                                          params[MAX_EDGE], (flags & NEED_SHAPE) != 0)
            if status != OK:
                geom.diag[0] = status
                return status
        if params[CROSSINGS] == REPAIR and \
                contact(tissue, geom, work, params, flags, first_event) < 0:
            return BAD_EDGE
    return OK


@kernel
def state_rates(tissue, geom, work, params, flags, chunks):
    """Forces and tension rates at the current state, without changing it (for the API)."""
    status = geometry(tissue, tissue.pos, geom, work, params, flags, chunks)
    if status != OK:
        return status
    evaluate_rates(tissue, geom, work, params, flags, tissue.tension, work.force,
                   work.tension_rate, chunks)
    return OK
