"""Topological defects of the cell-director field.

Two counts are offered.

``defects`` -- the finder of the paper's Appendix A. For each vertex, the cells at topological
distance 3 (see ``topology``) are ordered counter-clockwise by the angle of the vector from the
vertex to the cell centre (minimum image), and the headless director differences between
consecutive cells, each wrapped into [-pi/2, pi/2], are summed around the ring; the vertex charge
is sum / 2pi (a multiple of 1/2, computed exactly as an integer count of half-turns). Choices the
paper leaves open, made here:

* Director-less cells are left out of the ring (the ring closes over the remaining cells); a
  vertex whose ring keeps fewer than 3 cells has charge 0.
* "Within three cells' distance" of vertex v = a vertex of any cell at topological distance
  <= 3 from v.
* Merging: vertices of the same non-zero charge are grouped greedily, densest first: the vertex
  with the most same-charge vertices within three cells (ties: lowest index) seeds a defect that
  takes every ungrouped same-charge vertex within three cells of the seed; repeat. Seeding at the
  densest vertex puts the seed in the middle of the blob of vertices a defect charges, so one
  defect is not split into several. The position is the mean of the group's positions (minimum
  image about the seed), wrapped into the box.
* Stragglers: the blob of vertices a defect charges is not always within three cells of its
  densest vertex, and the few vertices left over would form a second, spurious defect of the
  same charge next to the first. So a group that touches (a vertex of one shares a cell with a
  vertex of the other) a same-charge group at least twice its size is attached to it (to the
  largest such, groups visited largest first); the defect keeps the position, core and
  alignment of the larger group. Groups of similar size are never joined, so two +1 defects
  stay two. (``join_stragglers=False`` turns this off.)
* ``cells`` of a defect: the cells around the group member nearest to the defect position (the
  three, or four, cells meeting at the core). ``vertices``: the whole group.
* Fringes (a choice beyond the paper, on by default): a vertex whose distance-3 ring cuts
  through the core of a +-1 defect encloses only part of it and reports +-1/2, so the paper's
  algorithm surrounds every integer defect with spurious same-sign half-charge groups. A
  half-charge group one of whose vertices has the core vertex of a same-sign defect of charge
  |q| >= 1 within three cells is taken as such a fringe and dropped
  (``absorb_fringes=False`` keeps them, the paper to the letter; +1 defects are the same either
  way).
* Vortex or aster (+1 only): ``alignment`` = mean over the seed's cells at distance <= 3 (with a
  director) of cos 2(psi_c - theta_c), theta_c the angle of the vector from the defect to the cell
  centre: +1 for directors pointing radially (aster), -1 for tangential directors (vortex).
  ``kind`` is "vortex" if alignment < 0, else "aster"; None for any other charge.

The rings reach about 3.5 length units from their vertex and are read by minimum image, so the
finder needs boxes at least about 8 cells across (12 or more to keep defects apart).

The distance-3 rings overlap and the merging is heuristic, so the charges found need not sum to
zero on the torus. ``fine_charges`` is the exact fine-grained count: the winding over the loop of
the three (four at a four-fold vertex) cells around each vertex. Each junction's pair of cells is
crossed once in each direction by the loops of its two end vertices and the wrapped difference is
odd, so the charges sum to exactly zero for any field. The loops see only 0 and +-1/2 (+-1 at a
four-fold vertex). Skipping a director-less cell would break that pairing, so in this count it
is given psi = 0 instead: a gauge choice that can move charge between the vertices of that cell
but leaves the total over them, and the zero sum, unchanged.
"""
from collections import namedtuple

import numpy as np

from vertex_env._jit import inline_kernel, kernel

from ..periodic import min_image_1d, min_image_scaled_1d, wrap_1d
from .fields import director_angles, half_turns
from .topology import tables_for

STRAGGLER_RATIO = 2  # a group touching a same-charge group this many times larger joins it

Defect = namedtuple("Defect", ["charge", "x", "y", "kind", "cells", "vertices", "alignment"])
Defect.__doc__ = """One merged defect: ``charge`` (+-1/2, +-1, ...), position ``x``, ``y`` in the
box, ``kind`` "vortex"/"aster" for +1 (None otherwise), ``cells`` of the core, ``vertices`` merged,
``alignment`` <cos 2(psi - theta_radial)> around it (-1 vortex ... +1 aster)."""


