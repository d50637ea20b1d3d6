"""Fast frames of an env's tissue: direct rasterisation with NumPy, no per-object Python work.

Owns the drawing of a frame (cells coloured by their activity zeta, cell outlines, directors,
defects, target) and the optional on-screen window of ``render_mode="human"`` (matplotlib,
imported only then). Reads the simulation, never changes it. A 16 x 16 frame (480 x 416 px)
takes a few milliseconds.

How a frame is drawn:

* cells: the exact unwrapped polygons (integer periodic shifts of the half-edges, via
  ``vertex_env.plotting.cell_polygons`` when present), every periodic copy that overlaps the box
  included, are filled scanline by scanline: for each polygon and pixel row the crossings of the
  row with the polygon's edges give the span ``[min, max)`` of pixel centres inside (exact for
  convex cells; a slightly concave cell is filled to its row hull). Spans are written at once
  through a difference array and a cumulative sum; a pixel claimed by no cell or by two (a
  rounding tie on a shared junction) is drawn as outline;
* outlines: pixels whose cell differs from the cell of the pixel to the right or below;
* directors, defect markers, target: points sampled along their strokes, wrapped periodically.

Colours: face = activity, from pale yellow (the passive end of ``zeta_range``) to dark red (the
most active end); black = directors (length grows with the elongation); blue ring = +1 defect
(with a blue dot: vortex), small blue square = other positive charge, green triangle = negative
charge; magenta cross = target.
"""
from __future__ import annotations

import warnings

import numpy as np

NON_INTERACTIVE = {"agg", "pdf", "ps", "svg", "pgf", "cairo", "template"}

# pale yellow -> orange -> dark red (close to matplotlib's YlOrRd)
_STOPS = np.array([[255, 255, 204], [254, 217, 118], [253, 141, 60], [227, 26, 28],
                   [165, 0, 38]], float)
PALETTE = np.stack([np.interp(np.linspace(0, 1, 256), np.linspace(0, 1, len(_STOPS)),
                              _STOPS[:, k]) for k in range(3)], axis=1).astype(np.uint8)
OUTLINE = np.array([90, 90, 90], np.uint8)
DIRECTOR = np.array([0, 0, 0], np.uint8)
BLUE = np.array([31, 119, 180], np.uint8)
GREEN = np.array([0, 150, 0], np.uint8)
MAGENTA = np.array([230, 0, 230], np.uint8)


def _local_cell_polygons(sim):
    """Same as ``vertex_env.plotting.cell_polygons`` (used only if that module is absent)."""
    tissue = sim.tissue
    geom = sim.geometry()
    box = np.asarray(tissue.box, float)
    pos, origin, nxt, shift = tissue.pos, tissue.he_origin, tissue.he_next, tissue.he_shift
    sides = np.asarray(geom.sides, np.int64).copy()
    nmax = int(sides.max())
    h = np.asarray(tissue.cell_he, np.int64).copy()
    verts = np.empty((len(sides), nmax, 2))
    u = pos[origin[h]].copy()
    for k in range(nmax):
        verts[:, k] = u
        active = k + 1 < sides
        edge = pos[origin[h ^ 1]] + shift[h] * box - pos[origin[h]]
        u = np.where(active[:, None], u + edge, u)
        h = np.where(active, nxt[h], h)
    centre = np.asarray(geom.centre, float)
    offset = np.floor(centre / box) * box
    return verts - offset[:, None, :], sides, centre - offset


def _cell_polygons_function():
    try:
        from ..plotting import cell_polygons
    except ImportError:  # pragma: no cover - only when plotting.py is absent
        return _local_cell_polygons
    return cell_polygons


def periodic_copies(verts, box):
    """Indices and shifted vertex arrays of every periodic copy of each polygon that overlaps
    the box ``[0, Lx) x [0, Ly)`` (the originals included)."""
    lo = verts.min(axis=1)
    hi = verts.max(axis=1)
    idx, out = [], []
    for sx in (-1, 0, 1):
        for sy in (-1, 0, 1):
            d = np.array([sx * box[0], sy * box[1]])
            hit = ((hi[:, 0] + d[0] > 0) & (lo[:, 0] + d[0] < box[0])
                   & (hi[:, 1] + d[1] > 0) & (lo[:, 1] + d[1] < box[1]))
            if hit.any():
                which = np.flatnonzero(hit)
                idx.append(which)
                out.append(verts[which] + d)
    return np.concatenate(idx), np.concatenate(out)


