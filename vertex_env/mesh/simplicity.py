"""Are the cells simple polygons? A compiled pass over every cell's pairs of edges.

A cell is simple when no two of its non-adjacent edges cross (proper crossings: the segments
cut each other at interior points). With every cell simple and counter-clockwise and the signed
areas summing to the box area, the cells tile the torus without overlap (the winding numbers of
the cells at any point add up to one), so this pass is what turns "the arrays are consistent"
into "the arrays are a tissue".

It reads the geometry the step loop keeps fresh (the cell table and the per-junction edge
vectors), so it needs no position look-ups: convex cells (most of them) cost one pass over their
corners, the others a test of every pair of edges.
"""
import numpy as np

from vertex_env._jit import kernel


@kernel
def _cross(ox, oy, ax, ay, bx, by):
    return (ax - ox) * (by - oy) - (ay - oy) * (bx - ox)


@kernel
def _polygon_is_simple(xs, ys, n):
    # fast path: every corner turns left and the edge directions go once round -> convex
    left = 0
    turns = 0
    for i in range(n):
        i1 = i + 1 if i + 1 < n else 0
        i2 = i1 + 1 if i1 + 1 < n else 0
        if _cross(xs[i], ys[i], xs[i1], ys[i1], xs[i2], ys[i2]) > 0.0:
            left += 1
        if (ys[i1] - ys[i] < 0.0) != (ys[i2] - ys[i1] < 0.0):
            turns += 1
    if left == n and turns <= 2:
        return True
    for i in range(n):
        i2 = i + 1 if i + 1 < n else 0
        for k in range(i + 2, n):
            k2 = k + 1 if k + 1 < n else 0
            if k2 == i:
                continue  # adjacent through the closing edge
            d1 = _cross(xs[i], ys[i], xs[i2], ys[i2], xs[k], ys[k])
            d2 = _cross(xs[i], ys[i], xs[i2], ys[i2], xs[k2], ys[k2])
            if d1 * d2 >= 0.0:
                continue
            d3 = _cross(xs[k], ys[k], xs[k2], ys[k2], xs[i], ys[i])
            d4 = _cross(xs[k], ys[k], xs[k2], ys[k2], xs[i2], ys[i2])
            if d3 * d4 < 0.0:
                return False
    return True


@kernel
def self_intersecting_cells(cell_edges, sides, edge, out):
    """Write the cells that are not simple polygons into ``out``; return how many there are.

    ``cell_edges[c, :sides[c]]``: the half-edges of cell c in order (``Geometry``);
    ``edge[j]``: the vector of half-edge 2j (its twin's is minus that)."""
    xs = np.empty(cell_edges.shape[1])
    ys = np.empty(cell_edges.shape[1])
    count = 0
    for c in range(sides.shape[0]):
        n = sides[c]
        x = 0.0
        y = 0.0
        for i in range(n):
            xs[i] = x
            ys[i] = y
            h = cell_edges[c, i]
            j = h >> 1
            if h & 1:
                x -= edge[j, 0]
                y -= edge[j, 1]
            else:
                x += edge[j, 0]
                y += edge[j, 1]
        if not _polygon_is_simple(xs, ys, n):
            if count < out.shape[0]:
                out[count] = c
            count += 1
    return count


def crossing_cells(geom) -> np.ndarray:
    """Indices of the cells that are not simple polygons, from a fresh ``Geometry``."""
    out = np.empty(len(geom.sides), np.int64)
    n = self_intersecting_cells(geom.cell_edges, geom.sides, geom.edge, out)
    return out[:n].copy()
