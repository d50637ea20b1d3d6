"""The tissue as flat arrays: a half-edge table on the periodic box.

Everything the compiled kernels need lives in one ``Tissue`` named tuple of NumPy arrays, so a
kernel takes one argument and numba compiles one specialisation. Counts are fixed at build time:
a T1 merge frees one vertex slot and one junction slot, and the matching resolution takes them
back, so no array ever grows.

Half-edges (``nh = 2 * nj`` rows). Junction ``j`` owns half-edges ``2j`` and ``2j + 1``, so the
twin of ``h`` is ``h ^ 1`` and its junction is ``h >> 1``.

====================  ==========  ===========================================================
column                 dtype       meaning
====================  ==========  ===========================================================
``he_origin[h]``       int64       vertex the half-edge leaves
``he_next[h]``         int64       next half-edge counter-clockwise around ``he_cell[h]``
``he_prev[h]``         int64       previous half-edge around the same cell
``he_cell[h]``         int64       the cell on the left of ``h`` (cells are walked CCW)
``he_shift[h, :]``     int64       periodic image of the far end: the edge vector is
                                   ``pos[he_origin[h^1]] + he_shift[h]*box - pos[he_origin[h]]``;
                                   ``he_shift[h ^ 1] == -he_shift[h]``
====================  ==========  ===========================================================

Vertices (``nv`` rows): ``pos[v, :]`` float64 position in the box frame (wrapped into
``[0, L)`` at the start of each step, with the shifts of its half-edges adjusted so that every
edge vector stays exact); ``vertex_he[v]`` one outgoing half-edge, or -1 for a free slot;
``hold_release[v]`` the time at which a four-fold vertex is resolved (-1 for an ordinary vertex);
``hold_he[v]`` an outgoing half-edge of the four-fold vertex whose cell is one of the two cells
that lose contact on resolution (-1: chosen by geometry, for four-fold vertices read from input).

Junctions (``nj`` rows): ``junction_alive[j]`` 1 or 0 (a slot freed by a merge);
``tension[j]`` the active tension gamma_j; ``prev_length[j]`` its length at the previous step
(the T1 rule asks for a shrinking junction).

Cells (``nc`` rows): ``cell_he[c]`` one half-edge of the cell; ``zeta[c]`` its activity.

Book-keeping: ``box`` (Lx, Ly); ``clock`` = [t, next step of the adaptive scheme]; ``counters``
int64 = [step, n_events, n_free_vertices, n_free_junctions, n_holds]; ``free_vertices`` /
``free_junctions`` the free slots (first ``counters[2]`` / ``counters[3]`` entries); ``holds``
the four-fold vertices (first ``counters[4]`` entries); ``events[k, :]`` the T1 log = (time,
kind 1 merge / 2 resolve / 3 repair merge, vertex, cell A, cell B, cell C, cell D, junction)
where A, B lose contact and C, D gain it. A crossing repair (``t1.repair_inversions``) logs
kind 3 and, at once, its resolution (kind 2).

Rotation around a vertex: the outgoing half-edge after ``h`` counter-clockwise is
``twin(prev(h))``; the cell ``he_cell[h]`` fills the sector from ``h`` to that one.
"""
from collections import namedtuple

import numpy as np

from vertex_env._jit import inline_kernel, kernel

COUNTER_STEP, COUNTER_EVENTS, COUNTER_FREE_V, COUNTER_FREE_J, COUNTER_HOLDS = range(5)
EVENT_MERGE, EVENT_RESOLVE, EVENT_REPAIR, EVENT_CONTACT = 1, 2, 3, 4
EVENT_COLUMNS = ("time", "kind", "vertex", "cell_a", "cell_b", "cell_c", "cell_d", "junction")

TISSUE_FIELDS = (
    "he_origin", "he_next", "he_prev", "he_cell", "he_shift",
    "pos", "vertex_he", "hold_release", "hold_he",
    "junction_alive", "tension", "prev_length",
    "cell_he", "zeta",
    "box", "clock", "counters", "free_vertices", "free_junctions", "holds", "events",
)

Tissue = namedtuple("Tissue", TISSUE_FIELDS)
Tissue.__doc__ = "All arrays of one tissue; see the module docstring for every column."


