"""The paper's defect finder on the vertices near a point, in one compiled pass.

``DefectPlacement`` needs the +1 defects near its target, every control step. The finder of
``observables.defects`` (the paper's Appendix A) costs about twice a control step of the 24 x 24
tissue at dt = 0.05, mostly in rebuilding the distance-3 neighbour tables of every vertex after
each T1. This kernel runs the same algorithm (distance-3 rings ordered by the angle of the cell
centres, their winding; same-charge vertices merged densest first; stragglers joined; fringes of
integer defects absorbed; vortex / aster alignment) but only for the vertices within ``radius``
of a point, breadth-first from the cell table the simulation keeps, with nothing cached between
calls (so no result depends on earlier calls).

A defect whose vertices and their distance-3 rings (about 3.5 length units) lie inside the
window is found exactly as the whole-tissue finder finds it (same charge, group, core, kind; its
position to rounding: the members are summed in another order); a defect at the edge of the
window may be cut (fewer vertices, a shifted position) or missed. ``tests/envs/test_finder.py``
compares the two on warmed-up tissues. ``placement`` adds what DefectPlacement-v1 needs: the
distance from the target to the nearest +1 defect, the defect rows of the observation, the
placement term.
"""
import numpy as np
from numba import prange

from vertex_env._jit import kernel, parallel_kernel

from ..observables.defects import pseudo_angle, ring_winding
from ..periodic import min_image_1d

STRAGGLER_RATIO = 2  # as observables.defects: a group touching one this many times larger joins it
RING_CAPACITY = 96   # cells within distance 3 of a vertex (about 30 in a hexagonal tissue)


@kernel
def _near_vertices(i, layer_off, near, he_origin, cell_edges, sides, vstamp, tick, out):
    """The distinct vertices of the cells at distance <= 3 of window vertex ``i`` (its own
    included), in the order of its cells and of each cell's vertices; returns their count."""
    n = 0
    for k in range(layer_off[i, 0], layer_off[i, 3]):
        c = near[k]
        for m in range(sides[c]):
            u = he_origin[np.int64(cell_edges[c, m])]
            if vstamp[u] != tick:
                vstamp[u] = tick
                out[n] = u
                n += 1
    return n


