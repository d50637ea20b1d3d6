"""The paper's T1 rule as pure topology operations on the half-edge arrays.

``apply`` runs once per step, after the position update (the step loop calls it with the
geometry of the new positions):

1. four-fold vertices whose hold (``Delta t``) is over are resolved: the two cells that did not
   share the old junction get a new one of length ``l'``, centred on the vertex and pointing
   along the line between the centres of the two cells that lose contact; its tension is 0;
2. a junction is a candidate if it is shorter than ``l0``, shorter than at the previous step,
   neither end is four-fold and neither of its two cells has only three sides;
3. candidates are merged shortest first into a four-fold vertex at the junction's midpoint;
   a junction touching a vertex already changed this step waits for the next step.

Cells: A, B share the collapsing junction (they lose contact), C, D sit at its two ends (they
gain a junction on resolution). Every event is appended to ``tissue.events``.
Owns topology changes only; positions move only at merge (midpoint) and resolution (+-l'/2).
"""
import numpy as np
from vertex_env._jit import kernel

from .mesh.halfedge import (COUNTER_EVENTS, COUNTER_FREE_J, COUNTER_FREE_V, COUNTER_HOLDS,
                            COUNTER_STEP, EVENT_MERGE, EVENT_RESOLVE, ccw_next, edge_vector)
from .parameters import COLLAPSE, CROSSINGS, DT, HOLD, L0, L_NEW, MAX_EDGE
from .geometry import refresh_around_vertex
from .effects import CALL_T1_SCAN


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
def merge(tissue, j, hold_time):
    """Collapse junction ``j`` into a four-fold vertex at its midpoint. Returns that vertex."""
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
    tissue.tension[j] = 0.0
    tissue.prev_length[j] = 0.0
    tissue.hold_release[a] = tissue.clock[0] + hold_time
    tissue.hold_he[a] = keep
    tissue.free_vertices[tissue.counters[COUNTER_FREE_V]] = b
    tissue.counters[COUNTER_FREE_V] += 1
    tissue.free_junctions[tissue.counters[COUNTER_FREE_J]] = j
    tissue.counters[COUNTER_FREE_J] += 1
    tissue.holds[tissue.counters[COUNTER_HOLDS]] = a
    tissue.counters[COUNTER_HOLDS] += 1
    log_event(tissue, EVENT_MERGE, a, cell_a, cell_b, cell_c, cell_d, j)
    return a


@kernel
def choose_lost_sector(tissue, v):
    """For a four-fold vertex read from input: the pair of opposite cells farther apart loses contact."""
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
def resolve(tissue, v, new_length):
    """Split four-fold vertex ``v``; returns the new junction, or -1 if the vertex is not four-fold."""
    h1 = tissue.hold_he[v]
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
    w = take_nearest_slot(tissue.free_vertices, tissue.counters, COUNTER_FREE_V, v)
    k = take_nearest_slot(tissue.free_junctions, tissue.counters, COUNTER_FREE_J, h1 >> 1)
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
    tissue.hold_release[v] = -1.0
    tissue.hold_he[v] = -1
    tissue.junction_alive[k] = 1
    tissue.tension[k] = 0.0
    tissue.prev_length[k] = new_length
    log_event(tissue, EVENT_RESOLVE, v, cell_a, cell_b, cell_c, cell_d, k)
    return k


@kernel
def candidate_ok(tissue, geom, touched, step, j):
    h = 2 * j
    a = tissue.he_origin[h]
    b = tissue.he_origin[h + 1]
    if touched[a] == step or touched[b] == step:
        return False
    if tissue.hold_release[a] >= 0.0 or tissue.hold_release[b] >= 0.0:
        return False
    cell_a = tissue.he_cell[h]
    cell_b = tissue.he_cell[h + 1]
    if geom.sides[cell_a] <= 3 or geom.sides[cell_b] <= 3:
        return False
    cell_c = tissue.he_cell[ccw_next(tissue, h)]
    cell_d = tissue.he_cell[ccw_next(tissue, h + 1)]
    # a T1 must join two distinct cells that are not the ones losing contact (tiny boxes)
    if cell_c == cell_d or cell_c == cell_a or cell_c == cell_b or cell_d == cell_a or cell_d == cell_b:
        return False
    return True


