"""Crossings and T1 flicker over a grid of scenes: the numbers behind the README's Guarantees.

For each (p0, zeta, seed) at 16x16 the run is looked at every unit of time up to T:
- ``crossed``: fraction of those snapshots with a cell that is not a simple polygon
  (``mesh.simplicity``); under the default policy a crossing stops the run, so this is 0 and
  ``stop_t`` says when it stopped (nan: it reached T);
- ``flicker``: fraction of T1s undone within 0.1 time units (``observables.undone_fraction``);
- ``t1_rate``: T1s per unit time.

    python scripts/crossings_table.py --out docs/guarantees [--policy raise|collapse|allow]
        [--t-end 50] [--seeds 3] [--l-new 0.001]

With ``--old-core DIR`` it runs the same grid on another checkout (the core before the fix),
whose runs never stop on a crossing.
"""
from __future__ import annotations

import argparse
import csv
import importlib.util
import math
import sys
import time
from pathlib import Path

GRID_P0 = (3.2, 3.6, 3.8)
GRID_ZETA = (-0.5, -0.3, -0.18, 0.3, 0.5)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--policy", default="raise")
    ap.add_argument("--t-end", type=float, default=50.0)
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--l-new", type=float, default=0.001)
    ap.add_argument("--old-core", help="a checkout of the core before the fix")
    args = ap.parse_args(argv)
    if args.old_core:
        sys.path.insert(0, args.old_core)
    import vertex_env as ve
    from vertex_env.observables import undone_fraction

    here = Path(__file__).resolve().parents[1] / "vertex_env" / "mesh" / "simplicity.py"
    spec = importlib.util.spec_from_file_location("simplicity_probe", here)
    simplicity = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(simplicity)
    label = "old core" if args.old_core else f"crossings={args.policy!r}"
    rows = []
    for p0 in GRID_P0:
        for zeta in GRID_ZETA:
            for seed in range(1, args.seeds + 1):
                kw = dict(nx=16, ny=16, p0=p0, zeta=zeta, seed=seed, l_new=args.l_new)
                if not args.old_core:
                    kw["crossings"] = args.policy
                sim = ve.Simulation(ve.Scene(**kw))
                looks = crossed = 0
                stop, reason = math.nan, ""
                t0 = time.process_time()
                while sim.t < args.t_end - 1e-9:
                    try:
                        sim.run(1.0)
                    except ve.NumericalInstabilityError as err:
                        stop, reason = sim.t, err.reason[:40]
                        break
                    looks += 1
                    crossed += len(simplicity.crossing_cells(sim.geometry())) > 0
                ev = sim.t1_events
                rows.append(dict(policy=label, p0=p0, zeta=zeta, seed=seed, l_new=args.l_new,
                                 t=round(sim.t, 4), stop_t=stop, stop_reason=reason,
                                 crossed=crossed / max(looks, 1), t1=len(ev),
                                 t1_rate=len(ev) / max(sim.t, 1e-9),
                                 flicker=undone_fraction(ev) if len(ev) else math.nan,
                                 cpu_s=round(time.process_time() - t0, 2)))
                print(rows[-1], flush=True)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    tag = "old" if args.old_core else f"{args.policy}_lnew{args.l_new:g}"
    with open(out / f"crossings_{tag}.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