@inline_kernel
def pseudo_angle(dx, dy):
    """A cheap, branch-free monotone stand-in for the angle of (dx, dy), in [-1, 3).

    p = dy / (|dx| + |dy|) grows with the angle on [-pi/2, pi/2] (dx >= 0); 2 - p continues it
    on (pi/2, 3pi/2) (dx < 0). Enough to order cells by angle, with no atan2 and no branch to
    mispredict.
    """
    p = dy / (abs(dx) + abs(dy) + 1e-300)
    return p + (dx < 0.0) * (2.0 - 2.0 * p)


@inline_kernel
def ring_winding(psi, ring, s, m):
    """(defined, 2q): the director angle ``psi`` of the cells ``ring[s:s + m]``, in ring order,
    turns by q full turns of the director (2q half-turns, an integer); NaN angles (cells too
    round to have a director) are skipped, and fewer than 3 defined leaves it undefined."""
    ipi = 1.0 / np.pi
    n = 0
    first = 0.0
    last = 0.0
    turns = 0.0
    for k in range(m):
        p = psi[ring[s + k]]
        if np.isnan(p):
            continue
        if n == 0:
            first = p
        else:
            turns += np.rint((p - last) * ipi)
        last = p
        n += 1
    if n < 3:
        return False, np.int64(0)
    turns += np.rint((first - last) * ipi)
    return True, -np.int64(turns)


@inline_kernel
def _before(key_a, cell_a, key_b, cell_b):
    """The ring order: by angle, ties (cells at one angle) by cell index, so that the sorted
    ring is unique up to rotation and the charge cannot depend on the order found."""
    return key_a < key_b or (key_a == key_b and cell_a < cell_b)


@kernel
def _ring_charges(pos, box, centre, psi, vertex_he, layer_off, ring_order, q2):
    """Twice the paper's charge at every vertex (distance-3 ring, director-less cells skipped).

    ``ring_order``: the tables' scratch copy of the rings (``Tables.ring_order``). Each ring
    only needs its cyclic counter-clockwise order, so a ring is checked for being cyclically
    sorted (by angle, then cell index) and re-sorted in place only if not, which makes the
    next call's check pass in O(ring) time. The charge, a sum of whole half-turns around the
    cycle, is the same for every rotation of the one sorted cycle, so it does not depend on
    what earlier calls left in ``ring_order``.
    """
    lx = box[0]
    ly = box[1]
    ilx = 1.0 / lx
    ily = 1.0 / ly
    size = 64
    for v in range(vertex_he.shape[0]):
        size = max(size, layer_off[v, 3] - layer_off[v, 2])
    key = np.empty(size)
    for v in range(vertex_he.shape[0]):
        q2[v] = 0
        if vertex_he[v] < 0:
            continue
        s = layer_off[v, 2]
        m = layer_off[v, 3] - s
        if m < 3:
            continue
        px = pos[v, 0]
        py = pos[v, 1]
        for k in range(m):
            c = ring_order[s + k]
            key[k] = pseudo_angle(min_image_scaled_1d(centre[c, 0] - px, lx, ilx),
                                   min_image_scaled_1d(centre[c, 1] - py, ly, ily))
        descents = 1 if _before(key[0], ring_order[s], key[m - 1], ring_order[s + m - 1]) else 0
        for k in range(m - 1):
            if _before(key[k + 1], ring_order[s + k + 1], key[k], ring_order[s + k]):
                descents += 1
        if descents > 1:
            for k in range(1, m):  # insertion sort of the ring by (angle, cell)
                a = key[k]
                c = ring_order[s + k]
                i = k
                while i > 0 and _before(a, c, key[i - 1], ring_order[s + i - 1]):
                    key[i] = key[i - 1]
                    ring_order[s + i] = ring_order[s + i - 1]
                    i -= 1
                key[i] = a
                ring_order[s + i] = c
        defined, q = ring_winding(psi, ring_order, s, m)
        if defined:
            q2[v] = q


