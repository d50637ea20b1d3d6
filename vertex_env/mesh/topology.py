"""Topology operations on the half-edge arrays (``halfedge``): collapse a junction into a
four-fold vertex, split a four-fold vertex into a new junction, and the slot and log
book-keeping they need. Pure operations: they change topology, the positions of the vertices
they touch and the free lists, and log every change in ``tissue.events``; they never decide
when to run (the T1 rule, ``vertex_env.t1``, does), nor touch the state of an effect (the
tensions: the effects' merge and resolution hooks) or the rule's own state (holds, previous
lengths).

Cells: A, B share the collapsing junction (they lose contact), C, D sit at its two ends (they
gain a junction on resolution).
"""
import numpy as np

from vertex_env._jit import kernel

from .halfedge import (
    COUNTER_EVENTS,
    COUNTER_FREE_J,
    COUNTER_FREE_V,
    EVENT_RESOLVE,
    ccw_next,
    edge_vector,
)


@kernel
def log_event(tissue, kind, v, ca, cb, cc, cd, j):
    k = tissue.counters[COUNTER_EVENTS]
    if k < tissue.events.shape[0]:
        row = tissue.events[k]
        row[0] = tissue.clock[0]
        row[1] = kind
        row[2] = v
        row[3] = ca
        row[4] = cb
        row[5] = cc
        row[6] = cd
        row[7] = j
    tissue.counters[COUNTER_EVENTS] = k + 1


@kernel
def relative_centre(tissue, h0):
    """Mean of the vertices of cell(h0), relative to the origin of ``h0``."""
    h = h0
    ux = 0.0
    uy = 0.0
    sx = 0.0
    sy = 0.0
    n = 0
    while True:
        sx += ux
        sy += uy
        ex, ey = edge_vector(tissue, h)
        ux += ex
        uy += ey
        n += 1
        h = tissue.he_next[h]
        if h == h0:
            break
    return sx / n, sy / n


@kernel
def merge(tissue, j, kind):
    """Collapse junction ``j`` into a four-fold vertex at its midpoint; frees the slots of ``j``
    and of its far end, and logs the event as ``kind`` (``EVENT_MERGE``, or ``EVENT_REPAIR``
    for a crossing repair). Returns the vertex; its ``vertex_he`` leaves it
    inside cell A (the sector of a cell that loses contact on resolution)."""
    h = 2 * j
    g = h + 1
    a = tissue.he_origin[h]
    b = tissue.he_origin[g]
    cell_a = tissue.he_cell[h]
    cell_b = tissue.he_cell[g]
    cell_c = tissue.he_cell[ccw_next(tissue, h)]
    cell_d = tissue.he_cell[ccw_next(tissue, g)]
    ex, ey = edge_vector(tissue, h)
    sx = tissue.he_shift[h, 0]
    sy = tissue.he_shift[h, 1]
    # the half-edges leaving b (other than g) now leave a; b's frame is a's frame minus the shift
    o = ccw_next(tissue, g)
    while o != g:
        nxt = ccw_next(tissue, o)
        tissue.he_origin[o] = a
        tissue.he_shift[o, 0] += sx
        tissue.he_shift[o, 1] += sy
        tissue.he_shift[o ^ 1, 0] -= sx
        tissue.he_shift[o ^ 1, 1] -= sy
        o = nxt
    keep = tissue.he_next[h]  # leaves (old) b inside cell A: marks A's sector at the new vertex
    for x in (h, g):
        p = tissue.he_prev[x]
        n = tissue.he_next[x]
        tissue.he_next[p] = n
        tissue.he_prev[n] = p
        c = tissue.he_cell[x]
        if tissue.cell_he[c] == x:
            tissue.cell_he[c] = n
        tissue.he_next[x] = -1
        tissue.he_prev[x] = -1
        tissue.he_cell[x] = -1
        tissue.he_origin[x] = -1
        tissue.he_shift[x, 0] = 0
        tissue.he_shift[x, 1] = 0
    tissue.pos[a, 0] += 0.5 * ex
    tissue.pos[a, 1] += 0.5 * ey
    tissue.vertex_he[a] = keep
    tissue.vertex_he[b] = -1
    tissue.pos[b, 0] = 0.0  # a free slot sits at the origin, inside the box
    tissue.pos[b, 1] = 0.0
    tissue.junction_alive[j] = 0
    tissue.free_vertices[tissue.counters[COUNTER_FREE_V]] = b
    tissue.counters[COUNTER_FREE_V] += 1
    tissue.free_junctions[tissue.counters[COUNTER_FREE_J]] = j
    tissue.counters[COUNTER_FREE_J] += 1
    log_event(tissue, kind, a, cell_a, cell_b, cell_c, cell_d, j)
    return a


