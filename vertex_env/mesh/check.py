"""One structural validator for a tissue: every invariant the core must keep, checked at once.

Raises ``TopologyError`` naming the first broken invariant. Runs in NumPy (tests call it after
every kind of event; it is not on the hot path).
"""
import numpy as np

from .halfedge import COUNTER_FREE_J, COUNTER_FREE_V, COUNTER_HOLDS, ccw_next


class TopologyError(RuntimeError):
    """A tissue broke one of the core's invariants."""


def _fail(msg):
    raise TopologyError(msg)


def check_tissue(tissue, areas=None, area_tolerance=1e-9):
    """Check closed CCW cells, twins, vertex fans of degree 3 or 4, V - E + F = 0, free slots,
    and (given per-cell ``areas``) positive areas summing to the box area."""
    t = tissue
    nj = len(t.junction_alive)
    alive_j = t.junction_alive.astype(bool)
    live_h = np.repeat(alive_j, 2)
    hs = np.flatnonzero(live_h)
    alive_v = t.vertex_he >= 0
    nv_live, nj_live, nc = int(alive_v.sum()), int(alive_j.sum()), len(t.cell_he)

    # half-edges
    for name in ("he_origin", "he_next", "he_prev", "he_cell"):
        arr = getattr(t, name)
        if np.any(arr[hs] < 0):
            h = int(hs[np.flatnonzero(arr[hs] < 0)[0]])
            _fail(f"live half-edge {h} has no {name[3:]}")
    if np.any(~live_h[t.he_next[hs]]) or np.any(~live_h[t.he_prev[hs]]):
        _fail("a live half-edge links to a dead one")
    if np.any(t.he_prev[t.he_next[hs]] != hs) or np.any(t.he_next[t.he_prev[hs]] != hs):
        h = int(hs[np.flatnonzero((t.he_prev[t.he_next[hs]] != hs)
                                  | (t.he_next[t.he_prev[hs]] != hs))[0]])
        _fail(f"next/prev of half-edge {h} disagree")
    if np.any(t.he_cell[t.he_next[hs]] != t.he_cell[hs]):
        _fail("a cell loop leaves its cell")
    if np.any(t.he_origin[t.he_next[hs]] != t.he_origin[hs ^ 1]):
        h = int(hs[np.flatnonzero(t.he_origin[t.he_next[hs]] != t.he_origin[hs ^ 1])[0]])
        _fail(f"half-edge {h}: the next half-edge does not start where it ends")
    if np.any(t.he_shift[hs] != -t.he_shift[hs ^ 1]):
        _fail("a half-edge's periodic shift is not minus its twin's")
    if np.any(t.he_cell[hs] == t.he_cell[hs ^ 1]):
        j = int(hs[np.flatnonzero(t.he_cell[hs] == t.he_cell[hs ^ 1])[0]]) >> 1
        _fail(f"junction {j} has the same cell on both sides")
    if np.any(~alive_v[t.he_origin[hs]]):
        _fail("a live half-edge starts at a free vertex slot")

    # cells: closed loops that cover every half-edge once, not winding around the torus
    seen = np.zeros(2 * nj, bool)
    for c in range(nc):
        h0 = int(t.cell_he[c])
        if h0 < 0 or not live_h[h0] or t.he_cell[h0] != c:
            _fail(f"cell {c} has no valid first half-edge")
        h, n, shift = h0, 0, np.zeros(2, np.int64)
        while True:
            if seen[h]:
                _fail(f"cell {c}: half-edge {h} is visited twice (the loop does not close)")
            seen[h] = True
            shift += t.he_shift[h]
            n += 1
            h = int(t.he_next[h])
            if h == h0:
                break
        if n < 3:
            _fail(f"cell {c} has {n} sides")
        if np.any(shift != 0):
            _fail(f"cell {c} winds around the periodic box (shift sum {shift})")
    if not np.array_equal(seen, live_h):
        _fail("some live half-edges belong to no cell loop")

    # vertices: one fan of 3 or 4 outgoing half-edges; four-fold vertices are held
    outgoing = np.bincount(t.he_origin[hs], minlength=len(t.vertex_he))
    held = set(int(v) for v in t.holds[: t.counters[COUNTER_HOLDS]])
    for v in np.flatnonzero(alive_v):
        h0 = int(t.vertex_he[v])
        if not live_h[h0] or t.he_origin[h0] != v:
            _fail(f"vertex {v}: its half-edge does not leave it")
        h, n = h0, 0
        while True:
            n += 1
            h = int(ccw_next(t, h))
            if h == h0 or n > 8:
                break
        if n != outgoing[v]:
            _fail(f"vertex {v}: its fan has {n} half-edges but {outgoing[v]} leave it")
        if n not in (3, 4):
            _fail(f"vertex {v} has degree {n}")
        if (n == 4) != (t.hold_release[v] >= 0) or (n == 4) != (int(v) in held):
            _fail(f"vertex {v}: degree {n} but hold state {t.hold_release[v]}")
    if np.any(outgoing[~alive_v] != 0):
        _fail("a free vertex slot still has half-edges")

    # counts
    if nv_live - nj_live + nc != 0:
        _fail(f"V - E + F = {nv_live - nj_live + nc} (V={nv_live}, E={nj_live}, F={nc})")
    if t.counters[COUNTER_FREE_V] != len(alive_v) - nv_live:
        _fail("free vertex list out of step with the dead slots")
    if t.counters[COUNTER_FREE_J] != nj - nj_live:
        _fail("free junction list out of step with the dead slots")

    if areas is not None:
        areas = np.asarray(areas)
        if not np.all(areas > 0):
            _fail(f"cell {int(np.flatnonzero(~(areas > 0))[0])} has non-positive area")
        box_area = float(t.box[0] * t.box[1])
        if abs(areas.sum() - box_area) > area_tolerance * box_area:
            _fail(f"total cell area {areas.sum():.12g} differs from the box area {box_area:.12g}")
