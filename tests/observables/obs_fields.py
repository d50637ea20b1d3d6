"""Synthetic director fields with known defects, and torus distances, for the observables tests.

(A uniquely named module rather than conftest.py, so that importing it can never pick up
another folder's conftest.)
"""
import numpy as np


def torus_field(sim, x0, y0, power=1, sign=1.0):
    """Director angles psi = arg(f) / 2 with f = sign * (sin kx X + i sin ky Y)^power, X = x - x0.

    f is smooth and periodic on the box; its zeros are (x0, y0), its antipode and the two
    half-box points. For power 1 they carry +1/2 at (x0, y0) and at the antipode and -1/2 at
    the other two; for power 2, +1 (aster for sign +1, vortex for sign -1) and -1.
    """
    c = sim.geometry().centre
    box = sim.box
    X = c[:, 0] - x0
    Y = c[:, 1] - y0
    f = sign * (np.sin(2 * np.pi * X / box[0]) + 1j * np.sin(2 * np.pi * Y / box[1])) ** power
    return 0.5 * np.angle(f)


def zeros_of_torus_field(sim, x0, y0):
    """The four zeros of ``torus_field``: (x0, y0), antipode, (x0 + Lx/2, y0), (x0, y0 + Ly/2)."""
    lx, ly = sim.box
    return {
        "origin": (x0 % lx, y0 % ly),
        "antipode": ((x0 + lx / 2) % lx, (y0 + ly / 2) % ly),
        "x_half": ((x0 + lx / 2) % lx, y0 % ly),
        "y_half": (x0 % lx, (y0 + ly / 2) % ly),
    }


def torus_distance(sim, a, b):
    box = sim.box
    d = np.asarray(a, float) - np.asarray(b, float)
    d -= box * np.round(d / box)
    return float(np.hypot(*d))