@kernel
def fan_reversed(tissue, v):
    """True if the edges leaving ``v`` turn round it clockwise in the order the topology says
    is counter-clockwise: their counter-clockwise gaps add up to more than one turn. That
    happens only when a junction at ``v`` has passed through zero length within one step."""
    h0 = tissue.vertex_he[v]
    ax, ay = edge_vector(tissue, h0)
    a0x = ax
    a0y = ay
    total = 0.0
    h = h0
    while True:
        h = ccw_next(tissue, h)
        if h == h0:
            bx = a0x
            by = a0y
        else:
            bx, by = edge_vector(tissue, h)
        gap = np.arctan2(ax * by - ay * bx, ax * bx + ay * by)
        if gap < 0.0:
            gap += 2.0 * np.pi
        total += gap
        ax = bx
        ay = by
        if h == h0:
            break
    return total > 3.0 * np.pi


@kernel
def junction_inverted(tissue, j):
    """Junction ``j`` has turned inside out at one of its ends: it shrank through zero within
    one step, or (short as it is) folded over a neighbouring junction. Either way its cells
    now cross, and its length alone (which may grow again) hides that it collapsed."""
    return fan_reversed(tissue, tissue.he_origin[2 * j]) or \
        fan_reversed(tissue, tissue.he_origin[2 * j + 1])


@kernel
def scan_candidates(alive, lengths, prev_length, l0, cand, tissue, offset):
    """Live junctions shorter than l0 and shrinking, into ``cand`` sorted by length (ties by
    index: deterministic); every live junction remembers its length. Shrinking means shorter
    than at the previous step, or inverted (shrunk through zero within the step: the length
    grows again, but the junction collapsed, which the rule asks about; ``junction_inverted``).
    The arrays are slices starting at junction ``offset`` of ``tissue``; the loop reads no
    tuple field except in the rare inverted test. Returns the count."""
    n = 0
    for j in range(alive.shape[0]):
        if alive[j] == 0:
            continue
        length = lengths[j]
        if length < l0 and (length < prev_length[j] or junction_inverted(tissue, offset + j)):
            insert_by_length(cand, n, j, lengths)
            n += 1
        prev_length[j] = length
    return n


@kernel
def insert_by_length(cand, n, j, lengths):
    """Insert junction j into ``cand[:n]``, kept sorted by length; stable (an equal length goes
    after the ones already there, so ties stay in index order when inserted in index order)."""
    length = lengths[j]
    k = n
    while k > 0 and lengths[cand[k - 1]] > length:
        cand[k] = cand[k - 1]
        k -= 1
    cand[k] = j


@kernel
def out_vector(edge, h):
    """Vector of half-edge ``h`` from the per-junction edges (junction j holds 2j's vector)."""
    j = h >> 1
    if h & 1:
        return -edge[j, 0], -edge[j, 1]
    return edge[j, 0], edge[j, 1]