@kernel
def _fine_charges(vertex_he, vert_cells, vert_deg, psi, q2):
    """Twice the winding over the cells around each vertex (director-less cells: psi = 0)."""
    for v in range(vertex_he.shape[0]):
        q2[v] = 0
        d = vert_deg[v]
        if vertex_he[v] < 0 or d == 0:
            continue
        turns = 0.0
        for i in range(d):
            a = psi[vert_cells[v, i]]
            b = psi[vert_cells[v, (i + 1) % d]]
            if np.isnan(a):
                a = 0.0
            if np.isnan(b):
                b = 0.0
            turns += half_turns(b - a)
        q2[v] = -int(turns)


@kernel
def _merge(q2, pos, box, centre, psi, layer_off, near, near_vert_off, near_vert, vert_deg):
    """Group same-charge vertices within three cells, densest first (see module docstring)."""
    lx = box[0]
    ly = box[1]
    nv = q2.shape[0]
    charged = np.flatnonzero(q2 != 0)
    nq = charged.shape[0]
    density = np.zeros(nq, np.int64)
    for i in range(nq):
        v = charged[i]
        qv = q2[v]
        n = 0
        for k in range(near_vert_off[v], near_vert_off[v + 1]):
            if q2[near_vert[k]] == qv:
                n += 1
        density[i] = n
    order = np.argsort(-density, kind="mergesort")
    label = np.full(nv, -1, np.int64)
    d_q2 = np.zeros(nq, np.int64)
    d_x = np.zeros(nq)
    d_y = np.zeros(nq)
    d_align = np.zeros(nq)
    d_core = np.zeros(nq, np.int64)
    d_seed = np.zeros(nq, np.int64)
    d_off = np.zeros(nq + 1, np.int64)
    members = np.zeros(nq, np.int64)
    nd = 0
    nm = 0
    for i in range(nq):
        v = charged[order[i]]
        if label[v] >= 0:
            continue
        qv = q2[v]
        label[v] = nd
        members[nm] = v
        nm += 1
        sx = 0.0
        sy = 0.0
        for k in range(near_vert_off[v], near_vert_off[v + 1]):
            u = near_vert[k]
            if q2[u] == qv and label[u] < 0:
                label[u] = nd
                members[nm] = u
                nm += 1
                sx += min_image_1d(pos[u, 0] - pos[v, 0], lx)
                sy += min_image_1d(pos[u, 1] - pos[v, 1], ly)
        count = nm - d_off[nd]
        x = pos[v, 0] + sx / count
        y = pos[v, 1] + sy / count
        x = wrap_1d(x, lx)
        y = wrap_1d(y, ly)
        best = v
        best_r2 = np.inf
        for k in range(d_off[nd], nm):
            u = members[k]
            dx = min_image_1d(pos[u, 0] - x, lx)
            dy = min_image_1d(pos[u, 1] - y, ly)
            if dx * dx + dy * dy < best_r2:
                best_r2 = dx * dx + dy * dy
                best = u
        d_q2[nd] = qv
        d_x[nd] = x
        d_y[nd] = y
        d_align[nd] = _alignment(x, y, lx, ly, centre, psi, near, layer_off[v, 0], layer_off[v, 3])
        d_core[nd] = best
        d_seed[nd] = v
        nd += 1
        d_off[nd] = nm
    return (d_q2[:nd], d_x[:nd], d_y[:nd], d_align[:nd], d_core[:nd], d_seed[:nd],
            d_off[:nd + 1], members[:nm])


@kernel
def _alignment(x, y, lx, ly, centre, psi, near, start, stop):
    """Mean cos 2(psi_c - theta_c) over near[start:stop]; theta_c = angle from (x, y) to c."""
    total = 0.0
    n = 0
    for k in range(start, stop):
        c = near[k]
        if np.isnan(psi[c]):
            continue
        dx = min_image_1d(centre[c, 0] - x, lx)
        dy = min_image_1d(centre[c, 1] - y, ly)
        r2 = dx * dx + dy * dy
        if r2 == 0.0:
            continue
        # cos 2(psi - theta) = cos 2psi cos 2theta + sin 2psi sin 2theta
        total += (np.cos(2.0 * psi[c]) * (dx * dx - dy * dy)
                  + np.sin(2.0 * psi[c]) * 2.0 * dx * dy) / r2
        n += 1
    return total / n if n else 0.0


