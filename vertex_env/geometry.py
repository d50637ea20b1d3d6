"""Compiled geometry of a tissue: junction vectors and lengths, cell areas, perimeters, centres,
side counts and (only when asked) the gyration-tensor director and elongation.

Owns the ``Geometry`` scratch arrays; reads positions and topology, never changes them.
The director is stored as the unit nematic ``(cos 2psi, sin 2psi)`` of the largest gyration
eigenvector, or ``(0, 0)`` for a cell whose two eigenvalues are equal
(``g1 - g2 <= 1e-12 (g1 + g2)``, MODEL.md): such a cell adds nothing to any target tension.
"""
from collections import namedtuple

import numpy as np

from vertex_env._jit import inline_kernel, kernel, out_of_line

from .mesh.halfedge import COUNTER_EVENTS, EVENT_RESOLVE
from .parameters import BAD_CELL, BAD_EDGE, OK, TOO_MANY_SIDES

GEOMETRY_FIELDS = (
    "edge", "length", "area", "perimeter", "centre", "sides", "cell_edges", "gyration",
    "director", "elongation", "diag", "all_cells", "changed_cells", "vertex_fans",
)
Geometry = namedtuple("Geometry", GEOMETRY_FIELDS)
Geometry.__doc__ = """Per-junction ``edge`` (nj, 2) (vector of half-edge 2j) and ``length``;
per-cell ``area``, ``perimeter``, ``centre`` (mean of the vertices, not wrapped), ``director``
(nc, 2) and ``elongation`` kappa; the cell table ``cell_edges[c, :sides[c]]`` (the half-edges
of cell c in CCW order from ``cell_he[c]``, kept up to date by the step loop after each T1, so
the cell pass reads independent rows instead of chasing ``he_next``); ``diag`` = [status,
offending index]; ``all_cells`` = 0..nc-1 and ``changed_cells`` (scratch) are the index lists
the cell pass runs over; ``vertex_fans[v]`` the out-going half-edges of vertex v in increasing
order, padded with -1 (-2 in column 0: more than four, walk the fan), kept up to date like the
cell table, for the threaded force gather."""

ISOTROPY_TOLERANCE = 1e-12
# capacity of a cell-table row; a cell with more sides stops the run (TOO_MANY_SIDES)
MAX_SIDES = 32


def allocate_geometry(nv: int, nj: int, nc: int) -> Geometry:
    return Geometry(
        edge=np.zeros((nj, 2)), length=np.zeros(nj), area=np.zeros(nc), perimeter=np.zeros(nc),
        centre=np.zeros((nc, 2)), sides=np.zeros(nc, np.int64),
        cell_edges=np.full((nc, MAX_SIDES), -1, np.int32), gyration=np.zeros((nc, 3)),
        director=np.zeros((nc, 2)),
        elongation=np.zeros(nc), diag=np.zeros(2, np.int64),
        all_cells=np.arange(nc, dtype=np.int64), changed_cells=np.zeros(nc, np.int64),
        vertex_fans=np.full((nv, 4), -1, np.int64),
    )


@kernel
def rebuild_cell_row(tissue, geom, c):
    """Refresh row c of the cell table; False if the cell has more than MAX_SIDES sides."""
    h0 = tissue.cell_he[c]
    h = h0
    n = 0
    while True:
        if n == MAX_SIDES:
            return False
        geom.cell_edges[c, n] = h
        n += 1
        h = tissue.he_next[h]
        if h == h0:
            break
    geom.sides[c] = n
    return True


@kernel
def rebuild_fan_row(vertex_he, he_prev, fans, v):
    """Row v of the vertex table: v's out-going half-edges, sorted (insertion sort of <= 4)."""
    for k in range(4):
        fans[v, k] = -1
    h0 = vertex_he[v]
    if h0 < 0:
        return
    h = h0
    n = 0
    while True:
        if n == 4:
            fans[v, 0] = -2
            return
        k = n
        while k > 0 and fans[v, k - 1] > h:
            fans[v, k] = fans[v, k - 1]
            k -= 1
        fans[v, k] = h
        n += 1
        h = he_prev[h] ^ 1
        if h == h0:
            return


@kernel
def build_cell_table(tissue, geom):
    """The cell table and the vertex table of the whole tissue."""
    for v in range(tissue.vertex_he.shape[0]):
        rebuild_fan_row(tissue.vertex_he, tissue.he_prev, geom.vertex_fans, v)
    for c in range(tissue.cell_he.shape[0]):
        if not rebuild_cell_row(tissue, geom, c):
            geom.diag[1] = c
            return TOO_MANY_SIDES
    return OK