@kernel
def add_folded_vertices(tissue, geom, cand, n):
    """Add to the sorted candidates ``cand[:n]`` the shortest junction of every three-fold
    vertex whose fan has turned round (its edges are met clockwise in the order the topology
    says is counter-clockwise: at least two of its three corners are reflex). A cell corner
    there has swept through zero angle, an edge folding over its neighbour: the cells cross,
    and collapsing the vertex's shortest junction is the topological change that undoes it.
    The ``crossings="collapse"`` policy; a pass over every vertex. Returns the new count."""
    fans = geom.vertex_fans
    edge = geom.edge
    for v in range(fans.shape[0]):
        ha = fans[v, 0]
        if ha < 0 or fans[v, 3] >= 0:
            continue  # a free slot, or four-fold (held: it resolves by itself)
        hb = ccw_next(tissue, ha)
        hc = ccw_next(tissue, hb)
        ax, ay = out_vector(edge, ha)
        bx, by = out_vector(edge, hb)
        cx, cy = out_vector(edge, hc)
        left = 0
        if ax * by - ay * bx > 0.0:
            left += 1
        if bx * cy - by * cx > 0.0:
            left += 1
        if cx * ay - cy * ax > 0.0:
            left += 1
        if left >= 2:
            continue
        j = ha >> 1
        if geom.length[hb >> 1] < geom.length[j]:
            j = hb >> 1
        if geom.length[hc >> 1] < geom.length[j]:
            j = hc >> 1
        known = False
        for m in range(n):
            if cand[m] == j:
                known = True
                break
        if not known:
            insert_by_length(cand, n, j, geom.length)
            n += 1
    return n


@kernel
def resolve_due(tissue, geom, work, params, pos):
    """Step 1 of a T1 phase: resolve the four-fold vertices whose hold is over (half a step of
    slack against round-off). Returns the number resolved, or -1."""
    t = tissue.clock[0]
    step = tissue.counters[COUNTER_STEP]
    touched = work.touched
    changes = 0
    slack = 0.5 * params[DT]
    i = 0
    while i < tissue.counters[COUNTER_HOLDS]:
        v = tissue.holds[i]
        if tissue.hold_release[v] <= t + slack:
            k = resolve(tissue, v, params[L_NEW])
            if k < 0:
                return -1
            last = tissue.counters[COUNTER_HOLDS] - 1
            tissue.holds[i] = tissue.holds[last]
            tissue.holds[last] = -1
            tissue.counters[COUNTER_HOLDS] = last
            w = tissue.he_origin[2 * k + 1]
            touched[v] = step
            touched[w] = step
            # the candidate scan needs the new lengths around the split vertex
            refresh_around_vertex(tissue, pos, geom, v, params[MAX_EDGE])
            refresh_around_vertex(tissue, pos, geom, w, params[MAX_EDGE])
            changes += 1
        else:
            i += 1
    return changes


@kernel
def scan(tissue, geom, work, params):
    """Step 2: the candidates (short and shrinking) into ``work.candidates``, sorted; every
    live junction remembers its length. Returns their number. (``parallel.scan_chunks`` is
    the threaded twin: the same list.)"""
    return scan_candidates(tissue.junction_alive, geom.length, tissue.prev_length, params[L0],
                           work.candidates, tissue, 0)


@kernel
def merge_candidates(tissue, geom, work, params, n):
    """Step 3: merge the ``n`` sorted candidates of ``work.candidates`` shortest first (with the
    folded vertices of the ``collapse`` crossing policy); counts one T1 phase. Returns the
    number merged."""
    work.calls[CALL_T1_SCAN] += 1
    step = tissue.counters[COUNTER_STEP]
    touched = work.touched
    cand = work.candidates
    if params[CROSSINGS] == COLLAPSE:
        n = add_folded_vertices(tissue, geom, cand, n)
    changes = 0
    for m in range(n):
        j = cand[m]
        if not candidate_ok(tissue, geom, touched, step, j):
            continue
        geom.sides[tissue.he_cell[2 * j]] -= 1
        geom.sides[tissue.he_cell[2 * j + 1]] -= 1
        v = merge(tissue, j, params[HOLD])
        touched[v] = step
        changes += 1
    return changes


@kernel
def apply(tissue, geom, work, params, pos):
    """One T1 phase at the current time (serial); returns the number of topology changes, or
    -1. The threaded phase (``parallel.t1_apply``) runs the same three steps."""
    changes = resolve_due(tissue, geom, work, params, pos)
    if changes < 0:
        return -1
    n = scan(tissue, geom, work, params)
    return changes + merge_candidates(tissue, geom, work, params, n)
