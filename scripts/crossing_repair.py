"""Measure the crossing repair (``Scene.crossings="repair"``): which runs reach their end with a
tiling, how many repairs and T1s they make, and whether the observables differ from ``"allow"``.

    python scripts/crossing_repair.py JOB --out DIR [--workers N] [--seeds A-B]

Jobs (each a list of independent runs; every run appends one JSON line to ``DIR/JOB.jsonl`` when
it ends, and a long run checkpoints under ``DIR/checkpoints``, so the same command resumes):

- ``setA``: the paper's set A (p0 3.2, zeta -0.18) at 32x32, dt 0.01, to t = 4e4, seeds 0-9;
- ``welch``: the same scene to t = 1e4 under "repair" and "allow", seeds 0-19, observables
  recorded at t = 1e3 and 1e4 (for the Welch comparison, ``--report``);
- ``welch1k``: the same, to t = 1e3 only;
- ``p64``: the paper scene at 64x64 to t = 1000, seeds 0-19;
- ``z36``: 24x24, dt 0.01, a warm-up of 300 at zeta -0.18, then uniform zeta -0.36 for 1000
  more time units, seeds 0-9.

``--report`` prints the summary of every job found in DIR.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

PAPER = dict(p0=3.2, zeta=-0.18)
JOBS = {
    "setA": dict(nx=32, dt=0.01, records=(1e3, 1e4, 2e4, 3e4, 4e4), seeds=range(10),
                 policies=("repair",)),
    "welch": dict(nx=32, dt=0.01, records=(1e3, 1e4), seeds=range(20),
                  policies=("repair", "allow")),
    "welch1k": dict(nx=32, dt=0.01, records=(1e3,), seeds=range(20),
                    policies=("repair", "allow")),
    "p64": dict(nx=64, dt=0.01, records=(1e3,), seeds=range(20), policies=("repair",)),
    "z36": dict(nx=24, dt=0.01, records=(1e3,), seeds=range(10), policies=("repair",),
                warmup=300.0, zeta_after=-0.36),
}


def observe(sim, t1_before, t_before):
    from vertex_env.observables import defects, elongation, mean_shape_index, nematic_order

    plus = sum(1 for d in defects(sim) if d.charge == 1.0)
    t1 = sim.t1_count
    return dict(t=round(sim.t, 6), S=nematic_order(sim), q=mean_shape_index(sim),
                kappa=float(np.mean(elongation(sim))), n_plus1=plus, t1_count=t1,
                t1_rate=(t1 - t1_before) / max(sim.t - t_before, 1e-12),
                repairs=sim.repair_count, contacts=sim.contact_count)


def one_run(job, policy, seed, out):
    from vertex_env import NumericalInstabilityError, Scene, Simulation
    from vertex_env.mesh import TopologyError

    spec = JOBS[job]
    ckpt = Path(out) / "checkpoints" / f"{job}_{policy}_s{seed}.npz"
    meta_path = ckpt.with_suffix(".json")
    scene = Scene(nx=spec["nx"], ny=spec["nx"], dt=spec["dt"], seed=seed, crossings=policy,
                  **PAPER)
    start = time.process_time()
    records, offset = [], 0.0
    if ckpt.exists() and meta_path.exists():
        sim = Simulation.load(ckpt)
        meta = json.loads(meta_path.read_text())
        records, offset, spent = meta["records"], meta["offset"], meta["cpu"]
        start -= spent
    else:
        sim = Simulation(scene)
        if "warmup" in spec:
            sim.run(spec["warmup"])
            sim.set_zeta(spec["zeta_after"])
            offset = sim.t
    reason = "ok"
    t1_before, t_before = (records[-1]["t1_count"], records[-1]["t"] + offset) if records \
        else (sim.t1_count, sim.t)
    for t_rec in spec["records"]:
        if records and records[-1]["t"] >= t_rec - 1e-6:
            continue
        try:
            sim.run(t_rec + offset - sim.t)
            sim.check()
        except (NumericalInstabilityError, TopologyError) as err:  # check() raises the latter
            reason = str(err).splitlines()[0][:200]
            break
        rec = observe(sim, t1_before, t_before)
        rec["t"] = round(rec["t"] - offset, 6)
        records.append(rec)
        t1_before, t_before = rec["t1_count"], sim.t
        ckpt.parent.mkdir(parents=True, exist_ok=True)
        sim.save(ckpt)
        meta_path.write_text(json.dumps(dict(records=records, offset=offset,
                                             cpu=time.process_time() - start)))
    from vertex_env.observables.flicker import undone_fraction

    t1_log = sim.t1_events
    return dict(job=job, policy=policy, seed=seed, reached=round(sim.t - offset, 4),
                undone_01=undone_fraction(t1_log, 0.1), undone_1=undone_fraction(t1_log, 1.0),
                reason=reason, t1=sim.t1_count, repairs=sim.repair_count,
                contacts=sim.contact_count, records=records,
                cpu_s=round(time.process_time() - start, 1))


def report(out):
    from scipy import stats

    for path in sorted(Path(out).glob("*.jsonl")):
        rows = [json.loads(x) for x in path.read_text().splitlines()]
        print(f"== {path.stem}: {len(rows)} runs")
        for pol in sorted({r["policy"] for r in rows}):
            rs = [r for r in rows if r["policy"] == pol]
            ok = [r for r in rs if r["reason"] == "ok"]
            t1 = sum(r["t1"] for r in rs)
            rep = sum(r["repairs"] for r in rs)
            con = sum(r.get("contacts", 0) for r in rs)
            cpu = sum(r["cpu_s"] for r in rs) / 3600
            print(f"  {pol}: {len(ok)}/{len(rs)} reached the end; T1s {t1}, repairs {rep} "
                  f"({rep / max(t1, 1):.2e} of T1s), contacts {con}; {cpu:.2f} core-hours")
            flick = [r["undone_01"] for r in rs if "undone_01" in r]
            if flick:
                print(f"  {pol}: T1s undone within 0.1: {np.mean(flick):.1%} "
                      f"({min(flick):.1%}-{max(flick):.1%} over runs); within 1: "
                      f"{np.mean([r['undone_1'] for r in rs]):.1%}")
            for r in rs:
                if r["reason"] != "ok":
                    print(f"    seed {r['seed']} stopped at t = {r['reached']}: {r['reason']}")
        pols = sorted({r["policy"] for r in rows})
        if len(pols) == 2 and path.stem in JOBS:
            for t_rec in JOBS[path.stem]["records"]:
                for key in ("S", "q", "kappa", "n_plus1", "t1_rate"):
                    vals = []
                    for pol in pols:
                        vals.append([rec[key] for r in rows if r["policy"] == pol
                                     for rec in r["records"] if abs(rec["t"] - t_rec) < 1e-6])
                    a, b = (np.asarray(v, float) for v in vals)
                    if len(a) < 2 or len(b) < 2:
                        continue
                    res = stats.ttest_ind(a, b, equal_var=False)
                    lo, hi = res.confidence_interval(0.95)
                    print(f"  t = {t_rec:g} {key}: {pols[0]} {a.mean():.4f} (n {len(a)}) - "
                          f"{pols[1]} {b.mean():.4f} (n {len(b)}) = {a.mean() - b.mean():+.4f} "
                          f"[{lo:+.4f}, {hi:+.4f}]")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("job", nargs="?", choices=sorted(JOBS))
    ap.add_argument("--out", required=True)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--seeds", help="A-B, a sub-range of the job's seeds")
    ap.add_argument("--report", action="store_true")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.report or args.job is None:
        report(out)
        return
    spec = JOBS[args.job]
    seeds = list(spec["seeds"])
    if args.seeds:
        lo, hi = map(int, args.seeds.split("-"))
        seeds = [s for s in seeds if lo <= s <= hi]
    from vertex_env.jobs import done_keys, run_rows

    path = out / f"{args.job}.jsonl"
    done = done_keys(path, lambda r: (r["policy"], r["seed"]))
    todo = [(args.job, p, s, str(out)) for s in seeds for p in spec["policies"]
            if (p, s) not in done]
    run_rows(one_run, todo, lambda row: path,
             ("policy", "seed", "reached", "reason", "repairs", "contacts", "cpu_s"), args.workers)

if __name__ == "__main__":
    main()
