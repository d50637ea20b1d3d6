"""The periodic box: minimum image, wrapping into the box, binning positions into a grid.

The one owner of this arithmetic for the Python-side readers of positions (``Simulation.vertices``,
the observables, the tissue plot, the accuracy study). Box ``(Lx, Ly)``; the NumPy functions
take arrays whose last axis is (x, y). The ``*_1d`` kernels are the same arithmetic on one
coordinate, inlined into compiled loops. The core's own kernels need none of this: every edge
vector is exact through the integer periodic shifts of the half-edges (``mesh.halfedge``).

Conventions: the minimum image of ``d`` is ``d - L rint(d / L)``, in ``[-L/2, L/2]`` (rint rounds
half to even, so the image of ``-d`` is minus that of ``d``); wrapping is ``x - L floor(x / L)``,
in ``[0, L)`` up to rounding (a tiny negative ``x`` can give ``L`` itself).
"""
import numpy as np

from vertex_env._jit import inline_kernel


def minimum_image(d, box) -> np.ndarray:
    """The shortest periodic image of displacements ``d[..., 2]``."""
    d = np.asarray(d, dtype=np.float64)
    box = np.asarray(box, dtype=np.float64)
    return d - box * np.rint(d / box)


def distance(a, b, box) -> np.ndarray:
    """Minimum-image distance between points ``a[..., 2]`` and ``b[..., 2]``."""
    d = minimum_image(np.asarray(b, np.float64) - np.asarray(a, np.float64), box)
    return np.hypot(d[..., 0], d[..., 1])


def image_offset(x, box) -> np.ndarray:
    """The whole-box shift ``L floor(x / L)`` that ``wrap`` removes from points ``x[..., 2]``
    (to move an unwrapped polygon along with its centre)."""
    x = np.asarray(x, dtype=np.float64)
    box = np.asarray(box, dtype=np.float64)
    return np.floor(x / box) * box


def wrap(x, box) -> np.ndarray:
    """Points ``x[..., 2]`` brought into the box by whole box lengths."""
    x = np.asarray(x, dtype=np.float64)
    return x - image_offset(x, box)


def bin_index(points, box, shape) -> np.ndarray:
    """Flat index ``row * nx + column`` of the grid bin of every point ``points[n, 2]``, on a grid
    of ``shape = (ny, nx)`` bins over the box (row = y bin, from the bottom; column = x bin).
    Points are wrapped first (``np.mod``); a point that rounds onto the far edge falls in the
    last bin."""
    ny, nx = (int(s) for s in shape)
    if ny < 1 or nx < 1:
        raise ValueError(f"shape must be (ny, nx) with both >= 1, got {shape!r}")
    p = np.asarray(points, dtype=np.float64)
    box = np.asarray(box, dtype=np.float64)
    fx = np.mod(p[:, 0], box[0]) * (nx / box[0])
    fy = np.mod(p[:, 1], box[1]) * (ny / box[1])
    ix = np.minimum(fx.astype(np.int64), nx - 1)
    iy = np.minimum(fy.astype(np.int64), ny - 1)
    return iy * nx + ix


@inline_kernel
def min_image_1d(d, length):
    """Minimum image of one coordinate difference."""
    return d - length * np.rint(d / length)


@inline_kernel
def min_image_scaled_1d(d, length, inv_length):
    """``min_image_1d`` with the reciprocal ``1 / length`` given: a multiply instead of a divide
    for hot loops (the result may differ from ``min_image_1d`` in the last bit)."""
    return d - length * np.rint(d * inv_length)


@inline_kernel
def wrap_1d(x, length):
    """One coordinate brought into ``[0, length)`` by whole lengths."""
    return x - length * np.floor(x / length)
