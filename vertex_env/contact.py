"""The crossing repair's contact: a cell whose sides cross with no junction to collapse.

The repair's T1s (``t1.repair_inversions``) undo a crossing made by a junction that turned
inside out. A cell can also fold over itself with no junction passing through zero: a corner
closing slowly through zero angle at a short junction, a cell pinched at a neck until a corner
lies behind a side three sides round, or a neighbour left crossed by a repair's merge (the
merged vertex moves up to half a junction of ``REPAIR_WATCH`` l0). No topological change
undoes that; an inelastic contact does.

``apply`` runs at the end of every T1 phase under ``crossings="repair"``, on the refreshed cell
table. A cell that is star-shaped about the mean of its corners (``mesh.simplicity``: one pass
over its corners, which every convex cell passes) is simple, and stays so until its corners
may have moved by its slack: it is watched, not tested, until then (``apply``). A cell that
is not gets the exact pair test. Where two sides cross, of the end points that lie behind the
other side (to its right, within its length) the one that passed least far is put back onto
that side's line, ``CONTACT_MARGIN`` l0 inside. The moved vertex's junctions and cells are
refreshed, and those cells are queued to be tested again (a moved vertex can make a neighbour
cross), as far as the queue holds (one entry per junction slot), at most ``MAX_TRIES``
contacts a visit. A crossing deeper than
``CONTACT_REACH`` l0 is left alone: the end-of-call check still stops the run on it. Known
limit: a vertex at the end of a junction about l' long can be caught between three sides, each
push out of one putting it behind another, until the queue is full (the stops at zeta = -0.36,
docs/model.md).

A state with no crossing is never changed, so runs without crossings are bit-identical with
and without the contact. Each contact is logged as ``EVENT_CONTACT`` (time, vertex, the cells
round it, the junction of the side it touched); contacts are not T1s.
"""
import numpy as np

from vertex_env._jit import kernel

from .geometry import cells_geometry, refresh_around_vertex
from .mesh.halfedge import COUNTER_EVENTS, EVENT_CONTACT
from .mesh.simplicity import cell_corners, first_crossing, star_simple, star_slack
from .mesh.topology import log_event
from .parameters import BAD_EDGE, L0, MAX_EDGE, OK

# how deep a crossing the contact undoes (half a junction of the repair's watch, 30 l0: as far
# as a repair's merge moves a vertex), and how far inside the side it puts the vertex, in l0
CONTACT_REACH = 15.0
CONTACT_MARGIN = 1e-3
MAX_TRIES = 8


@kernel
def behind(xy, n, side, corner, best_depth):
    """Depth of ``corner`` behind ``side`` (to its right, projecting within its length), or
    ``best_depth`` if it is not behind it or not shallower than that. Also the side's unit left
    normal."""
    a = side
    b = side + 1 if side + 1 < n else 0
    ex = xy[0, b] - xy[0, a]
    ey = xy[1, b] - xy[1, a]
    l2 = ex * ex + ey * ey
    if not l2 > 0.0:
        return best_depth, 0.0, 0.0
    px = xy[0, corner] - xy[0, a]
    py = xy[1, corner] - xy[1, a]
    cross = ex * py - ey * px
    s = (px * ex + py * ey) / l2
    if cross >= 0.0 or s < 0.0 or s > 1.0:
        return best_depth, 0.0, 0.0
    length = np.sqrt(l2)
    depth = -cross / length
    if depth >= best_depth:
        return best_depth, 0.0, 0.0
    return depth, -ey / length, ex / length


@kernel
def contact_move(xy, n, i, k, reach):
    """For the crossing sides ``i`` and ``k``: the corner to move (or -1 if every end point is
    deeper than ``reach``), the side it touches, its depth and the side's unit left normal."""
    best = -1
    best_side = -1
    depth = reach
    nx = 0.0
    ny = 0.0
    for m in range(4):
        side = i if m < 2 else k
        other = k if m < 2 else i
        corner = other if m % 2 == 0 else (other + 1 if other + 1 < n else 0)
        d, ux, uy = behind(xy, n, side, corner, depth)
        if d < depth:
            best = corner
            best_side = side
            depth = d
            nx = ux
            ny = uy
    return best, best_side, depth, nx, ny