@kernel
def local_defects(he_origin, he_prev, he_cell, vertex_he, pos, box, cell_edges, sides, centre,
                  director, tx, ty, radius, absorb_fringes, join_stragglers, scratch_i,
                  scratch_f, out_q2, out_x, out_y, out_align, out_core):
    """The defects of the vertices within ``radius`` of (tx, ty); returns how many were written
    to ``out_*`` (twice the charge, position, alignment, core vertex), or -1 if a ring
    overflowed ``RING_CAPACITY``. ``scratch_i`` int64 (9 nv + nc + RING_CAPACITY nv) and
    ``scratch_f`` float64 (nc + RING_CAPACITY) are work space."""
    nv = vertex_he.shape[0]
    nc = sides.shape[0]
    lx = box[0]
    ly = box[1]
    ilx = 1.0 / lx
    ily = 1.0 / ly
    # work space, carved out of the two scratch arrays
    wlist = scratch_i[0:nv]
    windex = scratch_i[nv:2 * nv]
    q2 = scratch_i[2 * nv:3 * nv]
    label = scratch_i[3 * nv:4 * nv]
    vstamp = scratch_i[4 * nv:5 * nv]
    charged = scratch_i[5 * nv:6 * nv]
    order = scratch_i[6 * nv:7 * nv]
    members = scratch_i[7 * nv:8 * nv]
    cstamp = scratch_i[9 * nv:9 * nv + nc]
    near = scratch_i[9 * nv + nc:]
    psi = scratch_f[0:nc]
    key = scratch_f[nc:]
    layer_off = np.empty((nv, 4), np.int64)
    tmp_c = np.empty(key.shape[0], np.int64)
    tmp_k = np.empty(key.shape[0])
    for c in range(nc):
        cstamp[c] = -1
        d0 = director[c, 0]
        d1 = director[c, 1]
        psi[c] = np.nan if (d0 == 0.0 and d1 == 0.0) else 0.5 * np.arctan2(d1, d0)
    # ---- the window
    nw = 0
    r2 = radius * radius
    for v in range(nv):
        q2[v] = 0
        label[v] = -1
        vstamp[v] = -1
        windex[v] = -1
        if vertex_he[v] < 0:
            continue
        dx = min_image_1d(pos[v, 0] - tx, lx)
        dy = min_image_1d(pos[v, 1] - ty, ly)
        if dx * dx + dy * dy <= r2:
            wlist[nw] = v
            windex[v] = nw
            nw += 1
    # ---- distance-1..3 cell layers of every window vertex (breadth first, as the tables)
    k = 0
    cap = near.shape[0]
    for i in range(nw):
        v = wlist[i]
        layer_off[i, 0] = k
        h0 = vertex_he[v]
        h = h0
        deg = 0
        while True:
            if deg < 4:
                c = he_cell[h]
                if cstamp[c] != v:
                    if k >= cap:
                        return -1
                    cstamp[c] = v
                    near[k] = c
                    k += 1
            deg += 1
            h = he_prev[h] ^ 1
            if h == h0 or deg > 64:
                break
        layer_off[i, 1] = k
        for d in range(1, 3):
            for j in range(layer_off[i, d - 1], layer_off[i, d]):
                c = near[j]
                for m in range(sides[c]):
                    e = he_cell[np.int64(cell_edges[c, m]) ^ 1]
                    if cstamp[e] != v:
                        if k >= cap:
                            return -1
                        cstamp[e] = v
                        near[k] = e
                        k += 1
            layer_off[i, d + 1] = k
        if layer_off[i, 3] - layer_off[i, 0] > key.shape[0]:
            return -1
    # ---- ring charges: the winding over the distance-3 layer, ordered by angle
    for i in range(nw):
        v = wlist[i]
        s = layer_off[i, 2]
        m = layer_off[i, 3] - s
        if m < 3:
            continue
        px = pos[v, 0]
        py = pos[v, 1]
        for j in range(m):
            c = near[s + j]
            dx = centre[c, 0] - px
            dy = centre[c, 1] - py
            key[j] = pseudo_angle(dx - lx * np.rint(dx * ilx), dy - ly * np.rint(dy * ily))
        descents = 1 if key[0] < key[m - 1] else 0
        lowest = 0
        for j in range(m - 1):
            if key[j + 1] < key[j]:
                descents += 1
            if key[j + 1] < key[lowest]:
                lowest = j + 1
        if descents > 1:
            # the breadth-first order runs round the vertex with a few local swaps: start the
            # ring at its lowest angle, then an insertion sort has only those swaps to undo
            for j in range(m):
                tmp_c[j] = near[s + (lowest + j) % m]
                tmp_k[j] = key[(lowest + j) % m]
            for j in range(m):
                near[s + j] = tmp_c[j]
                key[j] = tmp_k[j]
            for j in range(1, m):
                a = key[j]
                c = near[s + j]
                t = j
                while t > 0 and key[t - 1] > a:
                    key[t] = key[t - 1]
                    near[s + t] = near[s + t - 1]
                    t -= 1
                key[t] = a
                near[s + t] = c
        defined, q = ring_winding(psi, near, s, m)
        if defined:
            q2[v] = q
    # ---- merge same-charge vertices, densest first
    nq = 0
    for i in range(nw):
        if q2[wlist[i]] != 0:
            charged[nq] = wlist[i]
            nq += 1
    tick = 0
    density = np.zeros(nq, np.int64)
    # the near vertices of every charged vertex, once (CSR; ``cslot[v]`` = its row)
    nv_off = np.zeros(nq + 1, np.int64)
    nv_buf = np.empty(nq * 6 * RING_CAPACITY, np.int64)
    cslot = label  # free until the grouping below: the row of each charged vertex
    for a in range(nq):
        v = charged[a]
        cslot[v] = a
        tick += 1
        cnt = _near_vertices(windex[v], layer_off, near, he_origin, cell_edges, sides, vstamp,
                             tick, nv_buf[nv_off[a]:])
        nv_off[a + 1] = nv_off[a] + cnt
        d = 0
        qv = q2[v]
        for j in range(nv_off[a], nv_off[a + 1]):
            if q2[nv_buf[j]] == qv:
                d += 1
        density[a] = d
        order[a] = a
    rows = np.empty(nv, np.int64)
    for a in range(nq):
        rows[charged[a]] = a
        label[charged[a]] = -1
    for a in range(1, nq):  # stable sort by decreasing density
        x = order[a]
        t = a
        while t > 0 and density[order[t - 1]] < density[x]:
            order[t] = order[t - 1]
            t -= 1
        order[t] = x
    d_q2 = np.zeros(nq, np.int64)
    d_x = np.zeros(nq)
    d_y = np.zeros(nq)
    d_al = np.zeros(nq)
    d_core = np.zeros(nq, np.int64)
    d_off = np.zeros(nq + 1, np.int64)
    nd = 0
    nm = 0
    for a in range(nq):
        v = charged[order[a]]
        if label[v] >= 0:
            continue
        qv = q2[v]
        label[v] = nd
        members[nm] = v
        nm += 1
        sx = 0.0
        sy = 0.0
        row = rows[v]
        for j in range(nv_off[row], nv_off[row + 1]):
            u = nv_buf[j]
            if q2[u] == qv and label[u] < 0:
                label[u] = nd
                members[nm] = u
                nm += 1
                sx += min_image_1d(pos[u, 0] - pos[v, 0], lx)
                sy += min_image_1d(pos[u, 1] - pos[v, 1], ly)
        count = nm - d_off[nd]
        x = pos[v, 0] + sx / count
        y = pos[v, 1] + sy / count
        x -= lx * np.floor(x / lx)
        y -= ly * np.floor(y / ly)
        best = v
        best_r2 = np.inf
        for j in range(d_off[nd], nm):
            u = members[j]
            dx = min_image_1d(pos[u, 0] - x, lx)
            dy = min_image_1d(pos[u, 1] - y, ly)
            if dx * dx + dy * dy < best_r2:
                best_r2 = dx * dx + dy * dy
                best = u
        i = windex[v]
        total = 0.0
        nal = 0
        for j in range(layer_off[i, 0], layer_off[i, 3]):
            c = near[j]
            if np.isnan(psi[c]):
                continue
            dx = min_image_1d(centre[c, 0] - x, lx)
            dy = min_image_1d(centre[c, 1] - y, ly)
            rr = dx * dx + dy * dy
            if rr == 0.0:
                continue
            total += (np.cos(2.0 * psi[c]) * (dx * dx - dy * dy)
                      + np.sin(2.0 * psi[c]) * 2.0 * dx * dy) / rr
            nal += 1
        d_q2[nd] = qv
        d_x[nd] = x
        d_y[nd] = y
        d_al[nd] = total / nal if nal else 0.0
        d_core[nd] = best
        nd += 1
        d_off[nd] = nm
    # ---- stragglers: a group touching a same-charge group twice its size joins it
    anchor = np.full(nd, -1, np.int64)
    size = np.zeros(nd, np.int64)
    for g in range(nd):
        size[g] = d_off[g + 1] - d_off[g]
        order[g] = g
    if join_stragglers:
        for a in range(1, nd):  # stable sort by decreasing size
            x = order[a]
            t = a
            while t > 0 and size[order[t - 1]] < size[x]:
                order[t] = order[t - 1]
                t -= 1
            order[t] = x
        for a in range(nd):
            g = order[a]
            best = -1
            for j in range(d_off[g], d_off[g + 1]):
                u = members[j]
                h0 = vertex_he[u]
                h = h0
                deg = 0
                while True:
                    if deg < 4:
                        c = he_cell[h]
                        for mm in range(sides[c]):
                            w = he_origin[np.int64(cell_edges[c, mm])]
                            hw = label[w]
                            if hw < 0 or hw == g or anchor[hw] < 0 or q2[w] != q2[u]:
                                continue
                            an = anchor[hw]
                            if size[an] >= STRAGGLER_RATIO * size[g] and (
                                    best < 0 or size[an] > size[best]):
                                best = an
                    deg += 1
                    h = he_prev[h] ^ 1
                    if h == h0 or deg > 64:
                        break
            anchor[g] = g if best < 0 else best
    else:
        for g in range(nd):
            anchor[g] = g
    # final groups (anchors, in increasing order) and their members, stragglers included
    final_of = np.full(nd, -1, np.int64)
    n_final = 0
    for g in range(nd):
        if anchor[g] == g:
            final_of[g] = n_final
            n_final += 1
    f_off = np.zeros(n_final + 1, np.int64)
    for g in range(nd):
        f_off[final_of[anchor[g]] + 1] += size[g]
    for f in range(n_final):
        f_off[f + 1] += f_off[f]
    fill = f_off[:-1].copy()
    f_members = np.zeros(max(nm, 1), np.int64)
    for g in range(nd):
        f = final_of[anchor[g]]
        for j in range(d_off[g], d_off[g + 1]):
            f_members[fill[f]] = members[j]
            fill[f] += 1
    kept = np.zeros(n_final, np.int64)
    for g in range(nd):
        if anchor[g] == g:
            kept[final_of[g]] = g
    # ---- fringes: half-charge groups within reach of a same-sign integer defect's core
    keep = np.ones(n_final, np.bool_)
    if absorb_fringes and n_final > 0:
        for v in range(nv):
            label[v] = -1  # now: the integer defect marking each vertex
        for f in range(n_final):
            g = kept[f]
            if abs(d_q2[g]) >= 2:
                row = rows[d_core[g]]
                for j in range(nv_off[row], nv_off[row + 1]):
                    if label[nv_buf[j]] < 0:
                        label[nv_buf[j]] = f
        for f in range(n_final):
            g = kept[f]
            if abs(d_q2[g]) != 1:
                continue
            for j in range(f_off[f], f_off[f + 1]):
                mk = label[f_members[j]]
                if mk >= 0 and d_q2[kept[mk]] * d_q2[g] > 0:
                    keep[f] = False
                    break
    n_out = 0
    for f in range(n_final):
        if not keep[f]:
            continue
        g = kept[f]
        out_q2[n_out] = d_q2[g]
        out_x[n_out] = d_x[g]
        out_y[n_out] = d_y[g]
        out_align[n_out] = d_al[g]
        out_core[n_out] = d_core[g]
        n_out += 1
    return n_out


