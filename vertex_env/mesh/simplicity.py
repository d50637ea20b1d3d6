"""Are the cells simple polygons? A compiled pass over every cell.

A cell is simple when no two of its non-adjacent edges cross (proper crossings: the segments
cut each other at interior points). With every cell simple and counter-clockwise and the signed
areas summing to the box area, the cells tile the torus without overlap (the winding numbers of
the cells at any point add up to one), so this pass is what turns "the arrays are consistent"
into "the arrays are a tissue".

It reads the geometry the step loop keeps fresh (the cell table and the per-junction edge
vectors), so it needs no position look-ups. A cell that is star-shaped about the mean of its
corners (every side seen from there turning counter-clockwise, once round in all: every convex
cell, and most of the others) is simple, which costs one pass over its corners
(``star_simple``); only the others get the exact test of every pair of sides
(``first_crossing``). The crossing repair's contact (``vertex_env.contact``) uses the same
kernels every step.
"""
import numpy as np

from vertex_env._jit import kernel


@kernel
def _cross(ox, oy, ax, ay, bx, by):
    return (ax - ox) * (by - oy) - (ay - oy) * (bx - ox)


@kernel
def cell_corners(cell_edges, sides, edge, c, xy):
    """The corners of cell ``c`` relative to its first one, into ``xy[0, :n]`` (x) and
    ``xy[1, :n]`` (y): corner i is where half-edge ``cell_edges[c, i]`` starts. Returns n."""
    n = sides[c]
    x = 0.0
    y = 0.0
    for i in range(n):
        xy[0, i] = x
        xy[1, i] = y
        h = cell_edges[c, i]
        j = h >> 1
        if h & 1:
            x -= edge[j, 0]
            y -= edge[j, 1]
        else:
            x += edge[j, 0]
            y += edge[j, 1]
    return n


@kernel
def star_slack(xy, n):
    """How far every corner of the polygon ``xy[:, :n]`` may move with the polygon staying
    star-shaped about the mean of its corners as they are now (so simple), or -1 if it is not
    star-shaped about it. Star-shaped: seen from the mean every side turns counter-clockwise
    (by less than half a turn) and the sides go once round (one upward crossing of the
    horizontal through the mean).

    Side i seen from the mean m spans ``cross_i = (p_i - m) x (p_i+1 - m) > 0``; moving each
    corner by at most d changes it by at most ``2 R d + d^2`` (R: the farthest corner from m),
    so every side keeps turning counter-clockwise, and the winding number stays one, while
    ``d < sqrt(R^2 + C) - R``, C the smallest ``cross_i``."""
    mx = 0.0
    my = 0.0
    for i in range(n):
        mx += xy[0, i]
        my += xy[1, i]
    inv = 1.0 / n
    mx *= inv
    my *= inv
    ax = xy[0, n - 1] - mx
    ay = xy[1, n - 1] - my
    r2 = ax * ax + ay * ay
    smallest = np.inf
    ups = 0
    for i in range(n):
        bx = xy[0, i] - mx
        by = xy[1, i] - my
        smallest = min(smallest, ax * by - ay * bx)
        ups += (ay <= 0.0) & (by > 0.0)
        r2 = max(r2, bx * bx + by * by)
        ax = bx
        ay = by
    if not (smallest > 0.0 and ups == 1):
        return -1.0
    return smallest / (np.sqrt(r2 + smallest) + np.sqrt(r2))


@kernel
def star_simple(xy, n):
    """True if the polygon ``xy[:, :n]`` is star-shaped about the mean of its corners
    (``star_slack``), so simple. False says nothing (``first_crossing`` decides)."""
    return star_slack(xy, n) > 0.0


@kernel
def first_crossing(xy, n):
    """The first pair (i, k), i < k, of non-adjacent sides of the polygon ``xy[:, :n]`` that
    cross properly (side i runs from corner i to corner i + 1), or (-1, -1)."""
    xs = xy[0]
    ys = xy[1]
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
                return i, k
    return -1, -1


@kernel
def polygon_is_simple(xy, n):
    """``xy[:, :n]`` is a simple polygon: star-shaped, or no pair of its sides crosses."""
    if star_simple(xy, n):
        return True
    return first_crossing(xy, n)[0] < 0


@kernel
def self_intersecting_cells(cell_edges, sides, edge, out):
    """Write the cells that are not simple polygons into ``out``; return how many there are.

    ``cell_edges[c, :sides[c]]``: the half-edges of cell c in order (``Geometry``);
    ``edge[j]``: the vector of half-edge 2j (its twin's is minus that). Allocates one corner
    buffer a call (the step loop calls it once, at the end)."""
    xy = np.empty((2, cell_edges.shape[1]))
    count = 0
    for c in range(sides.shape[0]):
        n = cell_corners(cell_edges, sides, edge, c, xy)
        if not polygon_is_simple(xy, n):
            if count < out.shape[0]:
                out[count] = c
            count += 1
    return count


def crossing_cells(geom) -> np.ndarray:
    """Indices of the cells that are not simple polygons, from a fresh ``Geometry``."""
    out = np.empty(len(geom.sides), np.int64)
    n = self_intersecting_cells(geom.cell_edges, geom.sides, geom.edge, out)
    return out[:n].copy()