def event_capacity(nv: int) -> int:
    """Rows of the T1 log: a step can log at most one event per vertex, plus room to spare."""
    return 2 * nv + 1024


def allocate(nv: int, nj: int, nc: int, box) -> Tissue:
    """An empty tissue of the given counts (all slots free until filled by a builder)."""
    nh = 2 * nj
    return Tissue(
        he_origin=np.full(nh, -1, np.int64),
        he_next=np.full(nh, -1, np.int64),
        he_prev=np.full(nh, -1, np.int64),
        he_cell=np.full(nh, -1, np.int64),
        he_shift=np.zeros((nh, 2), np.int64),
        pos=np.zeros((nv, 2), np.float64),
        vertex_he=np.full(nv, -1, np.int64),
        hold_release=np.full(nv, -1.0, np.float64),
        hold_he=np.full(nv, -1, np.int64),
        junction_alive=np.zeros(nj, np.int64),
        tension=np.zeros(nj, np.float64),
        prev_length=np.zeros(nj, np.float64),
        cell_he=np.full(nc, -1, np.int64),
        zeta=np.zeros(nc, np.float64),
        box=np.asarray(box, np.float64).copy(),
        clock=np.zeros(2, np.float64),
        counters=np.zeros(5, np.int64),
        free_vertices=np.full(nv, -1, np.int64),
        free_junctions=np.full(nj, -1, np.int64),
        holds=np.full(nv, -1, np.int64),
        events=np.zeros((event_capacity(nv), len(EVENT_COLUMNS)), np.float64),
    )


def copy_tissue(tissue: Tissue) -> Tissue:
    return Tissue(*(np.array(a, copy=True) for a in tissue))


@inline_kernel
def ccw_next(tissue, h):
    """The outgoing half-edge after ``h`` counter-clockwise around its origin."""
    return tissue.he_prev[h] ^ 1


@kernel
def vertex_degree(tissue, v):
    h0 = tissue.vertex_he[v]
    if h0 < 0:
        return 0
    n = 1
    h = ccw_next(tissue, h0)
    while h != h0:
        n += 1
        h = ccw_next(tissue, h)
        if n > 64:
            return -1
    return n


@kernel
def edge_vector(tissue, h):
    """The exact vector of half-edge ``h`` on the torus."""
    a = tissue.he_origin[h]
    b = tissue.he_origin[h ^ 1]
    ex = tissue.pos[b, 0] + tissue.he_shift[h, 0] * tissue.box[0] - tissue.pos[a, 0]
    ey = tissue.pos[b, 1] + tissue.he_shift[h, 1] * tissue.box[1] - tissue.pos[a, 1]
    return ex, ey


@kernel
def shift_vertex_frame(tissue, v, kx, ky):
    """Move vertex ``v`` by ``-(kx Lx, ky Ly)`` and fix the shifts of its half-edges."""
    tissue.pos[v, 0] -= kx * tissue.box[0]
    tissue.pos[v, 1] -= ky * tissue.box[1]
    h0 = tissue.vertex_he[v]
    h = h0
    while True:
        tissue.he_shift[h, 0] -= kx
        tissue.he_shift[h, 1] -= ky
        tissue.he_shift[h ^ 1, 0] += kx
        tissue.he_shift[h ^ 1, 1] += ky
        h = ccw_next(tissue, h)
        if h == h0:
            break


@kernel
def wrap_vertices(tissue):
    """Bring every live vertex back into [0, L) by whole box lengths; edges stay exact."""
    lx = tissue.box[0]
    ly = tissue.box[1]
    for v in range(tissue.pos.shape[0]):
        if tissue.vertex_he[v] < 0:
            continue
        x = tissue.pos[v, 0]
        y = tissue.pos[v, 1]
        if 0.0 <= x < lx and 0.0 <= y < ly:
            continue
        kx = int(np.floor(x / lx))
        ky = int(np.floor(y / ly))
        shift_vertex_frame(tissue, v, kx, ky)
        # floor can leave x == L after rounding; fold that onto 0
        if tissue.pos[v, 0] >= lx:
            shift_vertex_frame(tissue, v, np.int64(1), np.int64(0))
        if tissue.pos[v, 1] >= ly:
            shift_vertex_frame(tissue, v, np.int64(0), np.int64(1))
