"""Builders: a tissue from polygons (any valid tiling of the box) and the hexagonal lattice.

Runs once per tissue, in plain NumPy; every check here names the offending cell so that a bad
tiling exported from another code is easy to mend.
"""
import math

import numpy as np

from .halfedge import (
    COUNTER_FREE_J,
    COUNTER_FREE_V,
    Tissue,
    allocate,
    ccw_next,
    vertex_degree,
    wrap_vertices,
)

HEX_SIDE = math.sqrt(2.0 / (3.0 * math.sqrt(3.0)))  # side of a regular hexagon of area 1


class InvalidTilingError(ValueError):
    """The polygons given do not tile the periodic box as counter-clockwise cells."""


def hexagonal_lattice(nx: int, ny: int):
    """Regular pointy-top hexagons of area 1 on an ``nx`` x ``ny`` periodic box.

    Returns ``(vertices, cells, box)`` with the cells counter-clockwise; ``ny`` must be even.
    """
    if nx < 2 or ny < 2 or ny % 2:
        raise ValueError(f"hexagonal lattice needs nx >= 2 and an even ny >= 2, got {nx} x {ny}")
    s = HEX_SIDE
    w = math.sqrt(3.0) * s
    box = np.array([nx * w, ny * 1.5 * s])
    # integer coordinates: x in units of w/2, y in units of s/4
    mod_x, mod_y = 2 * nx, 6 * ny
    corner = [(1, 2), (0, 4), (-1, 2), (-1, -2), (0, -4), (1, -2)]  # CCW from 30 degrees
    index = {}
    points = []
    cells = []
    for j in range(ny):
        for i in range(nx):
            cx, cy = 2 * i + (j % 2) + 1, 6 * j + 3
            cell = []
            for dx, dy in corner:
                key = ((cx + dx) % mod_x, (cy + dy) % mod_y)
                if key not in index:
                    index[key] = len(points)
                    points.append(key)
                cell.append(index[key])
            cells.append(cell)
    pts = np.array(points, dtype=np.float64)
    vertices = np.column_stack([pts[:, 0] * w / 2.0, pts[:, 1] * s / 4.0])
    return vertices, cells, box


def _polygon_is_simple(poly: np.ndarray) -> bool:
    n = len(poly)

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    for i in range(n):
        p1, p2 = poly[i], poly[(i + 1) % n]
        for k in range(i + 1, n):
            if k == i or (k + 1) % n == i or k == (i + 1) % n:
                continue
            q1, q2 = poly[k], poly[(k + 1) % n]
            d1, d2 = cross(p1, p2, q1), cross(p1, p2, q2)
            d3, d4 = cross(q1, q2, p1), cross(q1, q2, p2)
            if d1 * d2 < 0 and d3 * d4 < 0:
                return False
    return True


