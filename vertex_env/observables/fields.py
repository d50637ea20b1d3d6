"""Per-cell director angles, from the geometry or from an explicit field, and small kernels.

A director is kept as its angle ``psi`` in radians (headless: psi and psi + pi are the same);
a cell without a director (equal gyration eigenvalues) has ``psi = NaN``. Explicit fields, used to
test the defect finder apart from the mechanics, may be given as angles (NaN = none) or as the
geometry's nematic pairs ``(cos 2psi, sin 2psi)`` with ``(0, 0)`` = none.
"""
import numpy as np

from vertex_env._jit import inline_kernel, kernel

INV_PI = 1.0 / np.pi


@kernel
def nematic_to_angle(director):
    """psi = atan2(sin 2psi, cos 2psi) / 2 per cell; NaN where the pair is (0, 0)."""
    nc = director.shape[0]
    out = np.empty(nc)
    for c in range(nc):
        a = director[c, 0]
        b = director[c, 1]
        if a == 0.0 and b == 0.0:
            out[c] = np.nan
        else:
            out[c] = 0.5 * np.arctan2(b, a)
    return out


@inline_kernel
def half_turns(dpsi):
    """Whole half-turns removed when wrapping a headless difference into [-pi/2, pi/2].

    ``dpsi - pi * half_turns(dpsi)`` is the wrapped difference. The function is odd
    (rint rounds half to even), so the wrapped difference of (a, b) is minus that of (b, a),
    which makes loop sums cancel exactly pair by pair.
    """
    return np.rint(dpsi * INV_PI)


def director_angles(sim, directors=None, geometry=None) -> np.ndarray:
    """(nc,) director angles of ``sim``'s cells, or of the explicit field ``directors``."""
    nc = len(sim.tissue.cell_he)
    if directors is None:
        geom = sim.geometry() if geometry is None else geometry
        return nematic_to_angle(geom.director)
    arr = np.asarray(directors, dtype=np.float64)
    if arr.shape == (nc,):
        return arr.copy()
    if arr.shape == (nc, 2):
        return nematic_to_angle(np.ascontiguousarray(arr))
    raise ValueError(f"directors must be ({nc},) angles or ({nc}, 2) (cos 2psi, sin 2psi) pairs, "
                     f"got shape {arr.shape}")
