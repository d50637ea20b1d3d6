"""Pictures of a tissue: cells, directors, junction tensions and defects on the periodic box.

``plot_tissue(sim, ...)`` draws into a matplotlib ``Axes``; ``save_tissue_figure(sim, path)``
writes a PNG (or any format matplotlib knows) without touching pyplot's global state.

How a tissue is drawn:

* every cell is walked along its half-edges, so its polygon is unwrapped exactly with the
  integer periodic shifts (no minimum-image guess), then translated by whole box lengths so that
  its centre lies in ``[0, Lx) x [0, Ly)``; every periodic copy of a cell, junction or director
  that overlaps the view is drawn, so the box (or a ``zoom`` window, even one across the box
  edge) looks fully tiled, and the view is clipped to it;
* the director of a cell is a short red segment through its centre at the angle
  ``psi = 0.5 * atan2(d1, d0)`` of ``geometry().director = (cos 2psi, sin 2psi)``; its length is
  proportional to the elongation kappa (``director_length="elongation"``) or fixed (a number);
  director-less (isotropic) cells get none;
* with ``show_tensions`` the junctions are coloured by their tension gamma_j (diverging colour
  map centred on 0).

Only NumPy and matplotlib, no compiled code: a 32 x 32 tissue draws and saves in well under
half a second.
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np

from .mesh.cells import cell_table
from .periodic import image_offset, wrap


def _pick_backend():
    """Use Agg when there is no display and nobody chose a backend (a no-op otherwise)."""
    import matplotlib

    if "matplotlib.pyplot" in sys.modules or os.environ.get("MPLBACKEND"):
        return
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY")
                                                 or os.environ.get("WAYLAND_DISPLAY")):
        matplotlib.use("Agg")


_pick_backend()

COLOR_BY = (None, "area", "shape_index", "sides")


# --------------------------------------------------------------------------- geometry helpers
def cell_polygons(sim):
    """Unwrapped polygons of every cell with their centres moved into the box.

    Returns ``(verts, sides, centres)``: ``verts`` (nc, max_sides, 2) with the rows past a
    cell's ``sides`` repeating its last vertex, ``sides`` (nc,), ``centres`` (nc, 2) in the box.
    """
    tissue = sim.tissue
    geom = sim.geometry()
    box = np.asarray(tissue.box, float)
    pos, origin, shift = tissue.pos, tissue.he_origin, tissue.he_shift
    offsets, half_edges = cell_table(tissue)
    sides = np.diff(offsets)
    nc = len(sides)
    nmax = int(sides.max()) if nc else 0
    # (nc, nmax) half-edges of each cell; rows past a cell's sides add a zero edge
    h = half_edges[offsets[:-1, None] + np.minimum(np.arange(nmax)[None, :], sides[:, None] - 1)]
    # edge vector of h: pos[far] + shift * box - pos[near], exact on the torus
    edge = pos[origin[h ^ 1]] + shift[h] * box - pos[origin[h]]
    edge[np.arange(nmax)[None, :] >= sides[:, None] - 1] = 0.0
    steps = np.concatenate([pos[origin[h[:, :1]]], edge[:, :-1]], axis=1)
    verts = np.cumsum(steps, axis=1)  # sequential sums: vertex k + 1 = vertex k + edge k
    centre = np.asarray(geom.centre, float)
    offset = image_offset(centre, box)
    verts -= offset[:, None, :]
    return verts, sides, centre - offset


def periodic_copies(lo, hi, box, window):
    """The (object, shift) pairs of every periodic copy of objects with bounding boxes
    ``[lo, hi]`` (n, 2) that overlaps ``window = (x0, x1, y0, y1)``, originals included."""
    x0, x1, y0, y1 = window
    idx, shifts = [], []
    for i in range(int(np.floor(x0 / box[0])) - 1, int(np.floor(x1 / box[0])) + 2):
        for j in range(int(np.floor(y0 / box[1])) - 1, int(np.floor(y1 / box[1])) + 2):
            d = np.array([i * box[0], j * box[1]])
            hit = ((hi[:, 0] + d[0] > x0) & (lo[:, 0] + d[0] < x1)
                   & (hi[:, 1] + d[1] > y0) & (lo[:, 1] + d[1] < y1))
            if hit.any():
                which = np.flatnonzero(hit)
                idx.append(which)
                shifts.append(np.repeat(d[None, :], len(which), axis=0))
    if not idx:
        return np.zeros(0, np.int64), np.zeros((0, 2))
    return np.concatenate(idx), np.concatenate(shifts)


def _cell_values(sim, color_by):
    geom = sim.geometry()
    if color_by is None:
        return None, None
    if isinstance(color_by, str):
        if color_by == "area":
            return np.asarray(geom.area, float).copy(), "cell area"
        if color_by == "shape_index":
            return np.asarray(geom.perimeter) / np.sqrt(np.asarray(geom.area)), "shape index q"
        if color_by == "sides":
            return np.asarray(geom.sides, float).copy(), "sides"
        raise ValueError(f"color_by must be one of {COLOR_BY} or an array, got {color_by!r}")
    values = np.asarray(color_by, float)
    nc = len(geom.area)
    if values.shape != (nc,):
        raise ValueError(f"color_by array must have shape ({nc},), got {values.shape}")
    return values, None


def _defect_table(defects):
    """(n, 2) positions and (n,) charges from the forms a caller may pass."""
    if defects is None:
        return np.zeros((0, 2)), np.zeros(0)
    if isinstance(defects, np.ndarray) and defects.dtype.names is None:
        arr = np.atleast_2d(np.asarray(defects, float))
        if arr.size == 0:
            return np.zeros((0, 2)), np.zeros(0)
        if arr.shape[1] == 2:
            return arr, np.ones(len(arr))
        if arr.shape[1] >= 3:
            return arr[:, :2], arr[:, 2]
        raise ValueError("defects array must have 2 (x, y) or 3 (x, y, charge) columns")
    positions, charges = [], []
    for d in defects:
        if isinstance(d, dict):
            p, q = d["position"], d.get("charge", 1.0)
        elif hasattr(d, "position"):
            p, q = d.position, getattr(d, "charge", 1.0)
        elif hasattr(d, "x") and hasattr(d, "y"):  # observables.defects.Defect
            p, q = (d.x, d.y), getattr(d, "charge", 1.0)
        else:
            row = np.asarray(d, float)
            p, q = row[:2], (row[2] if len(row) > 2 else 1.0)
        positions.append(np.asarray(p, float)[:2])
        charges.append(float(q))
    if not positions:
        return np.zeros((0, 2)), np.zeros(0)
    return np.array(positions), np.array(charges)


# --------------------------------------------------------------------------- drawing
def plot_tissue(sim, ax=None, color_by=None, show_directors=True, show_tensions=False,
                defects=None, zoom=None, *, director_length="elongation", director_scale=2.0,
                cmap=None, colorbar=True, linewidth=None, title=None, director_color=None):
    """Draw the tissue of ``sim`` (a ``vertex_env.Simulation``) and return the figure.

    Args:
        ax: matplotlib ``Axes`` to draw into (a new figure when None).
        color_by: None (uniform), ``"area"``, ``"shape_index"`` (p / sqrt(a)), ``"sides"``, or an
            array of one value per cell.
        show_directors: red segments along each cell's director.
        show_tensions: colour the junctions by their tension gamma_j.
        defects: topological defects to mark: an (n, 2) or (n, 3) array (x, y[, charge]), or a
            sequence of records with ``x``, ``y``, ``charge`` (``observables.defects``' ``Defect``),
            of objects or dicts with ``position`` and ``charge``. Positive charges are drawn as
            blue circles, negative ones as green triangles, charge +-1 twice the area of +-1/2.
        zoom: ``(xmin, xmax, ymin, ymax)`` in box coordinates (default: the whole box).
        director_length: ``"elongation"`` (length ``director_scale * kappa``, capped at 1) or a
            fixed length in units of sqrt(A0).
        director_color: red by default, black when the junctions are coloured by tension.
    """
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection, PolyCollection
    from matplotlib.colors import BoundaryNorm, ListedColormap, TwoSlopeNorm

    if ax is None:
        n = len(sim.tissue.cell_he)
        size = float(np.clip(np.sqrt(n) / 4.0, 5.0, 12.0))
        box = sim.box
        aspect = box[1] / box[0] if zoom is None else (zoom[3] - zoom[2]) / (zoom[1] - zoom[0])
        bars = int(color_by is not None) + int(bool(show_tensions))
        fig, ax = plt.subplots(figsize=(size * (1.0 + 0.22 * bars),
                                        size * float(np.clip(aspect, 0.25, 4.0))))
    fig = ax.figure
    box = np.asarray(sim.box, float)
    geom = sim.geometry()
    verts, sides, centres = cell_polygons(sim)
    nc = len(sides)
    window = (0.0, box[0], 0.0, box[1]) if zoom is None else tuple(float(z) for z in zoom)
    if len(window) != 4 or not (window[1] > window[0] and window[3] > window[2]):
        raise ValueError(f"zoom must be (xmin, xmax, ymin, ymax) with xmin < xmax, ymin < ymax, "
                         f"got {zoom!r}")
    visible = nc * (window[1] - window[0]) * (window[3] - window[2]) / (box[0] * box[1])
    if linewidth is None:
        linewidth = float(np.clip(12.0 / np.sqrt(max(visible, 1.0)), 0.15, 1.0))

    # cells and their periodic copies
    lo = verts.min(axis=1)
    hi = verts.max(axis=1)
    all_idx, all_shift = periodic_copies(lo, hi, box, window)
    polys = [verts[c, :sides[c]] + s for c, s in zip(all_idx, all_shift)]

    values, label = _cell_values(sim, color_by)
    edgecolor = "none" if show_tensions else "0.15"
    cells = PolyCollection(polys, edgecolors=edgecolor, linewidths=linewidth, zorder=1)
    if values is None:
        cells.set_facecolor("#f3e3c7")
    else:
        if isinstance(color_by, str) and color_by == "sides":
            lo_s, hi_s = 3, 10
            colours = ["#4d4d4d", "#6a3d9a", "#1f78b4", "#f7f7f7", "#e31a1c", "#ff7f00",
                       "#b15928", "#000000"]
            cmap_obj = ListedColormap(colours)
            norm = BoundaryNorm(np.arange(lo_s - 0.5, hi_s + 1.5), cmap_obj.N)
            cells.set_cmap(cmap_obj)
            cells.set_norm(norm)
        else:
            cells.set_cmap(cmap or "viridis")
        cells.set_array(values[all_idx])
    ax.add_collection(cells)
    if values is not None and colorbar:
        cb = fig.colorbar(cells, ax=ax, fraction=0.046, pad=0.13 if show_tensions else 0.02)
        if label:
            cb.set_label(label)
        if isinstance(color_by, str) and color_by == "sides":
            cb.set_ticks(np.arange(3, 11))

    # junctions coloured by tension
    if show_tensions:
        tissue = sim.tissue
        alive = np.flatnonzero(np.asarray(tissue.junction_alive) == 1)
        a = tissue.he_origin[2 * alive]
        edge = np.asarray(geom.edge, float)[alive]
        start = np.asarray(tissue.pos, float)[a]
        mid = start + 0.5 * edge
        start = start - image_offset(mid, box)
        end = start + edge
        seg_lo = np.minimum(start, end)
        seg_hi = np.maximum(start, end)
        j_all, s_all = periodic_copies(seg_lo, seg_hi, box, window)
        segs = np.stack([start[j_all] + s_all, end[j_all] + s_all], axis=1)
        gamma = np.asarray(tissue.tension, float)[alive][j_all]
        vmax = float(np.max(np.abs(gamma))) if len(gamma) else 1.0
        vmax = vmax if vmax > 0 else 1.0
        lines = LineCollection(segs, cmap="coolwarm", norm=TwoSlopeNorm(0.0, -vmax, vmax),
                               linewidths=2.0 * linewidth + 0.3, zorder=2)
        lines.set_array(gamma)
        ax.add_collection(lines)
        if colorbar:
            cb = fig.colorbar(lines, ax=ax, fraction=0.046, pad=0.02)
            cb.set_label("junction tension \u03b3")

    # directors
    if show_directors:
        d = np.asarray(geom.director, float)
        has = (d[:, 0] != 0.0) | (d[:, 1] != 0.0)
        psi = 0.5 * np.arctan2(d[:, 1], d[:, 0])
        if director_length == "elongation":
            length = np.minimum(director_scale * np.asarray(geom.elongation, float), 1.0)
        else:
            length = np.full(nc, float(director_length))
        half = 0.5 * length[:, None] * np.stack([np.cos(psi), np.sin(psi)], axis=1)
        keep = np.flatnonzero(has & (length > 0))
        if len(keep):
            c = centres[keep]
            segs = np.stack([c - half[keep], c + half[keep]], axis=1)
            dlo = np.minimum(segs[:, 0], segs[:, 1])
            dhi = np.maximum(segs[:, 0], segs[:, 1])
            didx, dshift = periodic_copies(dlo, dhi, box, window)
            segs = segs[didx] + dshift[:, None, :]
            colour = director_color or ("black" if show_tensions else "red")
            ax.add_collection(LineCollection(segs, colors=colour,
                                             linewidths=1.6 * linewidth + 0.4,
                                             capstyle="round", zorder=3))

    # defects
    pos_d, charge = _defect_table(defects)
    if len(pos_d):
        pos_d = wrap(pos_d, box)
        didx, dshift = periodic_copies(pos_d, pos_d, box, window)
        pos_d, charge = pos_d[didx] + dshift, charge[didx]
        base = float(np.clip(1500.0 / np.sqrt(max(visible, 1.0)), 30.0, 250.0))
        size = base * np.clip(np.abs(charge), 0.5, 2.0) * 2.0  # +-1/2: base, +-1: twice
        plus, minus = charge > 0, charge < 0
        if plus.any():
            ax.scatter(pos_d[plus, 0], pos_d[plus, 1], s=size[plus], marker="o",
                       facecolors="none", edgecolors="blue", linewidths=1.8, zorder=4)
        if minus.any():
            ax.scatter(pos_d[minus, 0], pos_d[minus, 1], s=size[minus], marker="^",
                       facecolors="none", edgecolors="green", linewidths=1.8, zorder=4)

    ax.set_xlim(window[0], window[1])
    ax.set_ylim(window[2], window[3])
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    if title is not None:
        ax.set_title(title)
    return fig


def save_tissue_figure(sim, path, title=None, *, dpi=130, **kwargs) -> Path:
    """Draw ``sim`` with ``plot_tissue(**kwargs)`` and write it to ``path`` (format from the
    suffix). Uses its own Agg figure, so it works headless and leaves pyplot untouched."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    n = len(sim.tissue.cell_he)
    size = float(np.clip(np.sqrt(n) / 4.0, 5.0, 10.0))
    box = sim.box
    bars = int(kwargs.get("color_by") is not None) + int(bool(kwargs.get("show_tensions")))
    if not kwargs.get("colorbar", True):
        bars = 0
    width = size * (1.0 + 0.22 * bars)
    zoom = kwargs.get("zoom")
    aspect = box[1] / box[0] if zoom is None else (zoom[3] - zoom[2]) / (zoom[1] - zoom[0])
    height = size * float(np.clip(aspect, 0.25, 4.0)) + 0.45
    fig = Figure(figsize=(width, height))
    FigureCanvasAgg(fig)
    # fixed margins: tight_layout would cost a second full text layout
    fig.subplots_adjust(left=0.1 / width, right=1.0 - (0.1 if bars == 0 else 0.75) / width,
                        bottom=0.1 / height, top=1.0 - 0.4 / height)
    ax = fig.add_subplot(1, 1, 1)
    if title is None:
        title = f"t = {sim.t:g}"
    plot_tissue(sim, ax=ax, title=title, **kwargs)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    save_kwargs = {}
    if path.suffix.lower() == ".png":  # zlib level 6 (the default) costs more than the drawing
        save_kwargs["pil_kwargs"] = {"compress_level": 2}
    fig.savefig(path, dpi=dpi, **save_kwargs)
    return path
