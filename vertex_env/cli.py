"""The ``vertex-env`` command line.

``vertex-env run``    one rollout of a scene built from flags; writes a checkpoint, a picture of the
                      tissue with directors, the energy against time (PNG and CSV) and a summary.
``vertex-env bench``  steps per second against tissue size for a passive and the full paper scene.
``vertex-env accuracy`` accuracy against cost of the time schemes and steps
                      (``vertex_env.accuracy``).
``vertex-env reproduce``  the paper's ensembles, HDF5 records and figures
                      (``vertex_env.reproduce``).

Both are plain functions of an argument list (``main(["run", "--quick"])``), so tests call them
in-process.
"""
from __future__ import annotations

import argparse
import importlib.util
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

# --quick: the paper's nematic baseline (p0 = 3.2, zeta = -0.18) on the paper's 32 x 32 tissue,
# long enough for the directors to line up locally; about 10 s of stepping on this machine.
QUICK = dict(nx=32, ny=32, p0=3.2, zeta=-0.18, t=500.0)
RUN_DEFAULTS = dict(nx=32, ny=32, p0=3.2, zeta=-0.18, t=100.0)


# --------------------------------------------------------------------------- run
def _record_steps(n: int, points: int = 80) -> np.ndarray:
    """Steps at which to record observables: log-spaced and regular, ending at ``n``."""
    if n <= 0:
        return np.zeros(0, np.int64)
    log = np.round(np.logspace(0.0, math.log10(n), points)).astype(np.int64)
    lin = np.linspace(0, n, points // 2 + 1).round().astype(np.int64)
    steps = np.unique(np.concatenate([log, lin, [n]]))
    return steps[(steps > 0) & (steps <= n)]


def _parse_effects(text):
    from .effects import REGISTRY

    if text is None:
        return None
    names = tuple(e.strip() for e in text.replace("+", ",").split(",") if e.strip())
    unknown = [e for e in names if e not in REGISTRY]
    if unknown:
        raise argparse.ArgumentTypeError(f"unknown effects {unknown}; known are {sorted(REGISTRY)}")
    return names


def _energy_figure(times, passive, line, t1_counts, path, title):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.0, 6.0))
    FigureCanvasAgg(fig)
    ax, ax2 = fig.subplots(2, 1, sharex=True, gridspec_kw=dict(height_ratios=(2, 1)))
    total = passive + line
    keep = times > 0
    ax.plot(times[keep], total[keep], "k-", lw=1.8, label="e_VM + \u03a3 \u03b3 l")
    ax.plot(times[keep], passive[keep], "-", color="tab:blue", lw=1.2, label="e_VM")
    if np.any(line != 0):
        ax.plot(times[keep], line[keep], "-", color="tab:red", lw=1.2, label="\u03a3 \u03b3 l")
    ax.set_ylabel("energy")
    ax.set_xscale("log")
    ax.legend(frameon=False)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax2.plot(times[keep], t1_counts[keep], "-", color="tab:green")
    ax2.set_ylabel("T1 transitions")
    ax2.set_xlabel("time t")
    ax2.grid(alpha=0.3)
    fig.subplots_adjust(left=0.13, right=0.97, top=0.93, bottom=0.1, hspace=0.08)
    fig.savefig(path, dpi=120)
    return path