def fill_polygons(verts, labels, height, width):
    """(height, width) int64 image of ``labels[p] + 1`` inside polygon p, 0 outside, -1 where
    two polygons claim a pixel. ``verts`` (M, K, 2) in pixel coordinates (x right, y down),
    rows past a polygon's last vertex repeating it."""
    m = len(verts)
    if m == 0:
        return np.zeros((height, width), np.int64)
    x0 = verts[:, :, 0]
    y0 = verts[:, :, 1]
    x1 = np.roll(x0, -1, axis=1)
    y1 = np.roll(y0, -1, axis=1)
    first = np.ceil(y0.min(axis=1) - 0.5).astype(np.int64)
    last = np.floor(y0.max(axis=1) - 0.5).astype(np.int64)
    span = int(max(1, (last - first).max() + 1))
    rows = first[:, None] + np.arange(span)[None, :]                       # (M, B)
    yc = (rows + 0.5)[:, :, None]                                            # (M, B, 1)
    a, b = y0[:, None, :], y1[:, None, :]
    cross = (a <= yc) != (b <= yc)                                           # (M, B, K)
    dy = np.where(cross, b - a, 1.0)
    xi = x0[:, None, :] + (yc - a) * (x1 - x0)[:, None, :] / dy
    left = np.where(cross, xi, np.inf).min(axis=2)
    right = np.where(cross, xi, -np.inf).max(axis=2)
    ok = (rows <= last[:, None]) & (rows >= 0) & (rows < height) & np.isfinite(left)
    start = np.clip(np.ceil(left - 0.5), 0, width).astype(np.int64)
    stop = np.clip(np.ceil(right - 0.5), 0, width).astype(np.int64)
    ok &= stop > start
    r = rows[ok]
    # one pass: each span adds (label + 1) + 2**32 at its start and removes it at its stop;
    # after the running sum a pixel holds (number of spans covering it) * 2**32 + label sum
    lab = np.broadcast_to((labels + 1)[:, None], rows.shape)[ok].astype(np.int64) + (1 << 32)
    diff = np.zeros(height * (width + 1), np.int64)
    np.add.at(diff, r * (width + 1) + start[ok], lab)
    np.subtract.at(diff, r * (width + 1) + stop[ok], lab)
    acc = np.cumsum(diff.reshape(height, width + 1)[:, :width], axis=1)
    out = acc & ((1 << 32) - 1)
    out[(acc >> 32) > 1] = -1
    return out


