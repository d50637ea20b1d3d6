"""One run of the paper's length (t = 4e5 at 32x32 by default), resumable, reporting invariants.

    python scripts/long_run.py --t 400000 --out runs/long      # about 1.2 h on one core (4e7 steps)
    python scripts/long_run.py --t 400000 --out runs/long      # again after a kill: resumes
    python scripts/long_run.py --t 800000 --out runs/long      # a larger --t continues it

Every chunk it checkpoints (runs/long/checkpoint.npz) and appends a row to runs/long/log.csv:
time, total-area error (relative), smallest area, largest side count, energies, S, the global
orders |<kappa e^2ipsi>| and |<e^2ipsi>|, <q>, T1 count and the fraction undone within 0.1,
largest |tension|. The drift of the area error and the energies is what to look at. The paper's
ensembles (Fig. 2: 3 sets x 10 runs) are ``vertex-env reproduce --paper --only dynamics``.
"""
import argparse
import csv
from pathlib import Path

import vertex_env as ve
from vertex_env.longrun import chunk_report, run_resumable


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--t", type=float, default=4e5)
    parser.add_argument("--every", type=float, default=1000.0, help="checkpoint interval")
    parser.add_argument("--nx", type=int, default=32)
    parser.add_argument("--ny", type=int, default=32)
    parser.add_argument("--p0", type=float, default=3.2)
    parser.add_argument("--zeta", type=float, default=-0.18)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default="runs/long")
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    scene = ve.Scene(nx=args.nx, ny=args.ny, p0=args.p0, zeta=args.zeta, seed=args.seed)
    log = out / "log.csv"

    def on_chunk(sim):
        row = chunk_report(sim)
        new = not log.exists()
        with open(log, "a", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=list(row))
            if new:
                writer.writeheader()
            writer.writerow(row)
            f.flush()
        print(", ".join(f"{k}={v:.6g}" if isinstance(v, float) else f"{k}={v}" for k, v in row.items()),
              flush=True)

    run_resumable(scene, args.t, out / "checkpoint.npz", every=args.every, on_chunk=on_chunk,
                  progress=True)


if __name__ == "__main__":
    main()
