"""Measure the extensile limit of the shape-tension coupling: the largest zeta > 0 at which at
least 9 of 10 seeds reach t = 1000 with no crossing, for each (k_p, p0), against the linear
estimate 4 k_p (p_hex - p0).

    python scripts/extensile_limit.py --out DIR [--workers 2]   # runs (resumable), then:
    python scripts/extensile_limit.py --out DIR --figure docs/figures/extensile_limit.png

Each (k_p, p0, zeta) level runs seeds 0-9 at 16x16 (and 32x32 for the largest k_p), dt = 0.01,
under the default crossing repair, and stops early once two seeds have failed (then fewer than
9 of 10 can pass). Levels are multiples of the linear estimate. Every run is one JSON line of
``DIR/runs.jsonl``; ``DIR/limits.csv`` is the table the docs show.
"""
from __future__ import annotations

import argparse
import csv
import json
import math
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

P_HEX = math.sqrt(8.0 * math.sqrt(3.0))  # shape index of the regular hexagon, 3.7224
K_P = (0.02, 0.05, 0.1, 0.2)
P0 = (3.2, 3.6)
FACTORS = (0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 4.0)
SEEDS = range(10)
T_END = 1000.0


def estimate(k_p, p0):
    return 4.0 * k_p * (P_HEX - p0)


def one_run(nx, k_p, p0, zeta, seed):
    import warnings

    from vertex_env import ExtensileWarning, NumericalInstabilityError, Scene, Simulation
    from vertex_env.mesh import TopologyError

    with warnings.catch_warnings():  # beyond the limit on purpose: this measures it
        warnings.simplefilter("ignore", ExtensileWarning)
        scene = Scene(nx=nx, ny=nx, k_p=k_p, p0=p0, zeta=zeta, seed=seed)
    sim = Simulation(scene)
    reason = "ok"
    try:
        sim.run(T_END)
        sim.check()
    except (NumericalInstabilityError, TopologyError) as err:  # check() raises the latter
        reason = getattr(err, "reason", str(err))
    return dict(nx=nx, k_p=k_p, p0=p0, zeta=zeta, seed=seed, reached=round(sim.t, 3),
                ok=reason == "ok", reason=reason[:120], repairs=sim.repair_count)


def level_runs(pool, path, done, nx, k_p, p0, zeta):
    """Seeds of one level in pairs, until two have failed; returns (passed, ran)."""
    rows = [d for d in done if (d["nx"], d["k_p"], d["p0"], d["zeta"]) == (nx, k_p, p0, zeta)]
    seen = {d["seed"] for d in rows}
    for chunk in ([s for s in SEEDS if s not in seen][i:i + 2] for i in range(0, len(SEEDS), 2)):
        if sum(not d["ok"] for d in rows) >= 2 or not chunk:
            break
        jobs = [(nx, k_p, p0, zeta, s) for s in chunk]
        rows_new = pool.map(one_run, *zip(*jobs)) if pool is not None else \
            [one_run(*job) for job in jobs]
        for row in rows_new:
            rows.append(row)
            with path.open("a") as fh:
                fh.write(json.dumps(row) + "\n")
    passed = sum(d["ok"] for d in rows)
    return passed, len(rows)


def measure(out, workers, sizes=(16, 32)):
    path = Path(out) / "runs.jsonl"
    path.parent.mkdir(parents=True, exist_ok=True)
    done = [json.loads(x) for x in path.read_text().splitlines()] if path.exists() else []
    table = []
    pool = ProcessPoolExecutor(workers) if workers > 1 else None  # 1: in this process
    try:
        for nx, kps in [(n, K_P if n == 16 else K_P[-1:]) for n in sizes]:
            for k_p in kps:
                for p0 in P0:
                    best, censored = 0.0, False
                    for f in FACTORS:
                        zeta = round(f * estimate(k_p, p0), 6)
                        passed, ran = level_runs(pool, path, done, nx, k_p, p0, zeta)
                        print(f"nx {nx} k_p {k_p} p0 {p0} zeta {zeta:.4f}: {passed}/{ran}",
                              flush=True)
                        if passed >= len(SEEDS) - 1:  # 9 of 10
                            best, censored = zeta, f == FACTORS[-1]
                        else:
                            break
                    # censored: even the largest level passed, so the limit lies above it
                    table.append(dict(nx=nx, k_p=k_p, p0=p0, estimate=round(estimate(k_p, p0), 6),
                                      zeta_max=best, censored=censored))
    finally:
        if pool is not None:
            pool.shutdown()
    with (Path(out) / "limits.csv").open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(table[0]))
        w.writeheader()
        w.writerows(table)
    return table


def figure(out, dest):
    import matplotlib
    import matplotlib.ticker

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = list(csv.DictReader((Path(out) / "limits.csv").open()))
    fig, ax = plt.subplots(figsize=(5, 3.6))
    for p0, colour in zip(P0, ("tab:blue", "tab:red")):
        sel = [r for r in rows if float(r["p0"]) == p0 and r["nx"] == "16"]
        k = [float(r["k_p"]) for r in sel]
        ax.plot(k, [float(r["zeta_max"]) for r in sel], "o-", color=colour,
                label=f"measured, p0 = {p0} (16x16; ^: at least)")
        up = [r for r in sel if r.get("censored") == "True"]
        ax.plot([float(r["k_p"]) for r in up], [float(r["zeta_max"]) for r in up], "^",
                color=colour, ms=9)
        ax.plot(k, [estimate(x, p0) for x in k], "--", color=colour,
                label=f"4 k_p (p_hex - p0), p0 = {p0}")
        big = [r for r in rows if float(r["p0"]) == p0 and r["nx"] == "32"]
        ax.plot([float(r["k_p"]) for r in big], [float(r["zeta_max"]) for r in big], "s",
                color=colour, mfc="none", label=f"measured, p0 = {p0} (32x32)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xticks(K_P, [f"{k:g}" for k in K_P])
    ax.xaxis.set_minor_locator(matplotlib.ticker.NullLocator())
    ax.set_xlabel("k_p")
    ax.set_ylabel("largest zeta > 0 (9 of 10 to t = 1000)")
    ax.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(dest, dpi=130)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--figure")
    ap.add_argument("--only-16", action="store_true", help="skip the 32x32 levels")
    args = ap.parse_args(argv)
    if args.figure:
        figure(args.out, args.figure)
        return
    for row in measure(args.out, args.workers, sizes=(16,) if args.only_16 else (16, 32)):
        print(row)


if __name__ == "__main__":
    main()