@kernel
def placement(tissue, geom, mode, target, radius, kind, sigma, weight, absorb_fringes,
              join_stragglers, o_defects, o_mask, rows, obs, terms, found, scratch_i, scratch_f,
              out_q2, out_x, out_y, out_align, out_core):
    """DefectPlacement's part of a measurement, for one replica: the defects near the target
    (``local_defects``), the distance to the nearest +1 of ``kind`` (0 any, 1 vortex, 2 aster)
    into ``found[0]`` (inf if none), the number of defects into ``found[1]``, their table into
    the observation (``rows`` rows at offsets ``o_defects`` and ``o_mask``, in either order in
    the buffer; nearest to the target first, ties by charge, highest first) and, after a step
    (``mode`` 1), the placement term ``weight * exp(-d^2 / 2 sigma^2)`` into ``terms[0]``."""
    lx = tissue.box[0]
    ly = tissue.box[1]
    tx = target[0]
    ty = target[1]
    n = local_defects(tissue.he_origin, tissue.he_prev, tissue.he_cell, tissue.vertex_he,
                      tissue.pos, tissue.box, geom.cell_edges, geom.sides, geom.centre,
                      geom.director, tx, ty, radius, absorb_fringes, join_stragglers, scratch_i,
                      scratch_f, out_q2, out_x, out_y, out_align, out_core)
    if n < 0:  # a ring overflowed: no defect reported (the env warns)
        n = 0
        found[2] = 1.0
    else:
        found[2] = 0.0
    dist = np.empty(n)
    order = np.empty(n, np.int64)
    best = np.inf
    for k in range(n):
        dx = out_x[k] - tx
        dy = out_y[k] - ty
        dx -= lx * np.rint(dx / lx)
        dy -= ly * np.rint(dy / ly)
        dist[k] = np.hypot(dx, dy)
        order[k] = k
        is_kind = kind == 0 or (kind == 1 and out_align[k] < 0) or (kind == 2 and out_align[k] >= 0)
        if out_q2[k] == 2 and is_kind and dist[k] < best:
            best = dist[k]
    for a in range(1, n):  # nearest first, then highest charge (stable)
        x = order[a]
        t = a
        while t > 0 and (dist[order[t - 1]] > dist[x] or (
                dist[order[t - 1]] == dist[x] and out_q2[order[t - 1]] < out_q2[x])):
            order[t] = order[t - 1]
            t -= 1
        order[t] = x
    found[0] = best
    found[1] = n
    if o_defects >= 0:
        for r in range(rows):
            obs[o_mask + r] = 0.0
            for c in range(4):
                obs[o_defects + 4 * r + c] = 0.0
        for r in range(min(n, rows)):
            k = order[r]
            obs[o_defects + 4 * r] = min(max(0.5 * out_q2[k], -2.0), 2.0)
            obs[o_defects + 4 * r + 1] = min(max(out_x[k] / lx, 0.0), 1.0)
            obs[o_defects + 4 * r + 2] = min(max(out_y[k] / ly, 0.0), 1.0)
            obs[o_defects + 4 * r + 3] = min(max(out_align[k], -1.0), 1.0)
            obs[o_mask + r] = 1.0
    if mode == 1:
        p = 0.0 if not np.isfinite(best) else np.exp(-best * best / (2.0 * sigma * sigma))
        terms[0] = weight * p + 0.0
    return n


