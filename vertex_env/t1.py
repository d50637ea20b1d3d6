"""The paper's T1 rule: which junctions collapse, when, and when four-fold vertices split. The
operations themselves are ``mesh.topology``'s; what they do to an effect's state (the tensions)
is that effect's hook (``effects.compose.after_merge`` / ``after_resolve``); the geometry it
refreshes goes through ``geometry``. The rule owns its own state: the holds and the previous
lengths.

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
Positions move only at merge (midpoint) and resolution (+-l'/2).

Crossing repair (``Scene.crossings = "repair"``, the default): before step 2, a junction at
least ``l0`` but shorter than ``REPAIR_WATCH * l0`` that has turned inside out within the step
(an end's fan has turned round, ``vertex_folded``, and it is the shortest junction there: it
passed through zero length or folded over its neighbour and came out longer than ``l0``, so the
paper's rule never sees it; the cells on both sides then cross) gets the T1 the rule missed: it
is merged into a four-fold vertex held for ``Delta t`` like any other, and resolved into a
junction of ``REPAIR_LENGTH * l0`` (longer than ``l0``, so it is no candidate at once; a
resolution at l' < l0 would be merged again at once). The merge is logged with kind
``EVENT_REPAIR``, its resolution as any other. A repair that touches a four-fold vertex, a
vertex changed this step or a three-sided cell waits for the next step, like a T1 candidate.
"""
import numpy as np

from vertex_env._jit import inline_kernel, kernel

from .effects import CALL_T1_SCAN
from .effects.compose import after_merge, after_resolve
from .geometry import drop_merged_sides, refresh_around_vertex
from .mesh.halfedge import (
    COUNTER_HOLDS,
    COUNTER_STEP,
    EVENT_MERGE,
    EVENT_REPAIR,
    ccw_next,
)
from .mesh.topology import merge, resolve
from .parameters import COLLAPSE, CROSSINGS, DT, HOLD, L0, L_NEW, MAX_EDGE, REPAIR

# the crossing repair: junctions shorter than REPAIR_WATCH * l0 are tested for inversion; a
# repair resolves into a junction of REPAIR_LENGTH * l0 (Chaste resolves its T1s at 1.5 l0).
# A repair's hold is marked by hold_he[v] = -2 - h (h: the sector half-edge; -1 means none)
REPAIR_WATCH = 30.0
REPAIR_LENGTH = 1.5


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
    if (cell_c == cell_d or cell_c == cell_a or cell_c == cell_b or cell_d == cell_a
            or cell_d == cell_b):
        return False
    return True


@kernel
def fan_reversed(vertex_he, he_prev, edge, v):
    """True if the edges leaving ``v`` turn round it clockwise in the order the topology says
    is counter-clockwise: their counter-clockwise gaps add up to more than one turn. That
    happens only when a junction at ``v`` has passed through zero length, or folded over its
    neighbour, within one step. Reads the fresh edge vectors (``out_vector``)."""
    ha = vertex_he[v]
    ax, ay = out_vector(edge, ha)
    total = 0.0
    h = ha
    while True:
        h = he_prev[h] ^ 1
        bx, by = out_vector(edge, h)
        gap = np.arctan2(ax * by - ay * bx, ax * bx + ay * by)
        if gap < 0.0:
            gap += 2.0 * np.pi
        total += gap
        ax = bx
        ay = by
        if h == ha:
            break
    return total > 3.0 * np.pi


@kernel
def junction_inverted(tissue, edge, j):
    """Junction ``j`` has turned inside out at one of its ends: it shrank through zero within
    one step, or (short as it is) folded over a neighbouring junction. Either way its cells
    now cross, and its length alone (which may grow again) hides that it collapsed."""
    return vertex_folded(tissue.vertex_he, tissue.he_prev, edge, tissue.he_origin[2 * j]) or \
        vertex_folded(tissue.vertex_he, tissue.he_prev, edge, tissue.he_origin[2 * j + 1])


