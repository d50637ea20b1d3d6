"""What accuracy costs: the accuracy-cost study behind ``vertex-env accuracy``.

Three parts, each a plain function of its configuration:

* ``short``: trajectory error against a fine RK4 reference over a window without topology
  changes, per scheme and step, in a smooth window and in a paper-like one; convergence orders.
* ``long``: S, <q>, +1 defect count and T1 rate at a fixed time over an ensemble of seeds, with
  95% confidence intervals, against a reference ensemble at a small step.
* ``stability``: the largest stable step of each scheme and what happens beyond it.

Every row carries its cost in CPU seconds per unit of simulated time (median). ``run_study``
runs the parts of a preset (``PRESETS``: ``quick``, ``paper``, ``tiny``) and writes CSV tables,
a markdown report and figures into one folder.
"""
from __future__ import annotations

import json
import platform
import sys
import time
from pathlib import Path

from .common import fit_order, position_error, tension_error, warm_up
from .long import (
    MEMBER_COLUMNS,
    OBSERVABLES,
    SUMMARY_COLUMNS,
    Setting,
    recommend,
    run_ensembles,
    run_member,
    summarise,
)
from .short import (
    ORDER_COLUMNS,
    SHORT_COLUMNS,
    WINDOW_COLUMNS,
    Window,
    convergence_orders,
    paper_window,
    probe,
    run_window,
    short_horizon,
    smooth_window,
    stretched_tiling,
)
from .stability import LIMIT_COLUMNS, TRIAL_COLUMNS, largest_stable_step, stability_study, trial

PARTS = ("short", "long", "stability")
DTS = (0.1, 0.05, 0.02, 0.01, 0.005, 0.002)
LONG_SETTINGS = (
    [Setting("euler", dt) for dt in (0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2)]
    + [Setting("heun", dt) for dt in (0.01, 0.02, 0.05, 0.1)]
    + [Setting("rk4", dt) for dt in (0.02, 0.05, 0.1, 0.2)]
    + [Setting("adaptive", 0.1, tol) for tol in (1e-2, 1e-3, 1e-4)]
)

PRESETS = {
    # about 5 minutes of CPU on this machine
    "quick": dict(
        smooth=dict(n=12, duration=1.0),
        paper=dict(n=16, seeds=(0, 1, 2), t_start=50.0, duration=1.0),
        dts=DTS, reference_dt=dict(smooth=1e-4, paper=2.5e-5),
        tolerances=dict(smooth=(1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9),
                        paper=(1e-2, 1e-3, 1e-4, 1e-5, 1e-6)),
        long=dict(nx=16, ny=16, t=200.0, seeds=tuple(range(6))),
        long_reference=Setting("euler", 0.001), long_settings=LONG_SETTINGS,
        stability=dict(nx=16, ny=16, t=100.0, seeds=(0, 1, 2)),
        adaptive_tolerances=(1e-2, 1e-3),
    ),
    # the long horizon: 32 x 32 at t = 1000 (about 100 s per reference run)
    "paper": dict(
        smooth=dict(n=12, duration=1.0),
        paper=dict(n=16, seeds=(0, 1, 2), t_start=50.0, duration=1.0),
        dts=DTS, reference_dt=dict(smooth=1e-4, paper=2.5e-5),
        tolerances=dict(smooth=(1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9),
                        paper=(1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7)),
        long=dict(nx=32, ny=32, t=1000.0, seeds=tuple(range(8))),
        long_reference=Setting("euler", 0.001), long_settings=LONG_SETTINGS,
        stability=dict(nx=32, ny=32, t=100.0, seeds=(0, 1, 2)),
        adaptive_tolerances=(1e-2, 1e-3),
    ),
    # seconds: for tests and a smoke run
    "tiny": dict(
        smooth=dict(n=6, duration=0.5), paper=dict(n=8, seeds=(0,), t_start=5.0, duration=0.2,
                                                   max_tries=3),
        dts=(0.1, 0.05, 0.025), reference_dt=1e-3,
        tolerances=dict(smooth=(1e-4,), paper=(1e-3,)),
        long=dict(nx=8, ny=8, t=2.0, seeds=(0, 1)),
        long_reference=Setting("euler", 0.01),
        long_settings=[Setting("euler", 0.02), Setting("rk4", 0.05)],
        stability=dict(nx=8, ny=8, t=2.0, seeds=(0,), grid=(0.2, 0.8, 3.2), iterations=1,
                       beyond=(1.5,)),
        adaptive_tolerances=(1e-2,),
    ),
}

FILES = dict(short="short_horizon.csv", windows="windows.csv", orders="orders.csv",
             members="long_members.csv", long="long_horizon.csv", limits="stability.csv",
             trials="stability_trials.csv")


