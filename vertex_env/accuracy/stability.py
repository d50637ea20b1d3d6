"""The largest stable step of each scheme, and what happens beyond it.

A step is *stable* when every seed of the paper's scene runs to time ``t`` with no
``NumericalInstabilityError`` and ``sim.check()`` (every invariant of the tissue) passes at the
end. A failure is reported at ``t_reached``, the time of the last good state (the step after
it broke the tissue). The search scans a grid of steps upwards until one fails, then bisects
(geometrically) between the last stable and the first unstable grid step. Beyond the limit,
every seed is run at a few multiples of it and the failure (its reason, and after how long) is
recorded. For the
adaptive scheme the step searched is the scene's dt, the largest step the error control may take.

Stability over a finite time is a statement about that time: runs at a step just below the limit
may still fail later, and a step above it may survive a given seed for a while.
"""
from __future__ import annotations

import math
import time

from ..scene import Scene
from ..simulation import NumericalInstabilityError, Simulation
from .common import warm_up

TRIAL_COLUMNS = ("scheme", "tolerance", "phase", "dt", "seed", "stable", "t_reached", "steps",
                 "mean_step", "cpu_s_per_t", "outcome")
LIMIT_COLUMNS = ("scheme", "tolerance", "largest_stable_dt", "smallest_unstable_dt", "t",
                 "seeds", "cells", "mean_step_at_limit", "cpu_s_per_t_at_limit", "beyond",
                 "failures")
DEFAULT_GRID = (0.025, 0.05, 0.1, 0.2, 0.4, 0.8, 1.6, 3.2)
BEYOND = (1.1, 1.5, 2.0, 4.0)


def trial(scheme, dt, seed, nx=16, ny=16, t=100.0, p0=3.2, zeta=-0.18, tolerance=None):
    """One run of the paper's scene; a dict of ``TRIAL_COLUMNS`` (without ``phase``)."""
    warm_up()
    fields = dict(nx=nx, ny=ny, p0=p0, zeta=zeta, seed=seed, integrator=scheme, dt=dt)
    if tolerance is not None:
        fields["tolerance"] = tolerance
    sim = Simulation(Scene(**fields))
    outcome = "stable"
    c0 = time.process_time()
    try:
        if scheme == "adaptive":
            sim.run(t)
        else:
            sim.step(int(math.ceil(t / dt - 1e-9)))
        sim.check()
    except NumericalInstabilityError as exc:
        outcome = exc.reason
    except Exception as exc:  # TopologyError from check(), or anything else that broke
        outcome = f"{type(exc).__name__}: {exc}"
    cpu = time.process_time() - c0
    return dict(scheme=scheme, tolerance=tolerance if tolerance is not None else float("nan"),
                dt=dt, seed=seed, stable=outcome == "stable", t_reached=sim.t, steps=sim.steps,
                mean_step=sim.t / sim.steps if sim.steps else float("nan"),
                cpu_s_per_t=cpu / max(sim.t, 1e-12), outcome=outcome)


def largest_stable_step(scheme, seeds=(0, 1, 2), grid=DEFAULT_GRID, iterations=6, beyond=BEYOND,
                        tolerance=None, log=None, **scene):
    """(limit row of ``LIMIT_COLUMNS``, trial rows) for one scheme."""
    trials = []

    def stable_at(dt, phase, all_seeds=False):
        ok = True
        for seed in seeds:
            row = trial(scheme, dt, seed, tolerance=tolerance, **scene)
            row["phase"] = phase
            trials.append(row)
            ok = ok and row["stable"]
            if not ok and not all_seeds:
                break
        if log:
            last = trials[-1]
            log(f"  {scheme:>8}{'' if tolerance is None else f' tol {tolerance:g}'} dt {dt:.4g}: "
                + ("stable" if ok else "UNSTABLE (seed %d at t = %.4g: %s)"
                   % (last["seed"], last["t_reached"], last["outcome"])))
        return ok

    lo, hi = None, None
    for dt in grid:
        if stable_at(dt, "grid"):
            lo = dt
        else:
            hi = dt
            break
    if lo is not None and hi is not None:
        for _ in range(iterations):
            mid = math.sqrt(lo * hi)
            if stable_at(mid, "bisect"):
                lo = mid
            else:
                hi = mid
    beyond_text = []
    if lo is not None and hi is not None:
        for f in beyond:
            dt = lo * f
            stable_at(dt, "beyond", all_seeds=True)
            rows = [r for r in trials if r["phase"] == "beyond" and r["dt"] == dt]
            failed = [r for r in rows if not r["stable"]]
            if failed:
                times = sorted(r["t_reached"] for r in failed)
                beyond_text.append(f"{f:g}x: {len(failed)}/{len(rows)} fail, at t = "
                                   f"{', '.join(f'{x:.3g}' for x in times)}")
            else:
                beyond_text.append(f"{f:g}x: all {len(rows)} stable")
    failures = sorted({r["outcome"] for r in trials if not r["stable"]})
    at_limit = [r for r in trials if lo is not None and r["dt"] == lo and r["stable"]]
    limit = dict(scheme=scheme, tolerance=tolerance if tolerance is not None else float("nan"),
                 largest_stable_dt=lo if lo is not None else float("nan"),
                 smallest_unstable_dt=hi if hi is not None else float("nan"),
                 t=scene.get("t", 100.0), seeds=len(seeds),
                 cells=scene.get("nx", 16) * scene.get("ny", 16),
                 mean_step_at_limit=(sum(r["mean_step"] for r in at_limit) / len(at_limit)
                                     if at_limit else float("nan")),
                 cpu_s_per_t_at_limit=(
                     sorted(r["cpu_s_per_t"] for r in at_limit)[len(at_limit) // 2]
                     if at_limit else float("nan")),
                 beyond=" | ".join(beyond_text) if beyond_text else (
                     f"stable at every dt tried (up to {grid[-1]:g})" if hi is None else
                     "unstable already at the smallest dt tried"),
                 failures="; ".join(failures) if failures else "none")
    return limit, trials


def stability_study(schemes=("euler", "heun", "rk4"), adaptive_tolerances=(1e-2, 1e-3),
                    log=None, **kwargs):
    """Limits (and all trials) for every fixed-step scheme and each adaptive tolerance."""
    limits, trials = [], []
    jobs = [(s, None) for s in schemes] + [("adaptive", tol) for tol in adaptive_tolerances]
    for scheme, tol in jobs:
        limit, rows = largest_stable_step(scheme, tolerance=tol, log=log, **kwargs)
        limits.append(limit)
        trials += rows
    return limits, trials
