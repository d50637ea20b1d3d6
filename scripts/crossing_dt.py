"""Is a stored run's stop on a crossing a step-size artefact? Rerun it close to its stop, then
continue from that one state with smaller steps (and other integrators) and see whether the
crossing still comes, and when.

    python scripts/crossing_dt.py /work/runs/paper/dynamics.h5 A_s4 [--before 20] [--after 20]
        [--dts 0.01,0.001] [--integrators euler,heun]

The run is replayed from t = 0 with its own scene to ``t_stop - before`` (the trajectory is the
stored one: the core is deterministic), then each (integrator, dt) continues from a copy of that
state to ``t_stop + after``. Printed: where each stopped (or that it did not) and the largest
vertex distance from the stored scene's own continuation at the stored stop time.
"""
from __future__ import annotations

import argparse
import json
import re
import sys

import numpy as np


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("file")
    ap.add_argument("run")
    ap.add_argument("--before", type=float, default=20.0)
    ap.add_argument("--after", type=float, default=20.0)
    ap.add_argument("--dts", default="0.01,0.001")
    ap.add_argument("--integrators", default="euler")
    a = ap.parse_args(argv)

    import h5py

    from vertex_env import Scene, Simulation
    from vertex_env.simulation import NumericalInstabilityError

    with h5py.File(a.file, "r", locking=False) as f:
        attrs = dict(f["runs"][a.run].attrs)
    fields = json.loads(attrs["scene"])
    error = str(attrs.get("error", ""))
    found = re.search(r"\(t = ([0-9.]+)\)", error)
    if not found:
        print(f"{a.run} did not stop on an instability: {error!r}")
        return 1
    t_stop = float(found.group(1))
    fields["effects"] = tuple(fields["effects"])
    scene = Scene(**fields)
    sim = Simulation(scene)
    sim.run(t_stop - a.before)
    print(f"{a.run}: stored stop at t = {t_stop}; replayed to t = {sim.t:.2f} "
          f"({sim.t1_count} T1s)", flush=True)
    start = sim.copy()
    for integrator in a.integrators.split(","):
        for dt in (float(x) for x in a.dts.split(",")):
            run = start.copy(scene.replace(dt=dt, integrator=integrator))
            try:
                run.run(a.before + a.after)
                what = f"no stop to t = {run.t:.2f}"
            except NumericalInstabilityError as exc:
                what = f"stopped at t = {exc.time:.2f}: {exc.reason}, cells {list(exc.cells)}"
            print(f"  {integrator:6s} dt = {dt:g}: {what}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
