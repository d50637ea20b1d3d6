"""Draw a stored snapshot (``/runs/<name>/snapshots/<step>``) with matplotlib, no simulation.

The snapshot holds wrapped vertex positions and counter-clockwise cells; a cell's polygon is
unwrapped by minimum-image steps from vertex to vertex (exact: no junction reaches half a box
length, which the simulator enforces), then moved so its centre lies in the box. Every periodic
copy that overlaps the view is drawn, so the box, or a zoom window across its edge, is tiled.
Junctions are drawn from their stored exact edge vectors.
"""
from __future__ import annotations

import numpy as np

from ..plotting import periodic_copies


def cell_polygons(snap):
    """(verts (nc, max_sides, 2), sides (nc,), centres (nc, 2)) of a stored snapshot."""
    box = np.asarray(snap["box"], float)
    pos = np.asarray(snap["vertices"], float)
    off = np.asarray(snap["cell_offsets"], np.int64)
    flat = np.asarray(snap["cell_vertices"], np.int64)
    sides = np.diff(off)
    nc = len(sides)
    nmax = int(sides.max())
    k = np.arange(nmax)
    idx = off[:-1, None] + np.minimum(k[None, :], sides[:, None] - 1)
    raw = pos[flat[idx]]  # (nc, nmax, 2), rows past a cell's sides repeat its last vertex
    step = np.diff(raw, axis=1)
    step -= box * np.rint(step / box)
    verts = np.concatenate([raw[:, :1], raw[:, :1] + np.cumsum(step, axis=1)], axis=1)
    mean = np.array([verts[c, :sides[c]].mean(axis=0) for c in range(nc)])
    shift = np.floor(mean / box) * box
    return verts - shift[:, None, :], sides, mean - shift