@kernel
def scan_candidates(alive, lengths, prev_length, l0, cand, tissue, edge, offset):
    """Live junctions shorter than l0 and shrinking, into ``cand`` sorted by length (ties by
    index: deterministic); every live junction remembers its length. Shrinking means shorter
    than at the previous step, or inverted (shrunk through zero within the step: the length
    grows again, but the junction collapsed, which the rule asks about; ``junction_inverted``).
    The arrays are slices starting at junction ``offset`` of ``tissue``; the loop reads no
    tuple field except in the rare inverted test. Returns the count."""
    n = np.int64(0)  # not the literal 0 (a second specialisation of insert_by_length)
    for j in range(alive.shape[0]):
        if alive[j] == 0:
            continue
        length = lengths[j]
        if length < l0 and (length < prev_length[j] or junction_inverted(tissue, edge, offset + j)):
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
    vertex_he = tissue.vertex_he
    edge = geom.edge
    for v in range(vertex_he.shape[0]):
        ha = vertex_he[v]
        if ha < 0:
            continue  # a free slot
        hb = ccw_next(tissue, ha)
        hc = ccw_next(tissue, hb)
        if ccw_next(tissue, hc) != ha:
            continue  # four-fold (held: it resolves by itself)
        if not three_fold_folded(edge, ha, hb, hc):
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


@inline_kernel
def resolve_due(tissue, geom, work, params, flags, pos):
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
            h = tissue.hold_he[v]
            length = params[L_NEW]
            if h <= -2:  # the hold of a crossing repair: resolved longer than l0
                h = -2 - h
                length = REPAIR_LENGTH * params[L0]
            k = resolve(tissue, v, h, length)
            if k < 0:
                return -1
            tissue.hold_release[v] = -1.0
            tissue.hold_he[v] = -1
            tissue.prev_length[k] = length
            after_resolve(tissue, params, flags, k)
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


@inline_kernel
def merge_candidates(tissue, geom, work, params, flags, n):
    """Step 3: merge the ``n`` sorted candidates of ``work.candidates`` shortest first (with the
    folded vertices of the ``collapse`` crossing policy). Returns the number merged."""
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
        touched[merge_and_hold(tissue, geom, params, flags, j, np.int64(EVENT_MERGE))] = step
        changes += 1
    return changes


@inline_kernel
def merge_and_hold(tissue, geom, params, flags, j, kind):
    """Merge junction ``j`` into a four-fold vertex held for ``hold`` (a T1's first half, with
    the enabled effects' hook), logged as ``kind``; returns the vertex."""
    drop_merged_sides(tissue, geom, j)
    v = merge(tissue, j, kind)
    tissue.prev_length[j] = 0.0
    start_hold(tissue, v, params[HOLD])
    after_merge(tissue, params, flags, j)
    return v


@inline_kernel
def start_hold(tissue, v, hold_time):
    """Hold the four-fold vertex ``v`` a merge just made for ``hold_time``, remembering the
    sector of cell A (``vertex_he[v]`` after the merge) as one of the cells that lose
    contact."""
    tissue.hold_release[v] = tissue.clock[0] + hold_time
    tissue.hold_he[v] = tissue.vertex_he[v]
    tissue.holds[tissue.counters[COUNTER_HOLDS]] = v
    tissue.counters[COUNTER_HOLDS] += 1


@kernel
def three_fold_folded(edge, ha, hb, hc):
    """The fan ``ha, hb, hc`` (counter-clockwise by the topology) of a three-fold vertex has
    turned round: a proper fan has at most one reflex gap, so at least two left turns; a
    reversed one, whose gaps add up to two turns, at most one."""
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
    return left < 2


@kernel
def vertex_folded(vertex_he, he_prev, edge, v):
    """``fan_reversed``, with the cheap test for a three-fold vertex (``three_fold_folded``).
    Reads only the arrays it needs: a kernel called per junction that takes the tissue tuple
    pays a reference count per array per call."""
    ha = vertex_he[v]
    hb = he_prev[ha] ^ 1
    hc = he_prev[hb] ^ 1
    if he_prev[hc] ^ 1 == ha:
        return three_fold_folded(edge, ha, hb, hc)
    return fan_reversed(vertex_he, he_prev, edge, v)


