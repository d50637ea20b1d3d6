"""Neighbour tables of a tissue's topology, built once per topology and cached.

The defect finder needs, for every vertex, the cells at topological distance 1, 2 and 3
(distance 1 = the cells that share the vertex, distance k+1 = edge neighbours of distance-k cells
not yet counted). These depend only on the half-edge connectivity, so they are built by a compiled
breadth-first search and cached under a 64-bit fingerprint of the half-edge arrays: a T1 merge
or resolution changes the fingerprint and the tables are rebuilt on the next call; positions do
not enter. The fingerprint costs one pass over the half-edges (a few microseconds at 32x32) and
is safer than an event counter (it also sees checkpoints, copies and tissues edited by hand).

The tables are read-only for every observable, except ``ring_order``: the defect finder's
scratch copy of the distance-3 rings, which it keeps sorted by angle from one call to the next
only to save work (its results are the same whatever order it finds there).
"""
from collections import OrderedDict, namedtuple

import numpy as np

from vertex_env._jit import kernel

from ..mesh.cells import cell_table

Tables = namedtuple("Tables", [
    "cell_vert_off", "cell_vert",   # CSR: vertices of cell c in CCW order
    "cell_nb_off", "cell_nb",       # CSR: edge-neighbour cells of cell c (CCW, may repeat)
    "vert_cells", "vert_deg",       # (nv, 4) cells around vertex v CCW (-1 padded), degree
    "layer_off", "near_cells",      # near_cells[layer_off[v, k]:layer_off[v, k+1]] = distance k+1
    "sides",                        # (nc,) number of sides of each cell
    "near_vert_off", "near_vert",   # CSR: vertices of the cells at distance <= 3 (v included)
    "ring_order",                   # scratch: near_cells with the distance-3 rings sorted
])
Tables.__doc__ = "Topology tables; see the module docstring. Build with ``tables_for(tissue)``."

MAX_DEGREE = 4
RING_DEPTH = 3
_CACHE = OrderedDict()
_CACHE_SIZE = 16


@kernel
def topology_fingerprint(he_origin, he_next, he_cell):
    """A 64-bit hash of the connectivity (not of the positions): sum_h key_h * w_h mod 2^64.

    The half-edge permutations determine the whole combinatorial map (cells are the orbits of
    ``he_next``, vertices those of ``twin(prev)``), and every T1 merge or resolution rewires them.
    ``w_h`` are odd position-dependent weights; the terms are independent, so the loop pipelines
    (a few microseconds at 32x32).
    """
    acc = np.int64(0)
    w = np.int64(-7046029254386353131)
    step = np.int64(-4658895280553007686)
    for i in range(he_next.shape[0]):
        key = he_next[i] ^ (he_origin[i] << 21) ^ (he_cell[i] << 42)
        acc += key * w
        w += step
    return acc


@kernel
def _vertex_tables(he_prev, he_cell, vertex_he):
    nv = vertex_he.shape[0]
    cells = np.full((nv, MAX_DEGREE), -1, np.int64)
    deg = np.zeros(nv, np.int64)
    for v in range(nv):
        h0 = vertex_he[v]
        if h0 < 0:
            continue
        h = h0
        n = 0
        while True:
            if n < MAX_DEGREE:
                cells[v, n] = he_cell[h]
            n += 1
            h = he_prev[h] ^ 1
            if h == h0 or n > 64:
                break
        deg[v] = n
    return cells, deg


@kernel
def _rings(vert_cells, vert_deg, nb_off, nb, nc, capacity):
    """Breadth-first layers of cells around every vertex; returns (layer_off, cells, ok)."""
    nv = vert_cells.shape[0]
    layer_off = np.zeros((nv, RING_DEPTH + 1), np.int64)
    out = np.zeros(capacity, np.int64)
    stamp = np.full(nc, -1, np.int64)
    k = 0
    for v in range(nv):
        layer_off[v, 0] = k
        if vert_deg[v] == 0:
            for d in range(1, RING_DEPTH + 1):
                layer_off[v, d] = k
            continue
        for i in range(min(vert_deg[v], MAX_DEGREE)):
            c = vert_cells[v, i]
            if stamp[c] != v:
                if k >= capacity:
                    return layer_off, out, False
                stamp[c] = v
                out[k] = c
                k += 1
        layer_off[v, 1] = k
        for d in range(1, RING_DEPTH):
            start = layer_off[v, d - 1]
            stop = layer_off[v, d]
            for i in range(start, stop):
                c = out[i]
                for m in range(nb_off[c], nb_off[c + 1]):
                    e = nb[m]
                    if stamp[e] != v:
                        if k >= capacity:
                            return layer_off, out, False
                        stamp[e] = v
                        out[k] = e
                        k += 1
            layer_off[v, d + 1] = k
    return layer_off, out[:k].copy(), True


@kernel
def _near_vertices(layer_off, near, cell_vert_off, cell_vert, nv, capacity):
    """The distinct vertices of every vertex's cells at distance <= 3 (its own included)."""
    off = np.zeros(nv + 1, np.int64)
    out = np.zeros(capacity, np.int64)
    stamp = np.full(nv, -1, np.int64)
    k = 0
    for v in range(nv):
        for i in range(layer_off[v, 0], layer_off[v, RING_DEPTH]):
            c = near[i]
            for m in range(cell_vert_off[c], cell_vert_off[c + 1]):
                u = cell_vert[m]
                if stamp[u] != v:
                    if k >= capacity:
                        return off, out, False
                    stamp[u] = v
                    out[k] = u
                    k += 1
        off[v + 1] = k
    return off, out[:k].copy(), True


def build_tables(tissue) -> Tables:
    """All neighbour tables of ``tissue`` (a ``mesh.halfedge.Tissue``), uncached."""
    vert_off, half_edges = cell_table(tissue)
    vert = tissue.he_origin[half_edges]  # the vertices of each cell, CCW
    nb = tissue.he_cell[half_edges ^ 1]  # the cell across each of its edges
    vert_cells, vert_deg = _vertex_tables(tissue.he_prev, tissue.he_cell, tissue.vertex_he)
    nc = len(tissue.cell_he)
    capacity = 32 * len(tissue.vertex_he) + 64
    while True:
        layer_off, near, ok = _rings(vert_cells, vert_deg, vert_off, nb, nc, capacity)
        if ok:
            break
        capacity *= 2
    nv = len(tissue.vertex_he)
    capacity = 96 * nv + 64
    while True:
        nvert_off, nvert, ok = _near_vertices(layer_off, near, vert_off, vert, nv, capacity)
        if ok:
            break
        capacity *= 2
    return Tables(vert_off, vert, vert_off, nb, vert_cells, vert_deg, layer_off, near,
                  np.diff(vert_off), nvert_off, nvert, near.copy())


def fingerprint(tissue) -> int:
    return int(topology_fingerprint(tissue.he_origin, tissue.he_next, tissue.he_cell))


def tables_for(tissue) -> Tables:
    """Cached ``build_tables``: rebuilt only when the connectivity changes (e.g. after a T1)."""
    key = (len(tissue.vertex_he), len(tissue.junction_alive), len(tissue.cell_he),
           fingerprint(tissue))
    tables = _CACHE.get(key)
    if tables is None:
        tables = build_tables(tissue)
        _CACHE[key] = tables
        if len(_CACHE) > _CACHE_SIZE:
            _CACHE.popitem(last=False)
    else:
        _CACHE.move_to_end(key)
    return tables


def clear_cache() -> None:
    """Drop every cached table (frees memory; results never depend on the cache)."""
    _CACHE.clear()