def from_polygons(vertices, cells, box) -> Tissue:
    """Build the half-edge tissue of a tiling of the periodic box.

    ``vertices``: (nv, 2) positions (any periodic image); ``cells``: one sequence of vertex
    indices per cell, counter-clockwise; ``box``: (Lx, Ly). Edges are taken as minimum images,
    so every edge must be shorter than half the box. Raises ``InvalidTilingError`` naming the
    cell or vertex at fault.
    """
    box = np.asarray(box, dtype=np.float64).reshape(-1)
    if box.shape != (2,) or not np.all(np.isfinite(box)) or np.any(box <= 0):
        raise InvalidTilingError(f"box must be two positive finite lengths, got {box}")
    pos = np.array(vertices, dtype=np.float64)
    if pos.ndim != 2 or pos.shape[1] != 2:
        raise InvalidTilingError(f"vertices must have shape (nv, 2), got {pos.shape}")
    if not np.all(np.isfinite(pos)):
        bad = int(np.flatnonzero(~np.all(np.isfinite(pos), axis=1))[0])
        raise InvalidTilingError(f"vertex {bad} has a non-finite position {pos[bad]}")
    nv = len(pos)
    cells = [np.asarray(c, dtype=np.int64).reshape(-1) for c in cells]
    nc = len(cells)
    if nc == 0:
        raise InvalidTilingError("no cells given")

    directed = {}  # (a, b, sx, sy) -> half-edge slot in the order found
    loops = []
    for c, cell in enumerate(cells):
        if len(cell) < 3:
            raise InvalidTilingError(f"cell {c} has {len(cell)} vertices; a cell needs at least 3")
        if cell.min() < 0 or cell.max() >= nv:
            raise InvalidTilingError(f"cell {c} names a vertex outside 0..{nv - 1}")
        if len(np.unique(cell)) != len(cell):
            raise InvalidTilingError(f"cell {c} visits a vertex twice: {cell.tolist()}")
        raw = pos[np.roll(cell, -1)] - pos[cell]
        shift = -np.round(raw / box).astype(np.int64)
        edge = raw + shift * box
        too_long = np.hypot(edge[:, 0], edge[:, 1]) >= 0.5 * box.min()
        if np.any(too_long):
            k = int(np.flatnonzero(too_long)[0])
            raise InvalidTilingError(
                f"cell {c}: edge {cell[k]}->{cell[(k + 1) % len(cell)]} is at least half the box "
                f"(half its shorter side, {0.5 * box.min():.6g}) long; edges must be shorter")
        if np.any(shift.sum(axis=0) != 0):
            raise InvalidTilingError(f"cell {c} winds around the periodic box")
        poly = np.vstack([np.zeros(2), np.cumsum(edge, axis=0)[:-1]])
        area = 0.5 * np.sum(poly[:, 0] * np.roll(poly[:, 1], -1)
                            - np.roll(poly[:, 0], -1) * poly[:, 1])
        image_note = ("; or one of its edges is longer than half the box, which the minimum "
                      "image reads the wrong way round")
        if not area > 0:
            raise InvalidTilingError(
                f"cell {c} is clockwise or degenerate (signed area {area:.6g}); cells must be "
                f"listed counter-clockwise{image_note}")
        if not _polygon_is_simple(poly):
            raise InvalidTilingError(f"cell {c} is self-intersecting{image_note}")
        loop = []
        for k in range(len(cell)):
            key = (int(cell[k]), int(cell[(k + 1) % len(cell)]), int(shift[k, 0]), int(shift[k, 1]))
            if key in directed:
                other = directed[key][0]
                raise InvalidTilingError(
                    f"cells {other} and {c} both walk edge {key[0]}->{key[1]} in the same "
                    "direction: the cells overlap or one is clockwise")
            directed[key] = (c, len(loop))
            loop.append(key)
        loops.append(loop)

    # pair directed edges into junctions
    half_edge_of = {}
    nj = 0
    for loop in loops:
        for key in loop:
            if key in half_edge_of:
                continue
            a, b, sx, sy = key
            rev = (b, a, -sx, -sy)
            if rev not in directed:
                raise InvalidTilingError(
                    f"edge {a}->{b} of cell {directed[key][0]} borders no other cell: the tiling "
                    "has a hole or does not cover the box")
            half_edge_of[key] = 2 * nj
            half_edge_of[rev] = 2 * nj + 1
            nj += 1
    if 2 * nj != len(directed):
        raise InvalidTilingError("some edges are not shared by exactly two cells")

    # a four-fold vertex of the input is resolved after the hold like a merged one: give each
    # the free vertex and junction slot its resolution takes
    outgoing = np.bincount([key[0] for key in directed], minlength=nv)
    spare = int(np.sum(outgoing == 4))
    tissue = allocate(nv + spare, nj + spare, nc, box)
    tissue.free_vertices[:spare] = np.arange(nv, nv + spare)
    tissue.free_junctions[:spare] = np.arange(nj, nj + spare)
    tissue.counters[COUNTER_FREE_V] = spare
    tissue.counters[COUNTER_FREE_J] = spare
    for c, loop in enumerate(loops):
        hs = [half_edge_of[key] for key in loop]
        for k, (key, h) in enumerate(zip(loop, hs)):
            tissue.he_origin[h] = key[0]
            tissue.he_shift[h] = (key[2], key[3])
            tissue.he_cell[h] = c
            tissue.he_next[h] = hs[(k + 1) % len(hs)]
            tissue.he_prev[h] = hs[k - 1]
            tissue.vertex_he[key[0]] = h
        tissue.cell_he[c] = hs[0]
    tissue.junction_alive[:nj] = 1
    tissue.pos[:nv] = pos

    # rows no cell names are free slots (the simulator's own export has them while a
    # four-fold vertex is held: the slot its merge freed), so indices survive a round trip
    used = np.zeros(nv, bool)
    used[tissue.he_origin[: 2 * nj]] = True
    unused = np.flatnonzero(~used)
    n_free = tissue.counters[COUNTER_FREE_V]
    tissue.free_vertices[n_free: n_free + len(unused)] = unused
    tissue.counters[COUNTER_FREE_V] = n_free + len(unused)
    tissue.pos[unused] = 0.0
    for v in np.flatnonzero(used):
        degree = vertex_degree(tissue, v)
        if degree != outgoing[v]:
            raise InvalidTilingError(
                f"vertex {v}: its cells do not close a single fan around it (pinched or "
                "overlapping cells there)")
        if degree not in (3, 4):
            raise InvalidTilingError(
                f"vertex {v} has {degree} junctions; only 3 or 4 are supported")
    nv_used = int(used.sum())
    if nv_used - nj + nc != 0:
        raise InvalidTilingError(
            f"V - E + F = {nv_used - nj + nc} (V={nv_used}, E={nj}, F={nc}); a tiling of the "
            "torus gives 0")
    wrap_vertices(tissue)
    return tissue


def four_fold_vertices(tissue: Tissue) -> np.ndarray:
    """Indices of live vertices with four junctions."""
    return np.array([v for v in range(len(tissue.pos))
                     if tissue.vertex_he[v] >= 0 and vertex_degree(tissue, v) == 4], dtype=np.int64)


__all__ = ["InvalidTilingError", "from_polygons", "hexagonal_lattice", "HEX_SIDE",
           "four_fold_vertices", "ccw_next"]
