"""``vertex-env accuracy``: the arguments and the command (``cli.py`` adds the subparser)."""
from __future__ import annotations

import sys

HELP = "accuracy against cost of the time schemes and steps (tables, Pareto plot, stable steps)"
DESCRIPTION = (
    "The accuracy-cost study: trajectory errors against a fine RK4 reference in a smooth and a "
    "paper-like window (with convergence orders), the paper's observables over an ensemble of "
    "seeds against a reference at dt = 0.001, and the largest stable step of each scheme; every "
    "row with its CPU cost per unit of simulated time. Writes CSV tables, results.md and "
    "figures to --out. Presets: quick (16x16, t = 200, 6 seeds; a few minutes), paper "
    "(32x32, t = 1000, 8 seeds; about an hour), tiny (seconds, a smoke test).")


def add_arguments(parser) -> None:
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--quick", dest="preset", action="store_const", const="quick",
                       help="preset quick (the default)")
    group.add_argument("--paper", dest="preset", action="store_const", const="paper",
                       help="preset paper: the issue's 32x32 tissue at t = 1000")
    group.add_argument("--preset", choices=("quick", "paper", "tiny"), help="preset by name")
    parser.add_argument("--out", help="output folder (default docs/accuracy for quick, "
                                      "docs/accuracy/paper for paper, runs/accuracy-tiny for tiny)")
    parser.add_argument("--parts", default="short,long,stability",
                        help="comma-separated parts to run (short, long, stability); the others "
                             "keep the CSV files already in --out (default all)")
    parser.add_argument("--jobs", type=int, default=1,
                        help="worker processes for the long-horizon ensembles (default 1)")
    parser.add_argument("--seeds", type=int, help="ensemble size (overrides the preset)")
    parser.add_argument("--settings", type=parse_settings,
                        help="long-horizon settings instead of the preset's, comma-separated "
                             "scheme:dt (adaptive:tolerance[:largest dt, default 0.1]), e.g. "
                             "euler:0.01,rk4:0.05,adaptive:1e-3")
    parser.add_argument("--report-only", action="store_true",
                        help="only rebuild results.md and the figures from the CSV files in --out")
    parser.add_argument("--no-plots", action="store_true", help="write no figures")
    parser.add_argument("--quiet", action="store_true", help="no progress lines")


def parse_settings(text):
    """``euler:0.01,rk4:0.05,adaptive:1e-3`` -> [Setting, ...]."""
    import argparse

    from .long import Setting

    out = []
    for item in (x.strip() for x in text.split(",") if x.strip()):
        parts = item.split(":")
        try:
            if parts[0] == "adaptive" and len(parts) in (2, 3):
                dt = float(parts[2]) if len(parts) == 3 else 0.1
                out.append(Setting("adaptive", dt, float(parts[1])))
            elif parts[0] in ("euler", "heun", "rk4") and len(parts) == 2:
                out.append(Setting(parts[0], float(parts[1])))
            else:
                raise ValueError(item)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"bad setting {item!r}: use scheme:dt or adaptive:tolerance[:dt]")
    if not out:
        raise argparse.ArgumentTypeError("give at least one setting")
    return out


DEFAULT_OUT = {"quick": "docs/accuracy", "paper": "docs/accuracy/paper",
               "tiny": "runs/accuracy-tiny"}


def cmd_accuracy(args) -> int:
    from . import PARTS, log_to_stderr, run_study, write_report

    preset = args.preset or "quick"
    out = args.out or DEFAULT_OUT[preset]
    parts = tuple(p.strip() for p in args.parts.split(",") if p.strip())
    unknown = [p for p in parts if p not in PARTS]
    if unknown:
        print(f"vertex-env accuracy: unknown parts {unknown}; known are {list(PARTS)}",
              file=sys.stderr)
        return 2
    if args.jobs < 1 or (args.seeds is not None and args.seeds < 2):
        print("vertex-env accuracy: --jobs must be >= 1 and --seeds >= 2", file=sys.stderr)
        return 2
    if args.report_only:
        path = write_report(out, plots=not args.no_plots)
    else:
        log = None if args.quiet else log_to_stderr
        path = run_study(preset, out, parts=parts, jobs=args.jobs, seeds=args.seeds,
                         settings=args.settings, plots=not args.no_plots, log=log)
    print(path.read_text())
    print(f"wrote {path.parent}/", file=sys.stderr)
    return 0