@kernel
def _join(q2, d_off, members, vert_cells, vert_deg, cell_vert_off, cell_vert):
    """Attach straggler groups to the same-charge group they touch (see the module docstring).

    Groups are visited largest first; a group touching (a member sharing a cell with a member
    of) an already kept group of the same charge at least ``STRAGGLER_RATIO`` times its size is
    attached to the largest such group, otherwise it is kept as a defect of its own. Returns the
    kept groups and the CSR of their members (stragglers included).
    """
    nd = d_off.shape[0] - 1
    nv = q2.shape[0]
    label = np.full(nv, -1, np.int64)
    for g in range(nd):
        for k in range(d_off[g], d_off[g + 1]):
            label[members[k]] = g
    size = np.diff(d_off)
    order = np.argsort(-size, kind="mergesort")
    anchor = np.full(nd, -1, np.int64)
    for i in range(nd):
        g = order[i]
        best = -1
        for k in range(d_off[g], d_off[g + 1]):
            u = members[k]
            for j in range(vert_deg[u]):
                c = vert_cells[u, j]
                for m in range(cell_vert_off[c], cell_vert_off[c + 1]):
                    w = cell_vert[m]
                    h = label[w]
                    if h < 0 or h == g or anchor[h] < 0 or q2[w] != q2[u]:
                        continue
                    a = anchor[h]
                    if size[a] >= STRAGGLER_RATIO * size[g] and (best < 0 or size[a] > size[best]):
                        best = a
        anchor[g] = g if best < 0 else best
    final_of = np.full(nd, -1, np.int64)
    kept = np.zeros(nd, np.int64)
    n_final = 0
    for g in range(nd):
        if anchor[g] == g:
            final_of[g] = n_final
            kept[n_final] = g
            n_final += 1
    off = np.zeros(n_final + 1, np.int64)
    for g in range(nd):
        off[final_of[anchor[g]] + 1] += size[g]
    for f in range(n_final):
        off[f + 1] += off[f]
    fill = off[:-1].copy()
    out = np.zeros(members.shape[0], np.int64)
    for g in range(nd):
        f = final_of[anchor[g]]
        for k in range(d_off[g], d_off[g + 1]):
            out[fill[f]] = members[k]
            fill[f] += 1
    return kept[:n_final], off, out


@kernel
def _absorb(d_q2, d_core, near_vert_off, near_vert, d_off, members, nv):
    """parent[k] = the same-sign |charge| >= 1 defect absorbing half-charge defect k, else -1.

    A half-charge group is a fringe of an integer defect when one of its vertices has that
    defect's core vertex within three cells: its distance-3 rings cut through the core.
    """
    nd = d_q2.shape[0]
    mark = np.full(nv, -1, np.int64)
    for k in range(nd):
        if abs(d_q2[k]) >= 2:
            core = d_core[k]
            for i in range(near_vert_off[core], near_vert_off[core + 1]):
                u = near_vert[i]
                if mark[u] < 0:
                    mark[u] = k
    parent = np.full(nd, -1, np.int64)
    for k in range(nd):
        if abs(d_q2[k]) != 1:
            continue
        for i in range(d_off[k], d_off[k + 1]):
            m = mark[members[i]]
            if m >= 0 and d_q2[m] * d_q2[k] > 0:
                parent[k] = m
                break
    return parent


DEFECT_DTYPE = np.dtype([("charge", "f8"), ("x", "f8"), ("y", "f8"), ("kind", "i1"),
                         ("alignment", "f8"), ("core_vertex", "i8"), ("n_vertices", "i8")])
KIND_NONE, KIND_VORTEX, KIND_ASTER = 0, 1, 2
KIND_NAMES = {KIND_NONE: None, KIND_VORTEX: "vortex", KIND_ASTER: "aster"}


def _inputs(sim, directors):
    geom = sim.geometry()
    return geom, director_angles(sim, directors, geom), tables_for(sim.tissue)