def log_to_stderr(text):
    """The study's default log: one line to stderr, flushed (the command's progress)."""
    print(text, file=sys.stderr, flush=True)


def _machine():
    cpu = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import numba
    import numpy

    return dict(cpu=cpu or platform.processor(), python=platform.python_version(),
                numpy=numpy.__version__, numba=numba.__version__, platform=platform.platform())


def _core_version():
    """The git commit of the source tree and the files of the package that differ from it
    (results of a chaotic model change bit for bit with any change of the core's arithmetic)."""
    import subprocess

    root = Path(__file__).resolve().parents[2]
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True,
                              text=True, timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "vertex_env"], cwd=root,
                               capture_output=True, text=True, timeout=10).stdout.split("\n")
    except (OSError, subprocess.SubprocessError):
        return dict(commit="unknown", modified=[])
    modified = [line[3:] for line in dirty if line.strip() and "accuracy" not in line]
    return dict(commit=head or "unknown", modified=modified)


def run_study(preset="quick", out="docs/accuracy", parts=PARTS, jobs=1, seeds=None,
              settings=None, plots=True, log=log_to_stderr):
    """Run the parts of ``preset`` and write every table, figure and ``results.md`` to ``out``.

    Parts not run keep the CSV files already in ``out`` (so one part can be redone alone).
    ``seeds`` (an ensemble size) and ``settings`` (a list of ``Setting``) override the preset's
    long horizon.
    Returns the path of ``results.md``.
    """
    from . import report

    cfg = PRESETS[preset] if isinstance(preset, str) else preset
    name = preset if isinstance(preset, str) else "custom"
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    meta_path = out / "meta.json"
    meta = json.loads(meta_path.read_text()) if meta_path.exists() else {}
    meta.update(preset=name, machine=_machine())
    core = _core_version()
    command = f"vertex-env accuracy --preset {name} --out {out}"
    if tuple(parts) != PARTS:
        command += f" --parts {','.join(parts)}"
    if seeds is not None:
        command += f" --seeds {seeds}"
    if settings:
        command += " --settings " + ",".join(
            f"adaptive:{s.tolerance:g}:{s.dt:g}" if s.scheme == "adaptive"
            else f"{s.scheme}:{s.dt:g}"
            for s in settings)
    if jobs > 1:
        command += f" --jobs {jobs}"
    meta.setdefault("commands", [])
    meta["commands"].append(command)
    meta.setdefault("parts", {})
    log = log or (lambda text: None)
    warm_up()

    if "short" in parts:
        t0, c0 = time.perf_counter(), time.process_time()
        log("short horizon: finding the windows")
        paper_cfg = dict(cfg["paper"])
        paper_seeds = paper_cfg.pop("seeds", (0,))
        windows = [smooth_window(**cfg["smooth"])]
        windows += [paper_window(seed=s, log=log, **paper_cfg) for s in paper_seeds]
        rows, metas, orders = short_horizon(windows, cfg["dts"], cfg["tolerances"],
                                            cfg["reference_dt"], log=log)
        report.write_csv(out / FILES["short"], rows, SHORT_COLUMNS)
        report.write_csv(out / FILES["windows"], metas, WINDOW_COLUMNS)
        report.write_csv(out / FILES["orders"], orders, ORDER_COLUMNS)
        meta["parts"]["short"] = dict(wall_s=time.perf_counter() - t0,
                                      cpu_s=time.process_time() - c0, core=core)
    if "long" in parts:
        t0, c0 = time.perf_counter(), time.process_time()
        long_cfg = dict(cfg["long"])
        if seeds is not None:
            long_cfg["seeds"] = tuple(range(seeds))
        long_settings = list(settings) if settings else list(cfg["long_settings"])
        log(f"long horizon: {long_cfg['nx']}x{long_cfg['ny']}, t = {long_cfg['t']:g}, "
            f"{len(long_cfg['seeds'])} seeds, {len(long_settings) + 1} settings, "
            f"{jobs} job(s)")
        members = run_ensembles(long_settings, cfg["long_reference"], jobs=jobs, log=log,
                                **long_cfg)
        summary = summarise(members, cfg["long_reference"])
        report.write_csv(out / FILES["members"], members, MEMBER_COLUMNS)
        report.write_csv(out / FILES["long"], summary, SUMMARY_COLUMNS)
        meta["parts"]["long"] = dict(wall_s=time.perf_counter() - t0,
                                     cpu_s_this_process=time.process_time() - c0,
                                     cpu_s_members=sum(r["cpu_s"] for r in members),
                                     jobs=jobs, core=core,
                                     reference=cfg["long_reference"].label,
                                     settings=[x.label for x in long_settings],
                                     **{k: (list(v) if isinstance(v, tuple) else v)
                                        for k, v in long_cfg.items()})
    if "stability" in parts:
        t0, c0 = time.perf_counter(), time.process_time()
        log("largest stable steps")
        limits, trials = stability_study(adaptive_tolerances=cfg["adaptive_tolerances"], log=log,
                                         **cfg["stability"])
        report.write_csv(out / FILES["limits"], limits, LIMIT_COLUMNS)
        report.write_csv(out / FILES["trials"], trials, TRIAL_COLUMNS)
        meta["parts"]["stability"] = dict(wall_s=time.perf_counter() - t0,
                                          cpu_s=time.process_time() - c0, core=core)
    meta_path.write_text(json.dumps(meta, indent=2) + "\n")
    return write_report(out, plots=plots)