def cmd_run(args) -> int:
    from . import NumericalInstabilityError, Scene, SceneError, Simulation
    from .plotting import save_tissue_figure

    preset = dict(QUICK if args.quick else RUN_DEFAULTS)
    for key in ("nx", "ny", "p0", "zeta", "t"):
        value = getattr(args, key)
        if value is not None:
            preset[key] = value
    fields = dict(nx=preset["nx"], ny=preset["ny"], p0=preset["p0"], zeta=preset["zeta"])
    for key in ("dt", "seed", "k_p", "tau", "integrator", "tolerance"):
        value = getattr(args, key)
        if value is not None:
            fields[key] = value
    if args.effects is not None:
        fields["effects"] = args.effects
    try:
        scene = Scene(**fields)
    except SceneError as exc:
        print(f"vertex-env run: {exc}", file=sys.stderr)
        return 2
    duration = float(preset["t"])
    try:
        n_total = scene.steps_in(duration)  # nominal steps of dt (recording grid)
    except ValueError as exc:
        print(f"vertex-env run: --t: {exc}", file=sys.stderr)
        return 2
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    print(f"vertex-env run: {scene.nx}x{scene.ny} cells, p0 = {scene.p0:g}, zeta = {scene.zeta:g}, "
          f"dt = {scene.dt:g}, seed = {scene.seed}, effects = {','.join(scene.effects)}; "
          f"t = {duration:g} ({n_total} steps) -> {out}/", flush=True)
    t_start = time.perf_counter()
    sim = Simulation(scene)
    sim.copy().step(1)  # compile or load the kernels outside the timed part
    sim.energy()
    t_ready = time.perf_counter()

    record = _record_steps(n_total)
    times = [sim.t]
    energies = [sim.energy()]
    t1_counts = [0]
    stepping = 0.0
    failure = None
    bar = None
    if not args.no_progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=n_total, unit="step", desc="vertex-env run", disable=None,
                   file=sys.stderr, mininterval=0.5)
    done = 0
    adaptive = scene.integrator == "adaptive"
    t_begin = sim.t
    try:
        for target in record:
            t0 = time.perf_counter()
            if adaptive:  # lands on the recording time exactly; steps are the accepted ones
                sim.run(max(0.0, t_begin + target * scene.dt - sim.t))
            else:
                sim.step(int(target - done))
            stepping += time.perf_counter() - t0
            if bar is not None:
                bar.update(int(target - done))
            done = int(target)
            times.append(sim.t)
            energies.append(sim.energy())
            t1_counts.append(len(sim.t1_events))
    except NumericalInstabilityError as exc:
        failure = exc
    finally:
        if bar is not None:
            bar.close()

    steps = sim.steps
    checkpoint = sim.save(out / "checkpoint.npz")
    times_a = np.array(times)
    passive = np.array([e.passive for e in energies])
    line = np.array([e.line_tension for e in energies])
    t1_a = np.array(t1_counts)
    np.savetxt(out / "energy.csv", np.column_stack([times_a, passive, line, passive + line, t1_a]),
               delimiter=",", header="t,e_vm,line_tension,total,t1_count", comments="",
               fmt="%.10g")
    label = f"{scene.nx}x{scene.ny}, p0={scene.p0:g}, zeta={scene.zeta:g}"
    found = None
    if args.defects:
        from .observables import defects as find_defects

        found = [d for d in find_defects(sim) if d.charge != 0]
    tissue_png = save_tissue_figure(sim, out / "tissue.png", defects=found,
                                    title=f"{label}, t = {sim.t:g}")
    energy_png = _energy_figure(times_a, passive, line, t1_a, out / "energy.png", label)
    geom = sim.geometry()
    q_mean = float(np.mean(geom.perimeter / np.sqrt(geom.area)))
    final = sim.energy()
    rate = steps / stepping if stepping > 0 else float("nan")
    summary = dict(
        scene=scene.to_dict(), t=sim.t, steps=steps, wall_s=time.perf_counter() - t_start,
        setup_and_compile_s=t_ready - t_start, stepping_s=stepping, steps_per_s=rate,
        t1_count=int(len(sim.t1_events)), energy=dict(e_vm=final.passive,
                                                      line_tension=final.line_tension,
                                                      total=final.total),
        mean_shape_index=q_mean, failed=None if failure is None else str(failure),
        defects=None if found is None else [
            dict(charge=float(d.charge), x=d.x, y=d.y, kind=d.kind) for d in found],
        files=dict(checkpoint=str(checkpoint), tissue=str(tissue_png), energy=str(energy_png),
                   energy_csv=str(out / "energy.csv")),
    )
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")

    print(f"  steps        {steps} in {stepping:.2f} s of stepping: {rate:,.0f} steps/s "
          f"(set-up and compile {t_ready - t_start:.1f} s)")
    print(f"  T1 events    {len(sim.t1_events)}")
    print(f"  final energy e_VM = {final.passive:.6g}, sum gamma l = {final.line_tension:.6g}, "
          f"total = {final.total:.6g}  (<q> = {q_mean:.4f})")
    if found is not None:
        counts = {}
        for d in found:
            counts[float(d.charge)] = counts.get(float(d.charge), 0) + 1
        text = ", ".join(f"{n} of charge {q:+g}" for q, n in sorted(counts.items(), reverse=True))
        print(f"  defects      {text or 'none'} (marked on the picture)")
    print(f"  wrote        {checkpoint}, {tissue_png}, {energy_png}, {out / 'energy.csv'}, "
          f"{out / 'summary.json'}")
    if failure is not None:
        print(f"vertex-env run: stopped early: {failure}", file=sys.stderr)
        return 1
    return 0


