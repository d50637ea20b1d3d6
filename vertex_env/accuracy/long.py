"""Long horizon: the paper's observables at a fixed time over an ensemble of seeds, for each
numerical setting, against a reference ensemble at a small step.

The dynamics is chaotic (T1 cascades, director flips), so single trajectories of two settings
part within a few time units; what must agree is the statistics. At time ``t`` every member
reports the nematic order S, the mean shape index <q>, the number of +1 defects (the paper's
finder, ``observables.defects``, charge exactly +1) and the T1 rate over (t/2, t]. A setting
is *consistent* with the reference when, for all four observables, the 95% confidence interval
(Welch, ``stats.welch_difference_ci``) of the difference of the ensemble means contains 0.
"""
from __future__ import annotations

import math
import statistics
import time
from dataclasses import dataclass

import numpy as np

from ..scene import Scene
from ..simulation import NumericalInstabilityError, Simulation
from ..stats import mean_ci, welch_difference_ci
from .common import EVALUATIONS, warm_up

OBSERVABLES = ("S", "q", "defects", "t1_rate")
OBSERVABLE_LABELS = {"S": "nematic order S", "q": "mean shape index <q>",
                     "defects": "+1 defects", "t1_rate": "T1 rate (per unit t)"}
MEMBER_COLUMNS = ("setting", "scheme", "dt", "tolerance", "seed", "t", "steps", "S", "q",
                  "defects", "t1_rate", "t1_count", "cpu_s", "cpu_s_per_t", "status")
SUMMARY_COLUMNS = (("setting", "scheme", "dt", "tolerance", "reference", "members", "failed")
                   + tuple(f"{o}_{k}" for o in OBSERVABLES
                           for k in ("mean", "ci", "diff", "diff_ci", "ok"))
                   + ("consistent", "cpu_s_per_t", "speedup_vs_reference"))


@dataclass(frozen=True)
class Setting:
    """One numerical setting: a scheme and its step (the largest step, for ``adaptive``)."""

    scheme: str
    dt: float
    tolerance: float | None = None

    @property
    def label(self) -> str:
        if self.scheme == "adaptive":
            return f"adaptive tol={self.tolerance:g}"
        return f"{self.scheme} dt={self.dt:g}"

    def fields(self) -> dict:
        out = dict(integrator=self.scheme, dt=self.dt)
        if self.tolerance is not None:
            out["tolerance"] = self.tolerance
        return out

    def relative_cost(self) -> float:
        """Rate evaluations per unit time (a guess of the cost, to schedule long runs first)."""
        return EVALUATIONS[self.scheme] / (self.dt if self.scheme != "adaptive" else 0.01)


def run_member(scene_fields: dict, duration: float) -> dict:
    """Run one member from t = 0 to ``duration``; its observables and CPU time."""
    from ..observables import defects, mean_shape_index, nematic_order, t1_rate

    warm_up()
    scene = Scene.from_dict(scene_fields)
    sim = Simulation(scene)
    status = "ok"
    c0 = time.process_time()
    try:
        if scene.integrator == "adaptive":
            sim.run(duration)
        else:
            sim.step(scene.steps_in(duration))
        sim.check()
    except NumericalInstabilityError as exc:
        status = f"failed at t = {exc.time:.4g}: {exc.reason}"
    except Exception as exc:  # a broken invariant (TopologyError) counts as a failure too
        status = f"failed: {type(exc).__name__}: {exc}"
    cpu = time.process_time() - c0
    row = dict(seed=scene.seed, t=sim.t, steps=sim.steps, cpu_s=cpu,
               cpu_s_per_t=cpu / max(sim.t, 1e-12), status=status,
               t1_count=int(len(sim.t1_events)))
    if status == "ok":
        row.update(S=float(nematic_order(sim)), q=float(mean_shape_index(sim)),
                   defects=int(sum(1 for d in defects(sim) if d.charge == 1)),
                   t1_rate=float(t1_rate(sim, duration / 2)))
    else:
        row.update(S=float("nan"), q=float("nan"), defects=float("nan"), t1_rate=float("nan"))
    return row