@kernel
def touch(tissue, geom, pos, params, with_shape, c, xy, pending, n_pending):
    """Undo the crossings of cell ``c`` (whose corners ``xy`` holds) one contact at a time, up
    to ``MAX_TRIES``; the cells round every moved vertex go onto ``pending``. Returns (contacts,
    new pending count), contacts -1 on a broken junction."""
    l0 = params[L0]
    contacts = 0
    for _ in range(MAX_TRIES):
        n = cell_corners(geom.cell_edges, geom.sides, geom.edge, c, xy)
        if star_simple(xy, n):
            break
        i, k = first_crossing(xy, n)
        if i < 0:
            break
        corner, side, depth, nx, ny = contact_move(xy, n, i, k, CONTACT_REACH * l0)
        if corner < 0:
            break  # too deep: the end-of-call check stops the run
        v = tissue.he_origin[geom.cell_edges[c, corner]]
        move = depth + CONTACT_MARGIN * l0
        pos[v, 0] += move * nx
        pos[v, 1] += move * ny
        if not refresh_around_vertex(tissue, pos, geom, v, params[MAX_EDGE]):
            return -1, n_pending
        count = np.int64(0)
        fan = geom.changed_cells
        h0 = tissue.vertex_he[v]
        h = h0
        while True:
            fan[count] = tissue.he_cell[h]
            count += 1
            if n_pending < pending.shape[0]:
                pending[n_pending] = tissue.he_cell[h]
                n_pending += 1
            h = tissue.he_prev[h] ^ 1
            if h == h0:
                break
        cells_geometry(tissue, pos, geom, with_shape, fan, count)
        log_event(tissue, np.int64(EVENT_CONTACT), v, fan[0], fan[1], fan[2],
                  fan[3] if count > 3 else np.int64(-1),
                  np.int64(geom.cell_edges[c, side]) >> 1)
        contacts += 1
    return contacts, n_pending


@kernel
def max_travel(pos, pos_prev):
    """The largest distance a vertex moved in the step's update (``pos_prev``: the state the
    step started from; free slots do not move)."""
    d2 = 0.0
    for v in range(pos.shape[0]):
        dx = pos[v, 0] - pos_prev[v, 0]
        dy = pos[v, 1] - pos_prev[v, 1]
        d2 = max(d2, dx * dx + dy * dy)
    return np.sqrt(d2)


@kernel
def apply(tissue, geom, work, params, with_shape, pos, first_event):
    """One contact phase (module docstring): returns the number of contacts made, or -1 if a
    moved vertex broke a junction (the geometry then holds ``BAD_EDGE``).

    The watch: ``work.contact_travel`` adds up, step by step, the largest distance any vertex
    moved in the update, a bound on how far every vertex has moved since. A cell found
    star-shaped when the travel was D stays so, and simple, until the travel exceeds D plus
    its ``star_slack`` (half of it, against round-off): only then (``work.contact_due``), or
    when a T1 event of this phase (logged since ``first_event``) or a contact changed it, is it
    tested again. A cell skipped so is simple, so the watch changes no result, only the cost."""
    xy = work.corners
    due = work.contact_due
    travel = work.contact_travel[0] + max_travel(pos, work.pos_prev)
    work.contact_travel[0] = travel
    events = tissue.events
    for k in range(first_event, min(tissue.counters[COUNTER_EVENTS], events.shape[0])):
        for col in range(3, 7):
            c = np.int64(events[k, col])
            if c >= 0:
                due[c] = -1.0
    pending = work.candidates  # free after the T1 phase
    cell_edges = geom.cell_edges
    sides = geom.sides
    edge = geom.edge
    n_pending = np.int64(0)
    contacts = 0
    for c in range(sides.shape[0]):
        if due[c] > travel:
            continue
        n = cell_corners(cell_edges, sides, edge, c, xy)
        slack = star_slack(xy, n)
        if slack > 0.0:
            due[c] = travel + 0.5 * slack
            continue
        due[c] = travel  # not star-shaped: tested again next step
        if first_crossing(xy, n)[0] < 0:
            continue
        made, n_pending = touch(tissue, geom, pos, params, with_shape, c, xy, pending,
                                n_pending)
        if made < 0:
            geom.diag[0] = BAD_EDGE
            return -1
        contacts += made
    # the cells round the moved vertices, again (a queue: a cell there may move a vertex of
    # another), as far as the queue holds; each is tested again next step
    read = np.int64(0)
    while read < n_pending:
        c = pending[read]
        due[c] = travel
        made, n_pending = touch(tissue, geom, pos, params, with_shape, c, xy, pending,
                                n_pending)
        read += 1
        if made < 0:
            geom.diag[0] = BAD_EDGE
            return -1
        contacts += made
    geom.diag[0] = OK
    return contacts