@kernel
def shortest_at(vertex_he, he_prev, lengths, v):
    """The shortest junction at vertex ``v``."""
    h0 = vertex_he[v]
    best = h0 >> 1
    h = he_prev[h0] ^ 1
    while h != h0:
        if lengths[h >> 1] < lengths[best]:
            best = h >> 1
        h = he_prev[h] ^ 1
    return best


@kernel
def scan_inversions(alive, lengths, low, high, cand, he_origin, vertex_he, he_prev, edge):
    """Live junctions with ``low <= length < high`` that have turned inside out: an end's fan
    has turned round (``vertex_folded``) and the junction is the shortest there (the one that
    swung through; a fold made by a shorter junction is the T1 rule's). Into ``cand`` sorted
    by length; returns the count."""
    n = np.int64(0)
    for j in range(alive.shape[0]):
        if alive[j] == 0:
            continue
        length = lengths[j]
        if length < low or length >= high:
            continue
        for end in range(2):
            v = he_origin[2 * j + end]
            if vertex_folded(vertex_he, he_prev, edge, v) and \
                    shortest_at(vertex_he, he_prev, lengths, v) == j:
                insert_by_length(cand, n, j, lengths)
                n += 1
                break
    return n


@inline_kernel
def repair_inversions(tissue, geom, work, params, flags, pos):
    """The crossing repair (module docstring): every junction of ``scan_inversions``, shortest
    first, merged like a T1 candidate into a held four-fold vertex whose resolution will be
    ``REPAIR_LENGTH * l0`` long (``resolve_due``). Returns the number merged."""
    l0 = params[L0]
    cand = work.candidates
    n = scan_inversions(tissue.junction_alive, geom.length, l0, REPAIR_WATCH * l0, cand,
                        tissue.he_origin, tissue.vertex_he, tissue.he_prev, geom.edge)
    if n == 0:
        return 0
    step = tissue.counters[COUNTER_STEP]
    touched = work.touched
    changes = 0
    for m in range(n):
        j = cand[m]
        if not candidate_ok(tissue, geom, touched, step, j):
            continue
        v = merge_and_hold(tissue, geom, params, flags, j, np.int64(EVENT_REPAIR))
        tissue.hold_he[v] = -2 - tissue.hold_he[v]  # marks a repair's hold (resolve_due)
        touched[v] = step
        # the candidate scan that follows reads (and remembers) the lengths at the new vertex
        refresh_around_vertex(tissue, pos, geom, v, params[MAX_EDGE])
        changes += 1
    return changes


@kernel
def apply(tissue, geom, work, params, flags, pos):
    """One T1 phase at the current time (serial); returns the number of topology changes, or
    -1. The threaded phase (``parallel.t1_apply``) runs the same three steps.

    Steps 1 and 3 run only when they have something to do: an inlined kernel copies the
    tuples it takes, one reference-count update per array on entry and one on exit, which a
    loop keeps numba from pruning (about 1 us of a 2 us phase at 16x16). Step 2 (the
    candidates, short and shrinking, into ``work.candidates``; every live junction
    remembers its length) takes its arrays directly for the same reason."""
    changes = 0
    if tissue.counters[COUNTER_HOLDS] > 0:
        changes = resolve_due(tissue, geom, work, params, flags, pos)
        if changes < 0:
            return -1
    if params[CROSSINGS] == REPAIR:
        changes += repair_inversions(tissue, geom, work, params, flags, pos)
    work.calls[CALL_T1_SCAN] += 1
    n = scan_candidates(tissue.junction_alive, geom.length, tissue.prev_length, params[L0],
                        work.candidates, tissue, geom.edge, 0)
    if n > 0 or params[CROSSINGS] == COLLAPSE:
        changes += merge_candidates(tissue, geom, work, params, flags, n)
    return changes