@kernel
def placement_list(tissues, geoms, active, targets, radius, kind, sigma, weights,
                   absorb_fringes, join_stragglers, o_defects, o_mask, rows, obs, terms, found,
                   scratch_i, scratch_f, out_q2, out_x, out_y, out_align, out_core):
    """``placement`` of every replica with ``active[b]`` != 0, one after another."""
    for b in range(len(tissues)):
        if active[b] != 0:
            placement(tissues[b], geoms[b], active[b], targets[b], radius, kind, sigma,
                      weights[b], absorb_fringes, join_stragglers, o_defects, o_mask, rows, obs[b],
                      terms[b], found[b], scratch_i[b], scratch_f[b], out_q2[b], out_x[b],
                      out_y[b], out_align[b], out_core[b])


@parallel_kernel
def placement_batch(tissues, geoms, active, targets, radius, kind, sigma, weights,
                    absorb_fringes, join_stragglers, o_defects, o_mask, rows, obs, terms, found,
                    scratch_i, scratch_f, out_q2, out_x, out_y, out_align, out_core):
    """``placement_list`` in parallel over replicas."""
    n = np.int64(len(tissues))
    for i in prange(n):
        b = np.int64(i)
        if active[b] == 0:
            continue
        placement(tissues[b], geoms[b], active[b], targets[b], radius, kind, sigma, weights[b],
                  absorb_fringes, join_stragglers, o_defects, o_mask, rows, obs[b], terms[b],
                  found[b], scratch_i[b], scratch_f[b], out_q2[b], out_x[b], out_y[b],
                  out_align[b], out_core[b])


