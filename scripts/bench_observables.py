"""Time per call of the observables at 32x32: ``python scripts/bench_observables.py [run_time]``.

Reports the best of several repeats of CPU time per call, on the initial lattice and after a run
in the paper's nematic regime (p0 = 3.2, zeta = -0.18).
"""
import sys
import time

import numpy as np

import vertex_env.observables as ob
from vertex_env import Scene, Simulation


def per_call(f, n=50, repeats=7):
    f()
    best = np.inf
    for _ in range(repeats):
        t0 = time.process_time()
        for _ in range(n):
            f()
        best = min(best, (time.process_time() - t0) / n)
    return best * 1e6


def main(run_time=200.0):
    sim = Simulation(Scene(nx=32, ny=32, p0=3.2, zeta=-0.18))
    for label in ("initial lattice", f"after t = {run_time:g}"):
        if label != "initial lattice":
            sim.run(run_time)
        rec = ob.MSDRecorder(sim)
        calls = {
            "sim.geometry() (core, inside every call)": sim.geometry,
            "nematic_order": lambda: ob.nematic_order(sim),
            "defect_table": lambda: ob.defect_table(sim),
            "defects": lambda: ob.defects(sim),
            "fine_charges": lambda: ob.fine_charges(sim),
            "mean_shape_index": lambda: ob.mean_shape_index(sim),
            "side_fractions": lambda: ob.side_fractions(sim),
            "MSDRecorder.record": lambda: rec.record(sim),
        }
        n_def = len(ob.defect_table(sim))
        print(f"32x32, {label}: {n_def} defects, S = {ob.nematic_order(sim):.3f}")
        for name, f in calls.items():
            print(f"  {name:45s} {per_call(f):8.1f} us")


if __name__ == "__main__":
    main(*(float(a) for a in sys.argv[1:]))