def _member_task(args):
    setting, scene_fields, duration = args
    row = run_member(scene_fields, duration)
    row.update(setting=setting.label, scheme=setting.scheme, dt=setting.dt,
               tolerance=setting.tolerance if setting.tolerance is not None else float("nan"))
    return row


def run_ensembles(settings, reference: Setting, nx=16, ny=16, t=200.0, seeds=range(6),
                  p0=3.2, zeta=-0.18, jobs=1, log=None):
    """Every member of every setting (the reference first in the list). Returns member rows."""
    all_settings = [reference] + [s for s in settings if s != reference]
    tasks = []
    for s in all_settings:
        for seed in seeds:
            fields = Scene(nx=nx, ny=ny, p0=p0, zeta=zeta, seed=int(seed), **s.fields()).to_dict()
            tasks.append((s, fields, float(t)))
    order = sorted(range(len(tasks)), key=lambda i: -tasks[i][0].relative_cost())
    rows = [None] * len(tasks)
    done = 0

    def report(i, row):
        nonlocal done
        done += 1
        rows[i] = row
        if log:
            log(f"  [{done}/{len(tasks)}] {row['setting']:>22} seed {row['seed']}: "
                f"S = {row['S']:.3f}, <q> = {row['q']:.3f}, +1 defects {row['defects']}, "
                f"T1 rate {row['t1_rate']:.3g}, {row['cpu_s']:.1f} cpu s ({row['status']})")

    if jobs <= 1:
        for i in order:
            report(i, _member_task(tasks[i]))
    else:
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor, as_completed

        with ProcessPoolExecutor(max_workers=jobs, mp_context=mp.get_context("spawn"),
                                 initializer=warm_up) as pool:
            futures = {pool.submit(_member_task, tasks[i]): i for i in order}
            for f in as_completed(futures):
                report(futures[f], f.result())
    return rows


def summarise(rows, reference: Setting):
    """One row per setting (``SUMMARY_COLUMNS``): ensemble means with 95% CIs, the differences
    to the reference with their Welch 95% CIs, whether each lies within its CI, and the
    median CPU seconds per unit of simulated time."""
    labels = list(dict.fromkeys(r["setting"] for r in rows))
    ref_rows = [r for r in rows if r["setting"] == reference.label]
    ref_cost = statistics.median(r["cpu_s_per_t"] for r in ref_rows)
    out = []
    for label in labels:
        mine = [r for r in rows if r["setting"] == label]
        ok = [r for r in mine if r["status"] == "ok"]
        first = mine[0]
        row = dict(setting=label, scheme=first["scheme"], dt=first["dt"],
                   tolerance=first["tolerance"], reference=label == reference.label,
                   members=len(mine), failed=len(mine) - len(ok))
        consistent = len(ok) == len(mine) and len(ok) >= 2
        for o in OBSERVABLES:
            mean = mean_ci([r[o] for r in ok])
            diff = welch_difference_ci([r[o] for r in ok],
                                       [r[o] for r in ref_rows if r["status"] == "ok"])
            m, ci, d, dci = mean.estimate, mean.half_width, diff.estimate, diff.half_width
            within = bool(np.isfinite(d) and abs(d) <= dci)
            row.update({f"{o}_mean": m, f"{o}_ci": ci, f"{o}_diff": d, f"{o}_diff_ci": dci,
                        f"{o}_ok": within})
            consistent = consistent and within
        cost = statistics.median(r["cpu_s_per_t"] for r in ok) if ok else float("nan")
        row.update(consistent=consistent, cpu_s_per_t=cost,
                   speedup_vs_reference=ref_cost / cost if ok else float("nan"))
        out.append(row)
    return out


def recommend(summary):
    """The cheapest non-reference setting consistent with the reference (None if none is)."""
    good = [r for r in summary if r["consistent"] and not r["reference"]
            and math.isfinite(r["cpu_s_per_t"])]
    return min(good, key=lambda r: r["cpu_s_per_t"]) if good else None
