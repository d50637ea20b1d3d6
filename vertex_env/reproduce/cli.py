"""``vertex-env reproduce``: run the parts of a preset, then draw the figures and the claims.

    vertex-env reproduce --quick [--out runs/reproduce-quick]          # minutes on 2 cores
    vertex-env reproduce --paper --only profiles --workers 1 --out DIR  # one part, resumable
    vertex-env reproduce --paper --only dynamics --t-end 4e5 --out DIR  # extend stored runs
    vertex-env reproduce --paper --estimate --out DIR                   # cost, runs nothing
    vertex-env reproduce --figures-only --out DIR                       # redraw from the files
    vertex-env reproduce --paper --figures-only --complete-only --out DIR  # complete parts only
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from .spec import FIG2_SETS, PARTS, PRESETS, parse_sets, preset_sets


def add_arguments(p: argparse.ArgumentParser) -> None:
    which = p.add_mutually_exclusive_group()
    which.add_argument("--quick", dest="preset", action="store_const", const="quick",
                       help="the default: " + PRESETS["quick"]["note"])
    which.add_argument("--paper", dest="preset", action="store_const", const="paper",
                       help=PRESETS["paper"]["note"] + " (resumes by default)")
    which.add_argument("--tiny", dest="preset", action="store_const", const="tiny",
                       help=PRESETS["tiny"]["note"])
    p.add_argument("--out", help="folder for the HDF5 files, figures/ and claims.md "
                                 "(default runs/reproduce-<preset>)")
    p.add_argument("--only", default=",".join(PARTS),
                   help=f"comma-separated parts to run, in this order: {','.join(PARTS)} "
                        "(default all)")
    p.add_argument("--t-end", metavar="[PART=]T[,...]",
                   help="end time of the parts run (one T for all, or PART=T each); with "
                        "--resume a larger end time continues the stored runs")
    p.add_argument("--resume", action=argparse.BooleanOptionalAction, default=None,
                   help="skip runs already complete in the files, continue interrupted runs "
                        "from their checkpoints and shorter stored runs from their end states "
                        "(default: on for --paper, off otherwise)")
    p.add_argument("--estimate", action="store_true",
                   help="print the runs and estimated core-hours of every part still to do, "
                        "run nothing")
    p.add_argument("--sets", help="parameter sets of Figs. 1-3 as LABEL=p0:zeta,... "
                                  "(default A=3.2:-0.18,B=3.2:-0.1,C=3.5:-0.1; C's p0 is a "
                                  "guess); the first set gives Figs. 1b, 1c, 3")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run on the Dask cluster at ADDRESS (tcp://host:8786, or tls://host:8786 "
                        "with the --tls-* files) instead of a local cluster")
    p.add_argument("--tls-ca-file", metavar="PEM", help="CA certificate the scheduler's "
                                                        "certificate must be signed by")
    p.add_argument("--tls-cert", metavar="PEM", help="this client's certificate (signed by the "
                                                     "cluster's CA): it authenticates us")
    p.add_argument("--tls-key", metavar="PEM", help="this client's private key")
    p.add_argument("--workers", type=int, help="local cluster: worker processes (default: cores)")
    p.add_argument("--figures-only", action="store_true",
                   help="run nothing; draw the figures and claims from the stored files")
    p.add_argument("--complete-only", action="store_true",
                   help="draw figures and claims only from the parts of --only whose every run "
                        "is stored to its end time (a part half done would give rows measured "
                        "on a fraction of its runs)")
    p.add_argument("--no-figures", action="store_true", help="run only, draw nothing")
    p.add_argument("--checkpoint-every", type=float, default=600.0, metavar="SECONDS",
                   help="wall seconds between checkpoints of a long run (default 600)")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")


def parse_t_end(text: str | None, parts) -> dict:
    """``"4e5"`` -> {part: 4e5 for every part}; ``"dynamics=4e5,setc=4e4"`` -> those."""
    if not text:
        return {}
    out = {}
    for item in (s.strip() for s in text.split(",") if s.strip()):
        part, _, value = item.rpartition("=")
        try:
            t = float(value)
        except ValueError:
            raise ValueError(f"--t-end: {item!r} must read T or PART=T") from None
        if not t > 0:
            raise ValueError(f"--t-end: {item!r}: the end time must be > 0")
        if part and part not in PARTS:
            raise ValueError(f"--t-end: unknown part {part!r}; known are {PARTS}")
        for name in ([part] if part else parts):
            out[name] = t
    return out


def files_for(out: Path) -> dict:
    return {n: out / f"{n}.h5" for n in PARTS}


def _security(args):
    given = [args.tls_ca_file, args.tls_cert, args.tls_key]
    if not any(given):
        return None
    if not all(given):
        raise ValueError("--tls-ca-file, --tls-cert and --tls-key go together")
    for path in given:
        if not Path(path).exists():
            raise ValueError(f"TLS file {path} does not exist")
    from distributed.security import Security

    return Security(tls_ca_file=args.tls_ca_file, tls_client_cert=args.tls_cert,
                    tls_client_key=args.tls_key, require_encryption=True)


def estimate(run_sets, files) -> list:
    """[(part, runs to do, runs stored, core-hours to do)] for the given run sets."""
    from .store import plan

    rows = []
    for rs in run_sets:
        todo_plan = plan(files[rs.name], rs.runs) if files[rs.name].exists() else {
            r.name: ("new", "") for r in rs.runs}
        done_steps = {}
        for name, (what, detail) in todo_plan.items():
            if what == "extend":
                done_steps[name] = int(Path(detail).stem.rpartition("@")[2])
        todo = [r for r in rs.runs if todo_plan[r.name][0] != "done"]
        hours = sum(r.core_seconds(done_steps.get(r.name, 0)) for r in todo) / 3600.0
        rows.append((rs.name, len(todo), len(rs.runs) - len(todo), hours))
    return rows


def drawable(files, run_sets, complete_only) -> dict:
    """``{part: path}`` of the stored files the figures and claims are drawn from: every file
    present, or with ``complete_only`` those of the run sets with no run left to do."""
    present = {k: str(v) for k, v in files.items() if v.exists()}
    if not complete_only:
        return present
    done = {part for part, todo, _, _ in estimate(run_sets, files) if todo == 0}
    left = sorted(set(present) - done)
    if left:
        print(f"  --complete-only: leaving out {', '.join(left)} (runs still to do, or not "
              f"in --only)", file=sys.stderr)
    return {k: v for k, v in present.items() if k in done}


def _by_reason(why: dict) -> dict:
    """{reason: "X_s0" or "30 runs (A_s0 ... C_s9)"} from {run: reason}: a part whose stored
    runs are all of an older spec says so once."""
    names = {}
    for name, reason in why.items():
        names.setdefault(reason, []).append(name)
    return {reason: ", ".join(ns) if len(ns) <= 3 else f"{len(ns)} runs ({ns[0]} ... {ns[-1]})"
            for reason, ns in names.items()}


def run(args) -> int:
    preset = args.preset or "quick"
    out = Path(args.out or f"runs/reproduce-{preset}")
    only = tuple(s.strip() for s in args.only.split(",") if s.strip())
    bad = [s for s in only if s not in PARTS]
    if bad:
        print(f"vertex-env reproduce: --only: unknown parts {bad}; known are {PARTS}",
              file=sys.stderr)
        return 2
    try:
        sets = parse_sets(args.sets) if args.sets else list(FIG2_SETS)
        t_end = parse_t_end(args.t_end, only)
        security = _security(args)
        run_sets = preset_sets(preset, sets, only, t_end)
    except ValueError as exc:
        print(f"vertex-env reproduce: {exc}", file=sys.stderr)
        return 2
    resume = PRESETS[preset]["resume_default"] if args.resume is None else args.resume
    files = files_for(out)
    if args.estimate:
        try:
            rows = estimate(run_sets, files if resume else {k: Path("/nonexistent") for k in files})
        except ValueError as exc:  # a file of another format
            print(f"vertex-env reproduce: {exc}", file=sys.stderr)
            return 2
        for part, todo, stored, hours in rows:
            print(f"{part:10s} {todo:4d} runs to do ({stored} stored), "
                  f"{hours:.4g} core-hours (bench rate x recording overhead)")
        print(f"{'total':10s} {sum(r[1] for r in rows):4d} runs, "
              f"{sum(r[3] for r in rows):.4g} core-hours")
        return 0
    out.mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()
    report = dict(preset=preset, out=str(out), resume=resume, parts={})
    code = 0
    if not args.figures_only and run_sets:
        from .ensemble import ensemble_client, run_ensemble, warm_up
        from .store import StoreError

        n_runs = sum(len(rs.runs) for rs in run_sets)
        print(f"vertex-env reproduce --{preset}: {', '.join(rs.name for rs in run_sets)}; "
              f"{n_runs} runs -> {out}/ (resume {'on' if resume else 'off'})",
              file=sys.stderr, flush=True)
        if not args.scheduler:
            t0 = time.perf_counter()
            warm_up()  # compile once here, so the workers load numba's cache
            print(f"  kernels ready in {time.perf_counter() - t0:.1f} s", file=sys.stderr,
                  flush=True)
        with ensemble_client(args.scheduler, args.workers, security=security) as client:
            workers = len(client.scheduler_info().get("workers", {}))
            print(f"  dask: {client.scheduler.address if client.scheduler else args.scheduler}, "
                  f"{workers} workers", file=sys.stderr, flush=True)
            for rs in run_sets:
                t0 = time.perf_counter()
                print(f"  {rs.name}: {rs.description}", file=sys.stderr, flush=True)
                try:
                    summary = run_ensemble(rs, files[rs.name], client, resume=resume,
                                           progress=not args.no_progress,
                                           checkpoint_every=args.checkpoint_every)
                except StoreError as exc:  # a file of another format: leave it, say so
                    print(f"  {rs.name}: {exc}", file=sys.stderr, flush=True)
                    code = 1
                    continue
                summary["wall_s"] = round(time.perf_counter() - t0, 1)
                report["parts"][rs.name] = summary
                print(f"  {rs.name}: ran {len(summary['ran'])} ({len(summary['extended'])} "
                      f"extended), skipped {len(summary['skipped'])} already complete, "
                      f"{len(summary['failed'])} stopped on an instability, "
                      f"{len(summary['errors'])} errors ({summary['wall_s']} s) -> "
                      f"{files[rs.name]}", file=sys.stderr, flush=True)
                for why, names in _by_reason(summary["redone"]).items():
                    print(f"    {names}: {why}", file=sys.stderr)
                for name, msg in summary["errors"].items():
                    print(f"    error in {name}: {msg}", file=sys.stderr)
                    code = 1
                if not args.no_figures and files[rs.name].exists():  # this part's figures now
                    from .figures import make_all

                    present = drawable(files, run_sets, args.complete_only)
                    try:
                        drawn = make_all(present, out / "figures", parts=(rs.name,),
                                         labels=[s[0] for s in sets] if args.sets else None)
                    except Exception as exc:  # a figure must not stop the parts still to run
                        print(f"  {rs.name}: figures failed ({type(exc).__name__}: {exc}); "
                              "redraw with --figures-only", file=sys.stderr, flush=True)
                        code = 1
                    else:
                        print(f"  {rs.name}: figures {', '.join(sorted(drawn))} -> "
                              f"{out / 'figures'}", file=sys.stderr, flush=True)
    report["runs_wall_s"] = round(time.perf_counter() - t_start, 1)
    if not args.no_figures:
        from .claims import write_claims
        from .figures import make_all

        present = drawable(files, run_sets, args.complete_only)
        t0 = time.perf_counter()
        # the labels stored in the file, unless --sets names some
        made = make_all(present, out / "figures",
                        labels=[s[0] for s in sets] if args.sets else None)
        claims = write_claims(present, out / "claims.md") if present else None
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