@inline_kernel
def one_junction(he_origin, he_shift, box, pos, edge, length, j):
    """Edge vector and length of junction j; returns the length.

    The per-element helpers take plain arrays, never the named tuples: pulling an array out of
    a tuple inside a loop makes numba count references on every iteration (tenfold slower)."""
    h = 2 * j
    a = he_origin[h]
    b = he_origin[h + 1]
    ex = pos[b, 0] + he_shift[h, 0] * box[0] - pos[a, 0]
    ey = pos[b, 1] + he_shift[h, 1] * box[1] - pos[a, 1]
    value = np.sqrt(ex * ex + ey * ey)
    edge[j, 0] = ex
    edge[j, 1] = ey
    length[j] = value
    return value


@kernel
def junction_block(alive, he_origin, he_shift, box, pos, edge, length, max_edge):
    """Edge vectors and lengths of a block of junctions: the whole arrays, or the slices
    ``[lo:hi]`` (``[2 lo:2 hi]`` per half-edge) the threaded pass gives each thread. A loop
    from 0 lets the compiler drop numba's negative-index checks (a loop from ``lo`` is a third
    slower). Returns the first broken junction of the block (non-finite or over-long), or -1."""
    out_of_line()
    first = -1
    for j in range(alive.shape[0]):
        if alive[j] == 0:
            continue
        value = one_junction(he_origin, he_shift, box, pos, edge, length, j)
        if not value < max_edge and first < 0:
            first = j
    return first


@inline_kernel
def junction_geometry(tissue, pos, geom, max_edge):
    """Edge vectors and lengths; returns BAD_EDGE at the first non-finite or over-long edge."""
    first = junction_block(tissue.junction_alive, tissue.he_origin, tissue.he_shift, tissue.box,
                           pos, geom.edge, geom.length, max_edge)
    if first >= 0:
        geom.diag[1] = first
        return BAD_EDGE
    return OK


@kernel
def cells_geometry(tissue, pos, geom, with_shape, cells, count):
    """Area and perimeter of ``cells[:count]`` (and centre and gyration tensor with
    ``with_shape``), walking each cell's row of the cell table so positions are unwrapped
    around the cell. Returns BAD_CELL at the first cell whose area is not positive and finite.

    One loop body for the full pass and for the local update after T1 events; arrays are taken
    out of the named tuples once, outside the loop (inside, numba would count references on
    every iteration, which costs five times the arithmetic).
    """
    status = OK
    he_origin = tissue.he_origin
    cell_edges = geom.cell_edges
    sides = geom.sides
    edge = geom.edge
    length = geom.length
    area = geom.area
    perimeter = geom.perimeter
    centre = geom.centre
    gyration = geom.gyration
    for i in range(count):
        c = cells[i]
        n = sides[c]
        ux = 0.0
        uy = 0.0
        area2 = 0.0
        perim = 0.0
        sx = 0.0
        sy = 0.0
        sxx = 0.0
        sxy = 0.0
        syy = 0.0
        for k in range(n):
            h = np.int64(cell_edges[c, k])
            j = h >> 1
            sign = 1.0 - 2.0 * (h & 1)
            ex = sign * edge[j, 0]
            ey = sign * edge[j, 1]
            if with_shape:
                sx += ux
                sy += uy
                sxx += ux * ux
                sxy += ux * uy
                syy += uy * uy
            area2 += ux * ey - uy * ex
            perim += length[j]
            ux += ex
            uy += ey
        area[c] = 0.5 * area2
        perimeter[c] = perim
        if with_shape:
            inv_n = 1.0 / n
            mx = sx * inv_n
            my = sy * inv_n
            v0 = he_origin[np.int64(cell_edges[c, 0])]
            centre[c, 0] = pos[v0, 0] + mx
            centre[c, 1] = pos[v0, 1] + my
            gyration[c, 0] = sxx * inv_n - mx * mx
            gyration[c, 1] = sxy * inv_n - mx * my
            gyration[c, 2] = syy * inv_n - my * my
        if not area2 > 0.0 and status == OK:
            status = BAD_CELL
            geom.diag[1] = c
    if with_shape:
        directors(geom, cells, count)
    return status


@inline_kernel
def cell_geometry(tissue, pos, geom, with_shape):
    """Areas and perimeters of every cell; with ``with_shape`` also centres, gyration tensors,
    directors and elongation (the step loop of a passive scene needs none of these)."""
    return cells_geometry(tissue, pos, geom, with_shape, geom.all_cells, geom.all_cells.shape[0])