def _find(sim, directors, absorb_fringes, join_stragglers):
    geom, psi, tab = _inputs(sim, directors)
    t = sim.tissue
    q2 = np.zeros(len(t.vertex_he), np.int64)
    _ring_charges(t.pos, t.box, geom.centre, psi, t.vertex_he, tab.layer_off, tab.ring_order, q2)
    d_q2, d_x, d_y, d_al, d_core, d_seed, d_off, members = _merge(
        q2, t.pos, t.box, geom.centre, psi, tab.layer_off, tab.near_cells, tab.near_vert_off,
        tab.near_vert, tab.vert_deg)
    if join_stragglers and len(d_q2):
        group, d_off, members = _join(q2, d_off, members, tab.vert_cells, tab.vert_deg,
                                      tab.cell_vert_off, tab.cell_vert)
        d_q2, d_x, d_y, d_al, d_core = (a[group] for a in (d_q2, d_x, d_y, d_al, d_core))
    keep = np.ones(len(d_q2), bool)
    if absorb_fringes and len(d_q2):
        keep = _absorb(d_q2, d_core, tab.near_vert_off, tab.near_vert, d_off, members,
                       len(q2)) < 0
    table = np.zeros(int(keep.sum()), DEFECT_DTYPE)
    table["charge"] = d_q2[keep] / 2.0
    table["x"] = d_x[keep]
    table["y"] = d_y[keep]
    al = d_al[keep]
    table["alignment"] = al
    table["kind"] = np.where(d_q2[keep] == 2, np.where(al < 0, KIND_VORTEX, KIND_ASTER), KIND_NONE)
    table["core_vertex"] = d_core[keep]
    table["n_vertices"] = np.diff(d_off)[keep]
    return table, np.flatnonzero(keep), d_off, members, tab


def ring_charges(sim, directors=None) -> np.ndarray:
    """The paper's charge at every vertex slot (0 for free slots), before merging."""
    geom, psi, tab = _inputs(sim, directors)
    t = sim.tissue
    q2 = np.zeros(len(t.vertex_he), np.int64)
    _ring_charges(t.pos, t.box, geom.centre, psi, t.vertex_he, tab.layer_off, tab.ring_order, q2)
    return q2 / 2.0


def fine_charges(sim, directors=None) -> np.ndarray:
    """Exact fine-grained charge at every vertex slot (three-cell loops); sums to zero."""
    t = sim.tissue
    psi = director_angles(sim, directors)
    tab = tables_for(t)
    q2 = np.zeros(len(t.vertex_he), np.int64)
    _fine_charges(t.vertex_he, tab.vert_cells, tab.vert_deg, psi, q2)
    return q2 / 2.0


def defect_table(sim, directors=None, absorb_fringes=True, join_stragglers=True) -> np.ndarray:
    """The defects as one structured array (``DEFECT_DTYPE``), the cheap form for every step.

    ``kind`` is coded 0 none, 1 vortex, 2 aster. Same arguments as ``defects``.
    """
    return _find(sim, directors, absorb_fringes, join_stragglers)[0]


def defects(sim, directors=None, absorb_fringes=True, join_stragglers=True) -> list:
    """Merged defects of the paper's finder (every charge), as ``Defect`` records.

    ``directors`` (optional): an explicit per-cell field, (nc,) angles with NaN for none or
    (nc, 2) nematic pairs, instead of the cells' own gyration directors.
    ``absorb_fringes``: drop the half-charge groups that are fringes of a same-sign integer
    defect; ``join_stragglers``: attach small same-charge groups to the larger group they touch
    (see the module docstring). Both False gives the paper's algorithm to the letter.
    """
    table, index, d_off, members, tab = _find(sim, directors, absorb_fringes, join_stragglers)
    cores = table["core_vertex"].tolist()
    kinds = [KIND_NAMES[k] for k in table["kind"].tolist()]
    starts = d_off[index].tolist()
    stops = d_off[index + 1].tolist()
    return [Defect(q, x, y, kind, tab.vert_cells[c, :tab.vert_deg[c]].copy(),
                   members[a:b].copy(), al)
            for q, x, y, kind, c, a, b, al in zip(
                table["charge"].tolist(), table["x"].tolist(), table["y"].tolist(), kinds,
                cores, starts, stops, table["alignment"].tolist())]


def total_charge(found) -> float:
    """Sum of the charges of a list of ``Defect`` records or of a ``defect_table``."""
    if isinstance(found, np.ndarray):
        return float(found["charge"].sum())
    return float(sum(d.charge for d in found))