# --------------------------------------------------------------------------- bench
def _sizes(text):
    try:
        sizes = [int(s) for s in text.replace("x", ",").split(",") if s.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"sizes must be integers like 8,16,32, got {text!r}")
    if not sizes:
        raise argparse.ArgumentTypeError("give at least one size")
    return sizes


def _counts(text):
    """A comma-separated list of positive integers; '' is the empty list (skip that table)."""
    try:
        values = [int(s) for s in text.split(",") if s.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"give integers like 1,8,64, got {text!r}")
    if any(v < 1 for v in values):
        raise argparse.ArgumentTypeError(f"counts must be >= 1, got {text!r}")
    return values


def cmd_bench_envs(args) -> int:
    """``vertex-env bench --envs``: the environment tables (``vertex_env.envs.bench``)."""
    from .envs import bench as envs_bench

    print("vertex-env bench --envs: single envs on one core (CPU clock, median of "
          f"{args.repeats}), then the native vector env (wall clock)", file=sys.stderr, flush=True)
    say = lambda r: print(f"  {r}", file=sys.stderr, flush=True)  # noqa: E731
    rows = envs_bench.bench_single(repeats=args.repeats, progress=say)
    print(envs_bench.format_single(rows))
    if args.vector:
        vrows = envs_bench.bench_vector(envs=args.vector, nx=args.batch_size,
                                        threads=max(args.threads or [2]), repeats=args.repeats,
                                        progress=say)
        print(envs_bench.format_vector(vrows))
    return 0