@kernel
def directors(geom, cells, count):
    """Director (cos 2psi, sin 2psi) and elongation of ``cells[:count]`` from their gyration
    tensors, branch-free so the square roots and divisions of successive cells overlap."""
    gyration = geom.gyration
    director = geom.director
    elongation = geom.elongation
    for i in range(count):
        c = cells[i]
        gxx = gyration[c, 0]
        gxy = gyration[c, 1]
        gyy = gyration[c, 2]
        dxx = gxx - gyy
        spread = np.sqrt(dxx * dxx + 4.0 * gxy * gxy)  # g1 - g2
        trace = gxx + gyy  # g1 + g2
        has = spread > ISOTROPY_TOLERANCE * trace and spread > 0.0
        inv_spread = 1.0 / spread if has else 0.0
        director[c, 0] = dxx * inv_spread
        director[c, 1] = 2.0 * gxy * inv_spread
        elongation[c] = spread / trace if has else 0.0


@inline_kernel
def drop_merged_sides(tissue, geom, j):
    """A merge of junction ``j`` takes one side from each of its two cells: the side counts
    the T1 rule tests between merges (the cell table rows are rebuilt after the phase)."""
    geom.sides[tissue.he_cell[2 * j]] -= 1
    geom.sides[tissue.he_cell[2 * j + 1]] -= 1


@kernel
def refresh_around_vertex(tissue, pos, geom, v, max_edge):
    """Recompute the junctions of vertex v's fan; False if one is broken."""
    h0 = tissue.vertex_he[v]
    h = h0
    ok = True
    while True:
        j = h >> 1
        if not one_junction(tissue.he_origin, tissue.he_shift, tissue.box, pos, geom.edge,
                            geom.length, j) < max_edge:
            geom.diag[1] = j
            ok = False
        h = tissue.he_prev[h] ^ 1
        if h == h0:
            break
    return ok


@kernel
def refresh_fan_rows(tissue, geom, first_event):
    """Vertex-table rows of the vertices whose fans the events since ``first_event`` changed
    (the merged vertex; the split vertex and the one it created). A merge leaves every other
    vertex's out-going half-edges as they were."""
    last = min(tissue.counters[COUNTER_EVENTS], tissue.events.shape[0])
    for k in range(first_event, last):
        v = np.int64(tissue.events[k, 2])
        rebuild_fan_row(tissue.vertex_he, tissue.he_prev, geom.vertex_fans, v)
        if tissue.events[k, 1] == EVENT_RESOLVE:
            w = tissue.he_origin[2 * np.int64(tissue.events[k, 7]) + 1]
            rebuild_fan_row(tissue.vertex_he, tissue.he_prev, geom.vertex_fans, w)


@kernel
def refresh_after_events(tissue, pos, geom, first_event, max_edge, with_shape):
    """Local geometry update after the T1 events logged since ``first_event``: the junctions
    around each changed vertex and the four cells of each event (the same formulas as the full
    passes, so the result is bit-identical to recomputing everything)."""
    last = min(tissue.counters[COUNTER_EVENTS], tissue.events.shape[0])
    for k in range(first_event, last):
        v = np.int64(tissue.events[k, 2])
        if not refresh_around_vertex(tissue, pos, geom, v, max_edge):
            return BAD_EDGE
        if tissue.events[k, 1] == EVENT_RESOLVE:
            w = tissue.he_origin[2 * np.int64(tissue.events[k, 7]) + 1]
            if not refresh_around_vertex(tissue, pos, geom, w, max_edge):
                return BAD_EDGE
    count = np.int64(0)  # not the literal 0: see docs/architecture.md, "Specialisations"
    changed = geom.changed_cells
    for k in range(first_event, last):
        for col in range(3, 7):
            if count < changed.shape[0]:
                changed[count] = np.int64(tissue.events[k, col])
                count += 1
    if count == changed.shape[0]:  # very many events: the full pass is as cheap
        return cell_geometry(tissue, pos, geom, with_shape)
    status = cells_geometry(tissue, pos, geom, with_shape, changed, count)
    if status != OK:
        return status
    return OK


@inline_kernel
def compute_geometry(tissue, pos, geom, max_edge, with_shape):
    """Both passes; the first failure is recorded in ``geom.diag`` and returned."""
    geom.diag[0] = OK
    status = junction_geometry(tissue, pos, geom, max_edge)
    if status != OK:
        geom.diag[0] = status
        return status
    status = cell_geometry(tissue, pos, geom, with_shape)
    geom.diag[0] = status
    return status
