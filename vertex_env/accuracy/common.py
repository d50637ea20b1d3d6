"""Shared pieces of the accuracy-cost study: state distances, CPU timing, confidence intervals.

Costs are CPU seconds of this process (``time.process_time``), which a busy machine disturbs
far less than wall-clock time; every cost the study reports is a median.
"""
from __future__ import annotations

import math
import time

import numpy as np

from ..scene import Scene
from ..simulation import Simulation

SCHEMES = ("euler", "heun", "rk4", "adaptive")
NOMINAL_ORDER = {"euler": 1, "heun": 2, "rk4": 4, "adaptive": 3}
# rate evaluations per step (the adaptive scheme: 3 new ones per attempt, first-same-as-last)
EVALUATIONS = {"euler": 1, "heun": 2, "rk4": 4, "adaptive": 3}


def with_scene(sim: Simulation, scene: Scene) -> Simulation:
    """An independent simulation in exactly ``sim``'s state, advanced from now on under
    ``scene`` (other integrator, dt, effects): ``Simulation.copy(scene)``."""
    if scene.nx != sim.scene.nx or scene.ny != sim.scene.ny:
        raise ValueError("with_scene keeps the tissue: nx, ny must not change")
    return sim.copy(scene)


def position_error(a: Simulation, b: Simulation) -> float:
    """Largest distance (minimum image) between the same live vertex in two states of one
    topology."""
    if a.tissue.pos.shape != b.tissue.pos.shape:
        raise ValueError("the two states have different vertex slots")
    d = a.tissue.pos - b.tissue.pos
    box = a.box
    d -= np.round(d / box) * box
    alive = a.vertex_alive & b.vertex_alive
    return float(np.sqrt((d[alive] ** 2).sum(axis=1)).max())


def tension_error(a: Simulation, b: Simulation) -> float:
    """Largest |gamma_a - gamma_b| over the live junctions."""
    alive = a.junction_alive & b.junction_alive
    return float(np.abs(a.tensions[alive] - b.tensions[alive]).max())


def cpu_seconds(fn):
    """(result of fn(), CPU seconds it took)."""
    c0 = time.process_time()
    out = fn()
    return out, time.process_time() - c0


_WARM = False


def warm_up() -> None:
    """Load (or compile) every kernel the study times, once per process, outside any timing."""
    global _WARM
    if _WARM:
        return
    from ..observables import defects, mean_shape_index, nematic_order

    for scheme in SCHEMES:
        sim = Simulation(Scene(nx=8, ny=8, integrator=scheme, dt=0.01, tolerance=1e-3))
        sim.run(0.05)
        sim.check()
    nematic_order(sim)
    mean_shape_index(sim)
    defects(sim)
    _WARM = True


# --------------------------------------------------------------------------- statistics
# two-sided 95% quantiles of Student's t, interpolated linearly in 1/df between these points
_T975 = {1: 12.706, 2: 4.303, 3: 3.182, 4: 2.776, 5: 2.571, 6: 2.447, 7: 2.365, 8: 2.306,
         9: 2.262, 10: 2.228, 11: 2.201, 12: 2.179, 13: 2.160, 14: 2.145, 15: 2.131,
         16: 2.120, 17: 2.110, 18: 2.101, 19: 2.093, 20: 2.086, 22: 2.074, 24: 2.064,
         26: 2.056, 28: 2.048, 30: 2.042, 40: 2.021, 60: 2.000, 120: 1.980}
_Z975 = 1.959964


def t975(df: float) -> float:
    """The 97.5% quantile of Student's t with ``df`` (possibly fractional) degrees of freedom."""
    if not df >= 1:
        return float("nan")
    keys = sorted(_T975)
    if df >= keys[-1]:
        x, x0 = 1.0 / df, 1.0 / keys[-1]
        return _Z975 + (_T975[keys[-1]] - _Z975) * x / x0
    for lo, hi in zip(keys, keys[1:]):
        if lo <= df <= hi:
            x, xl, xh = 1.0 / df, 1.0 / lo, 1.0 / hi
            w = (x - xh) / (xl - xh)
            return _T975[hi] + w * (_T975[lo] - _T975[hi])
    return float("nan")


def mean_ci(values):
    """(mean, half-width of the 95% confidence interval of the mean, n) of the finite values."""
    x = np.asarray([v for v in values if v is not None and np.isfinite(v)], dtype=float)
    n = len(x)
    if n == 0:
        return float("nan"), float("nan"), 0
    if n == 1:
        return float(x[0]), float("nan"), 1
    return float(x.mean()), float(t975(n - 1) * x.std(ddof=1) / math.sqrt(n)), n


def welch(a, b):
    """(mean(a) - mean(b), half-width of its 95% confidence interval) by Welch's t."""
    a = np.asarray([v for v in a if np.isfinite(v)], dtype=float)
    b = np.asarray([v for v in b if np.isfinite(v)], dtype=float)
    if len(a) < 2 or len(b) < 2:
        return float("nan"), float("nan")
    va, vb = a.var(ddof=1) / len(a), b.var(ddof=1) / len(b)
    diff = float(a.mean() - b.mean())
    se2 = va + vb
    if se2 == 0:
        return diff, 0.0
    df = se2 ** 2 / (va ** 2 / (len(a) - 1) + vb ** 2 / (len(b) - 1))
    return diff, float(t975(df) * math.sqrt(se2))


def fit_order(steps, errors, floor=0.0):
    """Slope of log(error) against log(step) over the points with error above ``floor``
    (NaN with fewer than two)."""
    s = np.asarray(steps, dtype=float)
    e = np.asarray(errors, dtype=float)
    keep = np.isfinite(e) & np.isfinite(s) & (e > floor) & (s > 0)
    if keep.sum() < 2:
        return float("nan"), int(keep.sum())
    return float(np.polyfit(np.log(s[keep]), np.log(e[keep]), 1)[0]), int(keep.sum())
