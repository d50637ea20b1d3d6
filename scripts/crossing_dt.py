"""Is a stored run's stop on a crossing a step-size artefact? Rerun it close to its stop, then
continue from that one state with smaller steps (and other integrators) and see whether the
crossing still comes, and when.

    python scripts/crossing_dt.py /work/runs/paper/dynamics.h5 A_s4 [--before 20] [--after 20]
        [--dts 0.01,0.001] [--integrators euler,heun] [--policies raise,collapse] [--heal 400]

The run is replayed from t = 0 with its own scene to ``t_stop - before`` (the trajectory is the
stored one: the core is deterministic), then each (integrator, dt) continues from a copy of that
state to ``t_stop + after``. Printed: where each stopped (or that it did not) and which edges of
the stopped cell cross. ``--heal T`` continues the same state under ``crossings="allow"`` and
says whether, and after how long, the crossing heals by itself.
"""
from __future__ import annotations

import argparse
import sys

import numpy as np


def _intersect(p, q, r, s) -> bool:
    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    return (cross(p, q, r) * cross(p, q, s) < 0) and (cross(r, s, p) * cross(r, s, q) < 0)


def describe(sim, cell) -> str:
    """The pairs of edges of ``cell`` that cross: their positions along the boundary (gap: how
    many edges apart), their lengths and those of the edges between them. Gap 2 with a short
    edge between is a junction folded over its neighbour; a larger gap, a vertex that passed
    through an edge of its own cell."""
    from vertex_env.plotting import cell_polygons

    verts, sides, _ = cell_polygons(sim)
    n = int(sides[cell])
    poly = verts[cell, :n]
    length = np.hypot(*(np.roll(poly, -1, axis=0) - poly).T)
    found = []
    for i in range(n):
        for j in range(i + 2, n):
            if (i == 0 and j == n - 1) or not _intersect(poly[i], poly[(i + 1) % n], poly[j],
                                                         poly[(j + 1) % n]):
                continue
            gap = min(j - i, n - (j - i))
            between = (range(i + 1, j) if j - i <= n - (j - i)
                       else [k % n for k in range(j + 1, i + n)])
            found.append(f"{n}-sided, edges {i} and {j} cross (gap {gap}; lengths "
                         f"{length[i]:.3f}, {length[j]:.3f}; between: "
                         f"{', '.join(f'{length[k]:.3f}' for k in between)})")
    return "; ".join(found) or "no crossing found by the script's own test"


def heal(start, scene, horizon) -> None:
    """Continue ``start`` under crossings='allow' for ``horizon`` time units, looking every
    unit: how many looks find a crossed cell, which cells, how long each crossed stretch."""
    from heal_policies import looks_crossed  # beside this script

    looks = [c.tolist() for c in looks_crossed(start, "allow", int(horizon))]
    bad = np.array([bool(x) for x in looks])
    t = start.t + np.arange(1, len(looks) + 1)
    stretches = [len(g) for g in "".join("x" if b else " " for b in bad).split()]
    cells = sorted({c for x in looks for c in x})
    print(f"  allow, looked every unit to t = {t[-1]:.0f}: crossed at {int(bad.sum())} of "
          f"{len(bad)} looks" + (f" (t = {t[bad][0]:.0f} to {t[bad][-1]:.0f}; cells {cells}; "
                                 f"crossed stretches {stretches} time units)" if bad.any() else
                                 ""), flush=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("file")
    ap.add_argument("run")
    ap.add_argument("--before", type=float, default=20.0)
    ap.add_argument("--after", type=float, default=20.0)
    ap.add_argument("--dts", default="0.01,0.001")
    ap.add_argument("--integrators", default="euler")
    ap.add_argument("--policies", default=None, help="crossing policies (default: the run's)")
    ap.add_argument("--heal", type=float, default=0.0, metavar="T",
                    help="also continue T time units under crossings='allow', looking every "
                         "unit of time: does the crossing heal by itself?")
    a = ap.parse_args(argv)

    from vertex_env import Simulation
    from vertex_env.reproduce import analysis, store
    from vertex_env.simulation import NumericalInstabilityError

    runs = {r.name: r for r in store.read_runs(a.file)}
    if a.run not in runs:
        print(f"{a.file} has no finished run {a.run!r}")
        return 1
    stops = analysis.stop_times([runs[a.run]])
    if not stops:
        print(f"{a.run} did not stop on an instability")
        return 1
    t_stop = stops[0]
    scene = runs[a.run].spec.scene_obj  # the run's own scene, as the ensemble built it
    sim = Simulation(scene)
    sim.run(t_stop - a.before)
    print(f"{a.run}: stored stop at t = {t_stop:g}; replayed to t = {sim.t:.2f} "
          f"({sim.t1_count} T1s)", flush=True)
    start = sim.copy()
    policies = a.policies.split(",") if a.policies else [scene.crossings]
    for policy, integrator, dt in ((p, i, float(d)) for p in policies
                                   for i in a.integrators.split(",") for d in a.dts.split(",")):
        run = start.copy(scene.replace(dt=dt, integrator=integrator, crossings=policy))
        try:
            run.run(a.before + a.after)
            what = f"no stop to t = {run.t:.2f}"
        except NumericalInstabilityError as exc:
            what = (f"stopped at t = {exc.time:.2f}, cells {list(exc.cells)}: "
                    + "; ".join(describe(run, c) for c in exc.cells))
        print(f"  {policy} {integrator:6s} dt = {dt:g}: {what}", flush=True)
    if a.heal > 0:
        heal(start, scene, a.heal)
    return 0


if __name__ == "__main__":
    sys.exit(main())