def cmd_bench(args) -> int:
    from . import bench

    if args.envs:
        return cmd_bench_envs(args)
    scenes = [s.strip() for s in args.scenes.split(",") if s.strip()]
    unknown = [s for s in scenes if s not in bench.SCENES]
    if unknown:
        print(f"vertex-env bench: unknown scenes {unknown}; known are {sorted(bench.SCENES)}",
              file=sys.stderr)
        return 2
    for n in args.sizes:
        if n < 4 or n % 2:
            print(f"vertex-env bench: size {n} must be even and >= 4", file=sys.stderr)
            return 2

    def progress(row):
        print(f"  {row.scene:>7} {row.nx}x{row.ny}: {row.wall_steps_per_s:,.0f} steps/s wall, "
              f"{row.cpu_steps_per_s:,.0f} steps/s cpu",
              file=sys.stderr, flush=True)

    print(f"vertex-env bench: sizes {args.sizes}, scenes {scenes}, median of {args.repeats} "
          f"repeats of ~{args.seconds / args.repeats:.2f} s each (one thread)", file=sys.stderr,
          flush=True)
    rows = bench.run_bench(sizes=args.sizes, scenes=scenes, repeats=args.repeats,
                           seconds=args.seconds, warmup_steps=args.warmup, progress=progress,
                           clock=args.clock)
    if args.markdown:
        print(bench.format_markdown(rows, args.clock))
    else:
        print(bench.format_table(rows, args.clock))
    if args.csv:
        path = Path(args.csv)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(bench.format_csv(rows))
        print(f"wrote {path}", file=sys.stderr)
    if args.threads and args.thread_sizes:
        print(f"vertex-env bench: threads {args.threads} at sizes {args.thread_sizes} (full "
              "scene, wall clock)", file=sys.stderr, flush=True)
        trows = bench.bench_threads(sizes=args.thread_sizes, threads=args.threads,
                                    repeats=args.repeats, seconds=args.seconds,
                                    warmup_steps=args.warmup,
                                    progress=lambda r: print(
                                        f"  {r.nx}x{r.nx} threads {r.threads}: "
                                        f"{r.wall_steps_per_s:,.0f} steps/s",
                                        file=sys.stderr, flush=True))
        print()
        print(bench.format_threads(trows))
    if args.batch:
        print(f"vertex-env bench: batches of {args.batch} replicas of {args.batch_size}x"
              f"{args.batch_size}, interval {args.interval}", file=sys.stderr, flush=True)
        brows = bench.bench_batch(replicas=args.batch, nx=args.batch_size, interval=args.interval,
                                  progress=lambda r: print(f"  B = {r.replicas}: ratio "
                                                           f"{r.ratio:.2f}", file=sys.stderr,
                                                           flush=True))
        print()
        print(bench.format_batch(brows))
    if args.vector and importlib.util.find_spec("gymnasium") is None:
        print("vertex-env bench: no vector-env table: it needs gymnasium (the [envs] extra)",
              file=sys.stderr)
    elif args.vector:
        print(f"vertex-env bench: vector envs of {args.vector} Nematic-v1 envs of "
              f"{args.batch_size}x{args.batch_size}, SyncVectorEnv against the native one",
              file=sys.stderr, flush=True)
        vrows = bench.bench_vector_env(envs=args.vector, nx=args.batch_size,
                                       progress=lambda r: print(f"  B = {r.envs}: ratio "
                                                                f"{r.ratio:.2f}", file=sys.stderr,
                                                                flush=True))
        print()
        print(bench.format_vector(vrows))
    return 0


