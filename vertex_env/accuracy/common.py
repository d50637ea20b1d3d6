"""Shared pieces of the accuracy-cost study: state distances, CPU timing, order fits
(confidence intervals come from ``vertex_env.stats``).

Costs are CPU seconds of this process (``time.process_time``), which a busy machine disturbs
far less than wall-clock time; every cost the study reports is a median.
"""
from __future__ import annotations

import time

import numpy as np

from ..periodic import minimum_image
from ..scene import Scene
from ..simulation import Simulation

SCHEMES = ("euler", "heun", "rk4", "adaptive")
NOMINAL_ORDER = {"euler": 1, "heun": 2, "rk4": 4, "adaptive": 3}
# rate evaluations per step (the adaptive scheme: 3 new ones per attempt, first-same-as-last)
EVALUATIONS = {"euler": 1, "heun": 2, "rk4": 4, "adaptive": 3}


def position_error(a: Simulation, b: Simulation) -> float:
    """Largest distance (minimum image) between the same live vertex in two states of one
    topology."""
    if a.tissue.pos.shape != b.tissue.pos.shape:
        raise ValueError("the two states have different vertex slots")
    d = minimum_image(a.tissue.pos - b.tissue.pos, a.box)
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


# --------------------------------------------------------------------------- fits
def fit_order(steps, errors, floor=0.0):
    """Slope of log(error) against log(step) over the points with error above ``floor``
    (NaN with fewer than two)."""
    s = np.asarray(steps, dtype=float)
    e = np.asarray(errors, dtype=float)
    keep = np.isfinite(e) & np.isfinite(s) & (e > floor) & (s > 0)
    if keep.sum() < 2:
        return float("nan"), int(keep.sum())
    return float(np.polyfit(np.log(s[keep]), np.log(e[keep]), 1)[0]), int(keep.sum())