@kernel
def choose_lost_sector(tissue, v):
    """For a four-fold vertex read from input: the pair of opposite cells farther apart loses
    contact."""
    h1 = tissue.vertex_he[v]
    h2 = ccw_next(tissue, h1)
    h3 = ccw_next(tissue, h2)
    h4 = ccw_next(tissue, h3)
    c1x, c1y = relative_centre(tissue, h1)
    c2x, c2y = relative_centre(tissue, h2)
    c3x, c3y = relative_centre(tissue, h3)
    c4x, c4y = relative_centre(tissue, h4)
    d13 = (c1x - c3x) ** 2 + (c1y - c3y) ** 2
    d24 = (c2x - c4x) ** 2 + (c2y - c4y) ** 2
    return h1 if d13 >= d24 else h2


@kernel
def take_nearest_slot(free, counters, counter, target):
    """Take the free slot nearest in index to ``target`` off the free list (ties: the latest
    freed). A resolution so gets back the slots its own merge freed (or ones close by), and
    neighbours keep neighbouring indices however many T1s happen: with the most recently
    freed slot instead, new junctions land anywhere in the arrays, and the threaded passes
    (one contiguous index range per thread) slowed by half after a few thousand T1s."""
    n = counters[counter]
    best = n - 1
    dist = abs(free[best] - target)
    for i in range(n - 2, -1, -1):
        d = abs(free[i] - target)
        if d < dist:
            best = i
            dist = d
    slot = free[best]
    free[best] = free[n - 1]
    free[n - 1] = slot
    counters[counter] = n - 1
    return slot


@kernel
def resolve(tissue, v, h1, new_length):
    """Split four-fold vertex ``v`` into a junction of length ``new_length`` between the cells
    that did not touch: ``he_cell[h1]`` (an out-going half-edge of ``v``; if it is not one,
    ``choose_lost_sector`` picks) and the one opposite lose contact; the new junction lies
    along the line between their centres, centred on ``v``. Takes a free vertex and a free
    junction slot (``take_nearest_slot``), logs the event. Returns the new junction, or -1 if
    the vertex is not four-fold or no slot is free."""
    if h1 < 0 or tissue.he_origin[h1] != v:
        h1 = choose_lost_sector(tissue, v)
    h2 = ccw_next(tissue, h1)
    h3 = ccw_next(tissue, h2)
    h4 = ccw_next(tissue, h3)
    if ccw_next(tissue, h4) != h1 or h1 == h3:
        return -1
    cell_a = tissue.he_cell[h1]
    cell_b = tissue.he_cell[h3]
    cell_c = tissue.he_cell[h2]
    cell_d = tissue.he_cell[h4]
    if tissue.counters[COUNTER_FREE_V] == 0 or tissue.counters[COUNTER_FREE_J] == 0:
        return -1
    w = take_nearest_slot(tissue.free_vertices, tissue.counters, np.int64(COUNTER_FREE_V), v)
    k = take_nearest_slot(tissue.free_junctions, tissue.counters, np.int64(COUNTER_FREE_J), h1 >> 1)
    # direction from the centre of A to the centre of B, both measured from v
    ax, ay = relative_centre(tissue, h1)
    bx, by = relative_centre(tissue, h3)
    dx = bx - ax
    dy = by - ay
    norm = np.sqrt(dx * dx + dy * dy)
    if norm > 0.0:
        dx /= norm
        dy /= norm
    else:
        dx = 1.0
        dy = 0.0
    px = tissue.pos[v, 0]
    py = tissue.pos[v, 1]
    half = 0.5 * new_length
    tissue.pos[v, 0] = px - half * dx
    tissue.pos[v, 1] = py - half * dy
    tissue.pos[w, 0] = px + half * dx
    tissue.pos[w, 1] = py + half * dy
    nh = 2 * k  # v -> w, in cell D (sector h4..h1)
    ng = nh + 1  # w -> v, in cell C (sector h2..h3)
    # h3 and h4 now leave w, which sits in v's frame: their shifts stay
    tissue.he_origin[h3] = w
    tissue.he_origin[h4] = w
    tissue.he_origin[nh] = v
    tissue.he_origin[ng] = w
    tissue.he_shift[nh, 0] = 0
    tissue.he_shift[nh, 1] = 0
    tissue.he_shift[ng, 0] = 0
    tissue.he_shift[ng, 1] = 0
    # cell C: twin(h3) -> ng -> h2
    p = h3 ^ 1
    tissue.he_next[p] = ng
    tissue.he_prev[ng] = p
    tissue.he_next[ng] = h2
    tissue.he_prev[h2] = ng
    tissue.he_cell[ng] = cell_c
    # cell D: twin(h1) -> nh -> h4
    p = h1 ^ 1
    tissue.he_next[p] = nh
    tissue.he_prev[nh] = p
    tissue.he_next[nh] = h4
    tissue.he_prev[h4] = nh
    tissue.he_cell[nh] = cell_d
    tissue.vertex_he[v] = h1
    tissue.vertex_he[w] = h3
    tissue.junction_alive[k] = 1
    log_event(tissue, np.int64(EVENT_RESOLVE), v, cell_a, cell_b, cell_c, cell_d, k)
    return k