class FinderScratch:
    """The work arrays and outputs of ``placement`` for B replicas of one tissue size."""

    def __init__(self, b, nv, nc):
        self.scratch_i = np.zeros((b, 9 * nv + nc + RING_CAPACITY * nv), np.int64)
        self.scratch_f = np.zeros((b, nc + RING_CAPACITY))
        self.q2 = np.zeros((b, nv), np.int64)
        self.x = np.zeros((b, nv))
        self.y = np.zeros((b, nv))
        self.align = np.zeros((b, nv))
        self.core = np.zeros((b, nv), np.int64)
        self.found = np.zeros((b, 3))  # distance to the nearest +1, defect count, overflow

    def table(self, i):
        """Replica i's defects of the last call as an ``observables.DEFECT_DTYPE`` table."""
        from ..observables.defects import DEFECT_DTYPE

        n = int(self.found[i, 1])
        table = np.zeros(n, DEFECT_DTYPE)
        q = self.q2[i, :n]
        al = self.align[i, :n]
        table["charge"] = q / 2.0
        table["x"] = self.x[i, :n]
        table["y"] = self.y[i, :n]
        table["alignment"] = al
        table["kind"] = np.where(q == 2, np.where(al < 0, 1, 2), 0)
        table["core_vertex"] = self.core[i, :n]
        return table


def find_near(sim, target, radius, absorb_fringes=True, join_stragglers=True):
    """The defects of ``sim`` within ``radius`` of ``target`` (an ``observables.DEFECT_DTYPE``
    table), or None if a ring overflowed. For tests and scripts; the env uses ``placement``."""
    t = sim.tissue
    geom = sim.geometry()
    nv, nc = len(t.pos), len(t.cell_he)
    fs = FinderScratch(1, nv, nc)
    n = local_defects(t.he_origin, t.he_prev, t.he_cell, t.vertex_he, t.pos, t.box,
                      geom.cell_edges, geom.sides, geom.centre, geom.director, float(target[0]),
                      float(target[1]), float(radius), absorb_fringes, join_stragglers,
                      fs.scratch_i[0], fs.scratch_f[0], fs.q2[0], fs.x[0], fs.y[0], fs.align[0],
                      fs.core[0])
    if n < 0:
        return None
    fs.found[0, 1] = n
    return fs.table(0)