def draw_snapshot(ax, snap, *, color_by=None, show_tensions=False, show_directors=True,
                  defects="plus1", zoom=None, director_color=None, defect_color="blue",
                  cmap="viridis", vmin=None, vmax=None, colorbar=True, title=None, lw=None,
                  colorbar_label=None, axis_labels=True):
    """Draw a stored snapshot into ``ax``.

    ``color_by``: None, "area", "q" (shape index), "five" (five-sided cells cyan, others white)
    or an array per cell. ``show_tensions`` colours the junctions by gamma (coolwarm, centred on
    0). ``defects``: "plus1" (disks at +1 cores), "all" (every charge: disks for positive,
    triangles for negative), or None. ``zoom``: (x0, x1, y0, y1). ``colorbar``: a labelled
    colour bar beside the axes for every colour scale drawn (cells: ``colorbar_label``, by
    default the quantity's name; junctions: gamma). ``axis_labels``: x and y in sqrt(A0).
    Returns the mappable of the cell colours (or None).
    """
    from matplotlib.collections import LineCollection, PolyCollection
    from matplotlib.colors import TwoSlopeNorm

    box = np.asarray(snap["box"], float)
    window = (0.0, box[0], 0.0, box[1]) if zoom is None else tuple(float(z) for z in zoom)
    verts, sides, centres = cell_polygons(snap)
    nc = len(sides)
    visible = nc * (window[1] - window[0]) * (window[3] - window[2]) / (box[0] * box[1])
    if lw is None:
        lw = float(np.clip(10.0 / np.sqrt(max(visible, 1.0)), 0.2, 1.2))
    ci, cs = periodic_copies(verts.min(axis=1), verts.max(axis=1), box, window)
    polys = [verts[c, :sides[c]] + s for c, s in zip(ci, cs)]
    coll = PolyCollection(polys, edgecolors="none" if show_tensions else "0.2", linewidths=lw,
                          zorder=1)
    mappable = None
    if color_by is None:
        coll.set_facecolor("#f3e3c7")
    elif isinstance(color_by, str) and color_by == "five":
        five = (np.asarray(snap["cell_sides"]) == 5)[ci]
        coll.set_facecolor(np.where(five[:, None], np.array([[0.0, 0.85, 0.9, 1.0]]),
                                    np.array([[1.0, 1.0, 1.0, 1.0]])))
    else:
        if isinstance(color_by, str):
            values = {"area": np.asarray(snap["cell_area"], float),
                      "q": np.asarray(snap["cell_perimeter"], float)
                      / np.sqrt(np.asarray(snap["cell_area"], float))}[color_by]
        else:
            values = np.asarray(color_by, float)
        coll.set_array(values[ci])
        coll.set_cmap(cmap)
        coll.set_clim(vmin, vmax)
        mappable = coll
    ax.add_collection(coll)
    if mappable is not None and colorbar:
        name = colorbar_label or {"area": "cell area a (A0)", "q": "shape index q"}.get(
            color_by if isinstance(color_by, str) else "", "")
        ax.figure.colorbar(mappable, ax=ax, fraction=0.046, pad=0.02).set_label(name, fontsize=8)

    if show_tensions:
        alive = np.flatnonzero(np.asarray(snap["junction_alive"]) == 1)
        jv = np.asarray(snap["junction_vertices"], np.int64)[alive]
        edge = np.asarray(snap["junction_edge"], float)[alive]
        start = np.asarray(snap["vertices"], float)[jv[:, 0]]
        mid = start + 0.5 * edge
        start = start - np.floor(mid / box) * box
        end = start + edge
        ji, js = periodic_copies(np.minimum(start, end), np.maximum(start, end), box, window)
        segs = np.stack([start[ji] + js, end[ji] + js], axis=1)
        gamma = np.asarray(snap["tension"], float)[alive][ji]
        g = float(np.max(np.abs(gamma))) if len(gamma) else 1.0
        lines = LineCollection(segs, cmap="coolwarm", norm=TwoSlopeNorm(0.0, -g or -1, g or 1),
                               linewidths=2.2 * lw + 0.6, zorder=2)
        lines.set_array(gamma)
        ax.add_collection(lines)
        if colorbar:
            ax.figure.colorbar(lines, ax=ax, fraction=0.046, pad=0.02).set_label(
                "junction tension \u03b3 (K_A A0^3/2)", fontsize=8)

    if show_directors:
        psi = np.asarray(snap["director_angle"], float)
        kappa = np.asarray(snap["elongation"], float)
        has = np.isfinite(psi)
        length = np.minimum(0.25 + 1.5 * kappa, 0.9)
        half = 0.5 * length[:, None] * np.stack([np.cos(np.nan_to_num(psi)),
                                                 np.sin(np.nan_to_num(psi))], axis=1)
        keep = np.flatnonzero(has)
        segs = np.stack([centres[keep] - half[keep], centres[keep] + half[keep]], axis=1)
        di, ds = periodic_copies(segs.min(axis=1), segs.max(axis=1), box, window)
        colour = director_color or ("black" if show_tensions or color_by is not None else "red")
        ax.add_collection(LineCollection(segs[di] + ds[:, None, :], colors=colour,
                                         linewidths=1.5 * lw + 0.4, capstyle="round", zorder=3))

    if defects:
        table = snap["defects"]
        q = np.asarray(table["charge"], float)
        xy = np.column_stack([table["x"], table["y"]]).astype(float) if len(q) else np.zeros((0, 2))
        if defects == "plus1":
            xy, q = xy[q == 1.0], q[q == 1.0]
        if len(q):
            di, ds = periodic_copies(xy, xy, box, window)
            p, qq = xy[di] + ds, q[di]
            size = float(np.clip(2500.0 / max(visible, 1.0) ** 0.5, 25.0, 400.0))
            pos, neg = qq > 0, qq < 0
            ax.scatter(p[pos, 0], p[pos, 1], s=size * np.abs(qq[pos]), c=defect_color,
                       alpha=0.8, edgecolors="none", zorder=4)
            if neg.any():
                ax.scatter(p[neg, 0], p[neg, 1], s=size * np.abs(qq[neg]), marker="^",
                           c="green", alpha=0.8, edgecolors="none", zorder=4)
    ax.set_xlim(window[0], window[1])
    ax.set_ylim(window[2], window[3])
    ax.set_aspect("equal")
    if axis_labels:
        ax.set_xlabel("x (\u221aA0)", fontsize=8)
        ax.set_ylabel("y (\u221aA0)", fontsize=8)
        ax.tick_params(labelsize=7)
    else:
        ax.set_xticks([])
        ax.set_yticks([])
    if title:
        ax.set_title(title, fontsize=9)
    return mappable