def write_report(out, plots=True):
    """``results.md`` (and the figures) from the CSV files in ``out``."""
    from . import report

    out = Path(out)
    meta = json.loads((out / "meta.json").read_text()) if (out / "meta.json").exists() else {}
    have = {k: (out / f).exists() for k, f in FILES.items()}
    commands = meta.get("commands") or [f"vertex-env accuracy --preset {meta.get('preset', '?')}"]
    machine = meta.get("machine", {})
    lines = ["# Accuracy-cost study: results", "",
             "Generated by " + ", then ".join(f"`{c}`" for c in commands) + " on "
             f"{machine.get('cpu', '?')} (Python {machine.get('python', '?')}, numba "
             f"{machine.get('numba', '?')}). Costs are CPU seconds (time.process_time) per unit "
             "of simulated time, medians.", ""]
    if have["short"]:
        rows = report.read_csv(out / FILES["short"])
        metas = report.read_csv(out / FILES["windows"])
        orders = report.read_csv(out / FILES["orders"])
        lines += ["## Short horizon: trajectory error against RK4 at a tiny step", "",
                  report.window_table(metas), "", "### Measured convergence order", "",
                  report.order_table(orders), "", "### Every row", "", report.short_table(rows),
                  ""]
        if plots:
            report.short_figures(rows, metas, out)
            lines += ["![error against cost](pareto.png)", "",
                      "![error against step](convergence.png)", ""]
    if have["long"]:
        summary = report.read_csv(out / FILES["long"])
        summary = [dict(r, reference=bool(r["reference"])) for r in summary]
        lp = meta.get("parts", {}).get("long", {})
        lines += [f"## Long horizon: observables at t = {lp.get('t', '?')} over "
                  f"{len(lp.get('seeds', [])) or '?'} seeds "
                  f"({lp.get('nx', '?')}x{lp.get('ny', '?')})",
                  "",
                  "Mean ± 95% CI half-width; Δ = difference to the reference ± its Welch 95% CI "
                  "half-width (**!** = outside it).", "", report.long_table(summary), ""]
        best = recommend(summary)
        if best is not None:
            lines += [f"Cheapest setting within the ensemble error on all four observables: "
                      f"**{best['setting']}**, {best['cpu_s_per_t']:.3g} CPU s per unit t, "
                      f"{best['speedup_vs_reference']:.3g}x cheaper than the reference.", ""]
        else:
            lines += ["No setting is within the ensemble error on all four observables.", ""]
        if plots:
            report.long_figure(summary, out, title=f"{lp.get('nx', '?')}x{lp.get('ny', '?')}, "
                               f"t = {lp.get('t', '?')}, {len(lp.get('seeds', []))} seeds")
            report.long_pareto_figure(summary, out, title=f"long horizon, {lp.get('nx', '?')}x"
                                      f"{lp.get('ny', '?')}, t = {lp.get('t', '?')}: worst bias "
                                      "against cost")
            lines += ["![observables against cost](long_horizon.png)", "",
                      "![worst bias against cost](pareto_long.png)", ""]
    if have["limits"]:
        limits = report.read_csv(out / FILES["limits"])
        lines += ["## Largest stable step", "",
                  f"Paper scene, {limits[0]['cells']} cells, t = {limits[0]['t']:g}, "
                  f"{limits[0]['seeds']} seeds; stable = no NumericalInstabilityError and "
                  "`sim.check()` passes.", "", report.stability_table(limits), ""]
    path = out / "results.md"
    path.write_text("\n".join(lines))
    return path


__all__ = [
    "run_study", "write_report", "PRESETS", "PARTS", "Setting", "Window", "smooth_window",
    "paper_window", "probe", "run_window", "short_horizon", "convergence_orders",
    "stretched_tiling", "run_member", "run_ensembles", "summarise", "recommend", "trial",
    "largest_stable_step", "stability_study", "position_error", "tension_error", "fit_order",
    "warm_up", "SHORT_COLUMNS", "ORDER_COLUMNS",
    "WINDOW_COLUMNS", "MEMBER_COLUMNS", "SUMMARY_COLUMNS", "LIMIT_COLUMNS", "TRIAL_COLUMNS",
    "OBSERVABLES",
]