# --------------------------------------------------------------------------- parser
def build_parser() -> argparse.ArgumentParser:
    from . import __version__

    parser = argparse.ArgumentParser(
        prog="vertex-env",
        description="The shape-tension vertex model (Rozman, Sknepnek, Yeomans, PRL 2023).")
    parser.add_argument("--version", action="version", version=f"vertex_env {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    run = sub.add_parser(
        "run", help="one rollout: checkpoint, tissue picture, energy against time",
        description="One rollout of a scene built from the flags (defaults: the paper's scene, "
                    f"{RUN_DEFAULTS['nx']}x{RUN_DEFAULTS['ny']}, t = {RUN_DEFAULTS['t']:g}).")
    run.add_argument("--quick", action="store_true",
                     help=f"preset {QUICK['nx']}x{QUICK['ny']}, p0 = {QUICK['p0']}, "
                          f"zeta = {QUICK['zeta']}, t = {QUICK['t']:g} (flags given override it)")
    run.add_argument("--nx", type=int, help="cells along x")
    run.add_argument("--ny", type=int, help="cells along y (even)")
    run.add_argument("--p0", type=float, help="target shape index")
    run.add_argument("--zeta", type=float, help="shape-tension coupling (activity)")
    run.add_argument("--k-p", dest="k_p", type=float, help="perimeter modulus (paper 0.02)")
    run.add_argument("--tau", type=float, help="tension relaxation time (paper 1)")
    run.add_argument("--dt", type=float, help="time step (paper 0.01)")
    run.add_argument("--seed", type=int, help="seed of the initial perturbation")
    run.add_argument("--integrator", help="time scheme (default euler, the paper's); see "
                                          "vertex_env.integrators")
    run.add_argument("--tolerance", type=float, help="error target of the adaptive scheme")
    run.add_argument("--effects", type=_parse_effects,
                     help="comma-separated effects (default area,perimeter,shape_tension,t1)")
    run.add_argument("--t", type=float, help="simulated time to run")
    run.add_argument("--out", default="runs/run", help="output folder (default runs/run)")
    run.add_argument("--defects", action="store_true",
                     help="find the director field's defects (vertex_env.observables) and mark "
                          "them on the picture: circles positive, triangles negative")
    run.add_argument("--no-progress", action="store_true", help="no progress bar")
    run.set_defaults(func=cmd_run)

    bench = sub.add_parser(
        "bench", help="steps per second against tissue size",
        description="Steps per second against tissue size for a passive scene (area, perimeter) "
                    "and the full paper scene; median over repeats, after a warm-up.")
    bench.add_argument("--sizes", type=_sizes, default=[8, 16, 32, 64, 128],
                       help="comma-separated n for n x n tissues (default 8,16,32,64,128)")
    bench.add_argument("--scenes", default="passive,full", help="default passive,full")
    bench.add_argument("--repeats", type=int, default=5, help="timings per size (default 5)")
    bench.add_argument("--seconds", type=float, default=2.0,
                       help="stepping time per scene and size, split over the repeats (default 2)")
    bench.add_argument("--warmup", type=int, default=200, help="untimed steps first (default 200)")
    bench.add_argument("--clock", choices=("wall", "cpu"), default="wall",
                       help="clock behind ns/cell/step and the ratio (default wall; cpu is the "
                            "process's CPU time, steadier on a busy machine)")
    bench.add_argument("--markdown", action="store_true", help="print a markdown table")
    bench.add_argument("--csv", metavar="PATH", help="also write the rows as CSV to PATH")
    bench.add_argument("--threads", type=_counts, default=[1, 2],
                       help="thread counts for the threads table (default 1,2; '' for none)")
    bench.add_argument("--thread-sizes", type=_counts, default=[64, 128],
                       help="sizes of the threads table (default 64,128)")
    bench.add_argument("--batch", type=_counts, default=[1, 8, 64],
                       help="replica counts for the batch table (default 1,8,64; '' for none)")
    bench.add_argument("--batch-size", type=int, default=16,
                       help="tissue size of the batch and vector-env tables (default 16: 16x16)")
    bench.add_argument("--vector", type=_counts, default=[1, 8, 64],
                       help="env counts for the vector-env table (default 1,8,64; '' for none)")
    bench.add_argument("--interval", type=float, default=1.0,
                       help="simulated time per env step in the batch table (default 1.0)")
    bench.add_argument("--envs", action="store_true",
                       help="the environment tables instead: the tasks on one core (16x16, "
                            "32x32, DefectPlacement 24x24), the native vector env at --vector "
                            "replicas on max(--threads) threads")
    bench.set_defaults(func=cmd_bench)

    from .accuracy.command import DESCRIPTION, HELP, add_arguments, cmd_accuracy

    accuracy = sub.add_parser("accuracy", help=HELP, description=DESCRIPTION)
    add_arguments(accuracy)
    accuracy.set_defaults(func=cmd_accuracy)

    reproduce = sub.add_parser(
        "reproduce", help="the paper's ensembles (Dask), HDF5 records, figures, claims table",
        description="Run the paper's ensembles on a Dask cluster (local by default), store them "
                    "in HDF5 and draw Figs. 1-5 and the phase diagram (vertex_env.reproduce).")
    try:  # run and bench must not depend on the reproduce package importing
        from .reproduce.cli import add_arguments as reproduce_arguments
    except ImportError as exc:
        reproduce.set_defaults(func=_unavailable("reproduce", exc, "reproduce"))
        return parser
    reproduce_arguments(reproduce)
    reproduce.set_defaults(func=cmd_reproduce)
    return parser


def _unavailable(command, exc, extra):
    """A command function that explains why ``command`` cannot run here."""

    def explain(args) -> int:
        print(f"vertex-env {command}: needs the [{extra}] extra "
              f"(python3 -m pip install -e \".[{extra}]\"): {exc}", file=sys.stderr)
        return 2

    return explain


def cmd_reproduce(args) -> int:
    from .reproduce.cli import run

    return run(args)


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "repeats", 1) < 1:
        parser.error("--repeats must be >= 1")
    if getattr(args, "seconds", 1.0) <= 0:
        parser.error("--seconds must be > 0")
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