class TissueRenderer:
    """Draws frames of one box size; ``frame(...)`` returns an (H, W, 3) uint8 array."""

    def __init__(self, box, zeta_range, width=480):
        self.box = np.asarray(box, float)
        lo, hi = zeta_range
        self._passive = hi if abs(hi) <= abs(lo) else lo
        self._active = lo if self._passive == hi else hi
        w = int(width) + int(width) % 2
        h = int(round(w * self.box[1] / self.box[0]))
        h += h % 2  # even sizes keep video encoders happy
        self.size = (h, w)
        self.scale = w / self.box[0]  # pixels per unit length (y scale matches up to rounding)
        self._sy = h / self.box[1]
        self._image = np.empty((h, w, 3), np.uint8)
        self._cell_polygons = _cell_polygons_function()
        self._window = None

    # ------------------------------------------------------------------ helpers
    def _to_pixels(self, xy):
        xy = np.asarray(xy, float)
        out = np.empty_like(xy)
        out[..., 0] = xy[..., 0] * self.scale
        out[..., 1] = (self.box[1] - xy[..., 1]) * self._sy
        return out

    def _stamp(self, px, color, thick=1):
        """Set the pixels at (x, y) pixel coordinates (wrapped), as squares of side ``thick``."""
        h, w = self.size
        if len(px) == 0:
            return
        j = np.floor(px[:, 0]).astype(np.int64) - thick // 2
        i = np.floor(px[:, 1]).astype(np.int64) - thick // 2
        off = np.arange(thick)
        ii = (i[:, None, None] + off[None, :, None]) % h
        jj = (j[:, None, None] + off[None, None, :]) % w
        self._image.reshape(-1, 3)[(ii * w + jj).ravel()] = color

    def _segments(self, a, b, color, thick=1):
        """Pixel strokes from a[k] to b[k] (pixel coordinates)."""
        if len(a) == 0:
            return
        n = int(np.ceil(np.max(np.hypot(*(b - a).T)))) + 2
        t = np.linspace(0.0, 1.0, n)[None, :, None]
        pts = a[:, None, :] + t * (b - a)[:, None, :]
        self._stamp(pts.reshape(-1, 2), color, thick)

    def _ring(self, centres, radius, color, thick=2):
        if len(centres) == 0:
            return
        n = max(16, int(2 * np.pi * radius))
        ang = np.linspace(0, 2 * np.pi, n, endpoint=False)
        ring = np.stack([np.cos(ang), np.sin(ang)], axis=1) * radius
        self._stamp((centres[:, None, :] + ring[None]).reshape(-1, 2), color, thick)

    # ------------------------------------------------------------------ frames
    def frame(self, sim, defects=None, target=None):
        """``defects``: a structured array with fields charge, x, y, kind (1 = vortex)."""
        h, w = self.size
        verts, sides, centres = self._cell_polygons(sim)
        geom = sim.geometry()
        nc = len(sides)
        idx, polys = periodic_copies(verts, self.box)
        label = fill_polygons(self._to_pixels(polys), idx, h, w)
        activity = np.clip((sim.tissue.zeta - self._passive) / (self._active - self._passive),
                           0.0, 1.0)
        colours = np.empty((nc + 1, 3), np.uint8)
        colours[0] = OUTLINE
        colours[1:] = PALETTE[np.rint(activity * 255).astype(np.int64)]
        edge = label <= 0
        edge[:, :-1] |= label[:, :-1] != label[:, 1:]
        edge[:-1, :] |= label[:-1, :] != label[1:, :]
        label[edge] = 0
        img = self._image
        np.take(colours, label, axis=0, out=img)

        d = np.asarray(geom.director)
        has = (d[:, 0] != 0.0) | (d[:, 1] != 0.0)
        psi = 0.5 * np.arctan2(d[has, 1], d[has, 0])
        half = 0.42 * np.minimum(1.0, 0.3 + 4.0 * np.asarray(geom.elongation)[has])
        u = np.stack([np.cos(psi), np.sin(psi)], axis=1) * half[:, None]
        c = centres[has]
        thick = 2 if self.scale >= 20 else 1
        self._segments(self._to_pixels(c - u), self._to_pixels(c + u), DIRECTOR, thick)

        r = max(4.0, 0.55 * self.scale)
        line = 2 if r >= 6 else 1
        if defects is not None and len(defects):
            q = defects["charge"]
            vortex = defects["kind"] == 1  # observables.defect_table: 1 = vortex
            p = self._to_pixels(np.stack([defects["x"] % self.box[0],
                                          defects["y"] % self.box[1]], axis=1))
            self._ring(p[q == 1.0], r, BLUE, line)
            self._stamp(p[(q == 1.0) & vortex], BLUE, max(3, int(r / 2)))
            self._stamp(p[(q > 0) & (q != 1.0)], BLUE, max(3, int(r / 2)))
            neg = p[q < 0]
            if len(neg):
                tri = r * 0.8 * np.array([[0.0, -1.0], [0.87, 0.5], [-0.87, 0.5]])
                a = (neg[:, None, :] + tri[None]).reshape(-1, 2)
                b = (neg[:, None, :] + np.roll(tri, -1, axis=0)[None]).reshape(-1, 2)
                self._segments(a, b, GREEN, line)
        if target is not None:
            p = self._to_pixels(np.asarray(target, float)[None, :])
            k = 0.8 * r
            a = p + np.array([[-k, -k], [-k, k]])
            b = p + np.array([[k, k], [k, -k]])
            self._segments(a, b, MAGENTA, 3)
        return img.copy()

    # ------------------------------------------------------------------ human window
    def show(self, frame, fps, title=""):
        """Show ``frame`` in a pyplot window (needs an interactive matplotlib backend)."""
        import matplotlib
        import matplotlib.pyplot as plt

        if matplotlib.get_backend().lower() in NON_INTERACTIVE:
            if self._window is None:
                warnings.warn(f"render_mode='human' needs an interactive matplotlib backend "
                              f"(current: {matplotlib.get_backend()!r}); frames are drawn but "
                              "not shown. Use render_mode='rgb_array' to record them.",
                              RuntimeWarning, stacklevel=3)
                self._window = False
            return
        if not self._window:
            plt.ion()
            fig, ax = plt.subplots(figsize=(self.size[1] / 100.0, self.size[0] / 100.0 + 0.3))
            ax.set_axis_off()
            fig.subplots_adjust(0, 0, 1, 1 - 0.3 / (self.size[0] / 100.0 + 0.3))
            image = ax.imshow(frame)
            self._window = (fig, ax, image)
            fig.show()
        fig, ax, image = self._window
        image.set_data(frame)
        ax.set_title(title, fontsize=9, family="monospace")
        fig.canvas.draw_idle()
        fig.canvas.flush_events()
        plt.pause(1.0 / fps)

    def close(self):
        if self._window:
            import matplotlib.pyplot as plt

            plt.close(self._window[0])
        self._window = None
