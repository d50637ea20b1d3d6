"""``vertex-env reproduce``: run the ensembles of a preset, then draw the figures and the claims.

    vertex-env reproduce --quick [--out runs/reproduce-quick]     # < 10 min on 2 cores
    vertex-env reproduce --paper --scheduler tcp://host:8786       # days of CPU, resumable
    vertex-env reproduce --figures-only --out DIR                  # redraw from stored data
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from .spec import FIG2_SETS, PRESETS, parse_sets, preset_sets

PARTS = ("dynamics", "profiles", "phase")


def add_arguments(p: argparse.ArgumentParser) -> None:
    which = p.add_mutually_exclusive_group()
    which.add_argument("--quick", dest="preset", action="store_const", const="quick",
                       help="the default: " + PRESETS["quick"].note)
    which.add_argument("--paper", dest="preset", action="store_const", const="paper",
                       help=PRESETS["paper"].note + " (resumes by default)")
    which.add_argument("--tiny", dest="preset", action="store_const", const="tiny",
                       help=PRESETS["tiny"].note)
    p.add_argument("--out", help="folder for the HDF5 files, figures/ and claims.md "
                                 "(default runs/reproduce-<preset>)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run on the Dask cluster at ADDRESS (e.g. tcp://host:8786) instead of a "
                        "local cluster")
    p.add_argument("--workers", type=int, help="local cluster: worker processes (default: cores)")
    p.add_argument("--resume", action=argparse.BooleanOptionalAction, default=None,
                   help="skip runs already complete in the files and continue interrupted runs "
                        "from their checkpoints (default: on for --paper, off otherwise)")
    p.add_argument("--sets", help="parameter sets of Figs. 1-3 as LABEL=p0:zeta,... "
                                  "(default A=3.2:-0.18,B=3.2:-0.1,C=3.5:-0.1); the first set "
                                  "gives Figs. 1b, 1c, 3 (and 4, 5b with --quick)")
    p.add_argument("--only", default=",".join(PARTS),
                   help="comma-separated parts to run: dynamics,profiles,phase (default all)")
    p.add_argument("--figures-only", action="store_true",
                   help="run nothing; draw the figures and claims from the stored files")
    p.add_argument("--no-figures", action="store_true", help="run only, draw nothing")
    p.add_argument("--checkpoint-every", type=float, default=600.0, metavar="SECONDS",
                   help="wall seconds between checkpoints of a long run (default 600)")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")


def files_for(out: Path, preset: str) -> dict:
    names = ["dynamics", "phase"] + ([] if PRESETS[preset].prof_from_dynamics else ["profiles"])
    return {n: out / f"{n}.h5" for n in names}


def run(args) -> int:
    from .ensemble import ensemble_client, run_ensemble, warm_up

    preset = args.preset or "quick"
    out = Path(args.out or f"runs/reproduce-{preset}")
    out.mkdir(parents=True, exist_ok=True)
    try:
        sets = parse_sets(args.sets) if args.sets else list(FIG2_SETS)
    except ValueError as exc:
        print(f"vertex-env reproduce: {exc}", file=sys.stderr)
        return 2
    only = tuple(s.strip() for s in args.only.split(",") if s.strip())
    bad = [s for s in only if s not in PARTS]
    if bad:
        print(f"vertex-env reproduce: --only: unknown parts {bad}; known are {PARTS}",
              file=sys.stderr)
        return 2
    resume = PRESETS[preset].resume_default if args.resume is None else args.resume
    files = files_for(out, preset)
    run_sets = preset_sets(preset, sets, only)
    t_start = time.perf_counter()
    report = dict(preset=preset, out=str(out), resume=resume, parts={})
    code = 0
    if not args.figures_only and run_sets:
        n_runs = sum(len(rs.runs) for rs in run_sets)
        print(f"vertex-env reproduce --{preset}: {PRESETS[preset].note}; {n_runs} runs in "
              f"{len(run_sets)} run sets -> {out}/ (resume {'on' if resume else 'off'})",
              file=sys.stderr, flush=True)
        if not args.scheduler:
            t0 = time.perf_counter()
            warm_up()  # compile once here, so the workers load numba's cache
            print(f"  kernels ready in {time.perf_counter() - t0:.1f} s", file=sys.stderr,
                  flush=True)
        with ensemble_client(args.scheduler, args.workers) as client:
            workers = len(client.scheduler_info().get("workers", {}))
            print(f"  dask: {client.scheduler.address if client.scheduler else args.scheduler}, "
                  f"{workers} workers", file=sys.stderr, flush=True)
            for rs in run_sets:
                t0 = time.perf_counter()
                summary = run_ensemble(rs, files[rs.name], client, resume=resume,
                                       progress=not args.no_progress,
                                       checkpoint_every=args.checkpoint_every)
                summary["wall_s"] = round(time.perf_counter() - t0, 1)
                report["parts"][rs.name] = summary
                print(f"  {rs.name}: ran {len(summary['ran'])}, skipped "
                      f"{len(summary['skipped'])} already complete, "
                      f"{len(summary['failed'])} stopped on an instability, "
                      f"{len(summary['errors'])} errors ({summary['wall_s']} s) -> "
                      f"{files[rs.name]}", file=sys.stderr, flush=True)
                for name, msg in summary["errors"].items():
                    print(f"    error in {name}: {msg}", file=sys.stderr)
                    code = 1
    report["runs_wall_s"] = round(time.perf_counter() - t_start, 1)
    if not args.no_figures:
        from .claims import write_claims
        from .figures import make_all

        present = {k: str(v) for k, v in files.items() if v.exists()}
        t0 = time.perf_counter()
        # the labels stored in the file, unless --sets names some
        made = make_all(present, out / "figures",
                        labels=[s[0] for s in sets] if args.sets else None)
        claims = write_claims(present, out / "claims.md") if present.get("dynamics") else None
        report["figures"] = {k: str(v) for k, v in made.items()}
        report["claims"] = None if claims is None else str(claims)
        report["figures_wall_s"] = round(time.perf_counter() - t0, 1)
        print(f"  figures: {', '.join(sorted(made))} -> {out / 'figures'} "
              f"({report['figures_wall_s']} s)", file=sys.stderr)
        if claims:
            print(f"  claims table -> {claims}", file=sys.stderr)
    report["total_wall_s"] = round(time.perf_counter() - t_start, 1)
    (out / "report.json").write_text(json.dumps(report, indent=2) + "\n")
    print(f"vertex-env reproduce: done in {report['total_wall_s']} s", file=sys.stderr)
    return code
