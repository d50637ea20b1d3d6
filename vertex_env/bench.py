"""Steps per second against tissue size, threads and batched replicas, for ``vertex-env bench``.

Effect sets (``SCENES``): ``passive`` (area and perimeter: the passive vertex model, no T1),
``passive_t1`` (with the T1 rule), ``active`` (with the shape-tension coupling, no T1) and
``full`` (the paper's scene, ``Scene()``'s effects: area, perimeter, shape-tension coupling, T1).
For each scene and size the tissue is built, warmed up (the first call compiles or loads the
numba kernels, and the first steps relax the initial lattice), then stepped ``repeats`` times for
about ``seconds / repeats`` each; the reported rate is the median. Everything runs on one thread
of the calling process. Both wall-clock and CPU-time rates are measured: on a machine that other
work keeps busy, the CPU-time rate is the closer measure of what one free core does.
"""
from __future__ import annotations

import csv
import io
import statistics
import time
from dataclasses import asdict, dataclass

from .scene import Scene
from .simulation import Simulation

SCENES = {
    "passive": dict(effects=("area", "perimeter")),
    "passive_t1": dict(effects=("area", "perimeter", "t1"), p0=3.8),
    "active": dict(effects=("area", "perimeter", "shape_tension")),
    "full": dict(),
}
DEFAULT_SIZES = (8, 16, 32, 64, 128)
REFERENCE_SIZE = 16


@dataclass
class BenchRow:
    scene: str
    nx: int
    ny: int
    cells: int
    steps_per_s: float  # median over repeats, by the chosen clock
    wall_steps_per_s: float  # median by wall-clock time
    cpu_steps_per_s: float  # median by this process's CPU time (less sensitive to a busy machine)
    ns_per_cell_step: float
    ratio_to_ref: float  # per-cell cost relative to the reference size of the same scene
    repeats: int
    steps_per_repeat: int
    t1_events: int  # T1s during the timed steps (0 for the passive scene)


def _timed(sim, n):
    """(wall seconds, CPU seconds) of ``n`` steps."""
    t0, c0 = time.perf_counter(), time.process_time()
    sim.step(n)
    return time.perf_counter() - t0, time.process_time() - c0


def bench_one(scene: Scene, repeats: int = 5, seconds: float = 2.0, warmup_steps: int = 200):
    """Median steps/s of ``scene`` over ``repeats`` timings of about ``seconds/repeats`` each.

    Returns ``(median_wall_rate, median_cpu_rate, steps_per_repeat, t1_events_during_timing)``.
    """
    sim = Simulation(scene)
    sim.step(1)  # compile or load the kernels
    sim.step(warmup_steps)
    # calibrate the steps per repeat from a short timing
    probe = max(10, warmup_steps // 4)
    elapsed, _ = _timed(sim, probe)
    rate = probe / max(elapsed, 1e-9)
    n = max(10, int(rate * seconds / max(repeats, 1)))
    t1_before = len(sim.t1_events)
    times = [_timed(sim, n) for _ in range(max(repeats, 1))]
    wall = statistics.median(n / max(w, 1e-12) for w, _ in times)
    cpu = statistics.median(n / max(c, 1e-12) for _, c in times)
    return wall, cpu, n, len(sim.t1_events) - t1_before


def run_bench(sizes=DEFAULT_SIZES, scenes=("passive", "full"), repeats=5, seconds=2.0,
              warmup_steps=200, progress=None, clock="wall"):
    """Benchmark every scene at every size; returns a list of ``BenchRow``.

    ``clock`` ("wall" or "cpu") picks the rate that ``steps_per_s``, the cost per cell and the
    ratio use; both rates are kept in every row.
    """
    if clock not in ("wall", "cpu"):
        raise ValueError(f"clock must be 'wall' or 'cpu', got {clock!r}")
    rows = []
    for name in scenes:
        if name not in SCENES:
            raise ValueError(f"unknown bench scene {name!r}; known are {sorted(SCENES)}")
        scene_rows = []
        for n in sizes:
            scene = Scene(nx=int(n), ny=int(n), **SCENES[name])
            wall, cpu, steps, t1s = bench_one(scene, repeats=repeats, seconds=seconds,
                                              warmup_steps=warmup_steps)
            rate = wall if clock == "wall" else cpu
            cells = scene.n_cells
            row = BenchRow(scene=name, nx=scene.nx, ny=scene.ny, cells=cells, steps_per_s=rate,
                           wall_steps_per_s=wall, cpu_steps_per_s=cpu,
                           ns_per_cell_step=1e9 / (rate * cells), ratio_to_ref=float("nan"),
                           repeats=repeats, steps_per_repeat=steps, t1_events=t1s)
            scene_rows.append(row)
            if progress is not None:
                progress(row)
        ref = [r for r in scene_rows if r.nx == REFERENCE_SIZE] or scene_rows[:1]
        for r in scene_rows:
            r.ratio_to_ref = r.ns_per_cell_step / ref[0].ns_per_cell_step
        rows.extend(scene_rows)
    return rows


def reference_label(rows) -> str:
    sizes = sorted({r.nx for r in rows})
    ref = REFERENCE_SIZE if REFERENCE_SIZE in sizes else (sizes[0] if sizes else REFERENCE_SIZE)
    return f"{ref}x{ref}"


HEADER = ("scene", "size", "cells", "steps/s (wall)", "steps/s (cpu)", "ns/cell/step ({clock})",
          "per-cell cost vs {ref}", "T1s timed")


def _cells(rows, clock="wall"):
    ref = reference_label(rows)
    header = [h.format(ref=ref, clock=clock) for h in HEADER]
    body = [[r.scene, f"{r.nx}x{r.ny}", str(r.cells), f"{r.wall_steps_per_s:,.0f}",
             f"{r.cpu_steps_per_s:,.0f}", f"{r.ns_per_cell_step:.1f}", f"{r.ratio_to_ref:.2f}",
             str(r.t1_events)]
            for r in rows]
    return header, body


def format_table(rows, clock="wall") -> str:
    header, body = _cells(rows, clock)
    widths = [max(len(x) for x in col) for col in zip(header, *body)]
    lines = ["  ".join(h.rjust(w) for h, w in zip(header, widths)),
             "  ".join("-" * w for w in widths)]
    lines += ["  ".join(c.rjust(w) for c, w in zip(line, widths)) for line in body]
    return "\n".join(lines)


def markdown_table(header, body, text_columns=2) -> str:
    """A Markdown table; the first ``text_columns`` columns left-aligned, the numbers right."""
    lines = ["| " + " | ".join(header) + " |",
             "|" + "|".join("---" if i < text_columns else "---:" for i in range(len(header)))
             + "|"]
    lines += ["| " + " | ".join(line) + " |" for line in body]
    return "\n".join(lines)


def format_markdown(rows, clock="wall") -> str:
    header, body = _cells(rows, clock)
    return markdown_table(header, body)


def format_csv(rows) -> str:
    buf = io.StringIO()
    fields = list(asdict(rows[0]).keys()) if rows else list(BenchRow.__dataclass_fields__)
    writer = csv.DictWriter(buf, fieldnames=fields, lineterminator="\n")
    writer.writeheader()
    for r in rows:
        writer.writerow(asdict(r))
    return buf.getvalue()


# --------------------------------------------------------------------------- threads
@dataclass
class ThreadRow:
    scene: str
    nx: int
    cells: int
    threads: int
    wall_steps_per_s: float  # median; threads share the process's CPU time, so wall clock only
    speedup: float  # against threads = 1 at the same size


def bench_threads(sizes=(64, 128), threads=(1, 2), scene="full", repeats=5, seconds=2.0,
                  warmup_steps=200, progress=None):
    """Wall-clock steps/s of one tissue with ``Scene(threads=t)`` (bit-identical runs)."""
    rows = []
    for n in sizes:
        base = None
        for t in threads:
            sc = Scene(nx=int(n), ny=int(n), threads=int(t), **SCENES[scene])
            wall, _, _, _ = bench_one(sc, repeats=repeats, seconds=seconds,
                                      warmup_steps=warmup_steps)
            base = wall if base is None else base
            row = ThreadRow(scene=scene, nx=sc.nx, cells=sc.n_cells, threads=int(t),
                            wall_steps_per_s=wall, speedup=wall / base)
            rows.append(row)
            if progress is not None:
                progress(row)
    return rows


def format_threads(rows) -> str:
    return markdown_table(
        ["scene", "size", "cells", "threads", "steps/s (wall)", "speed-up"],
        [[r.scene, f"{r.nx}x{r.nx}", str(r.cells), str(r.threads), f"{r.wall_steps_per_s:,.0f}",
          f"{r.speedup:.2f}"] for r in rows])


# --------------------------------------------------------------------------- batches
@dataclass
class BatchRow:
    nx: int
    replicas: int
    interval: float  # simulated time per env step (one control interval)
    loop_env_steps_per_s: float  # B separate simulations advanced one after another in Python
    batch_env_steps_per_s: float  # the same B tissues in one compiled call (SimulationBatch)
    ratio: float


def bench_batch(replicas=(1, 8, 64), nx=16, interval=1.0, repeats=3, scene="full",
                progress=None):
    """Env steps per second (replica-intervals per second: the core's share of a vectorised
    environment step, no observations) of B separate simulations in a Python loop against
    one ``SimulationBatch`` of the same B tissues; both warm, same scenes and seeds."""
    from .batch import SimulationBatch

    rows = []
    for b in replicas:
        sc = Scene(nx=int(nx), ny=int(nx), **SCENES[scene])
        steps = sc.steps_in(interval)
        sims = [Simulation(sc.replace(seed=sc.seed + i)).step(steps) for i in range(b)]
        batch = SimulationBatch.from_scene(sc, b)  # the same seeds, separate tissues
        batch.step(steps)

        def loop():
            for sim in sims:
                sim.step(steps)

        loop_s = statistics.median(_wall(loop) for _ in range(max(repeats, 1)))
        batch_s = statistics.median(_wall(lambda: batch.step(steps))
                                    for _ in range(max(repeats, 1)))
        row = BatchRow(nx=sc.nx, replicas=int(b), interval=float(interval),
                       loop_env_steps_per_s=b / loop_s, batch_env_steps_per_s=b / batch_s,
                       ratio=loop_s / batch_s)
        rows.append(row)
        if progress is not None:
            progress(row)
    return rows


def _wall(fn):
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def format_batch(rows) -> str:
    return markdown_table(
        ["size", "replicas B", "interval", "env steps/s, Python loop", "env steps/s, batch",
         "ratio"],
        [[f"{r.nx}x{r.nx}", str(r.replicas), f"{r.interval:g}", f"{r.loop_env_steps_per_s:,.1f}",
          f"{r.batch_env_steps_per_s:,.1f}", f"{r.ratio:.2f}"] for r in rows], text_columns=1)


# --------------------------------------------------------------------------- vector envs
@dataclass
class VectorRow:
    env_id: str
    nx: int
    envs: int
    sync_env_steps_per_s: float  # gymnasium.vector.SyncVectorEnv over gymnasium.make(env_id)
    batched_env_steps_per_s: float  # the id's native vector env: every tissue in one call
    ratio: float


def bench_vector_env(envs=(1, 8, 64), nx=16, env_id="vertex_env/Nematic-v1", steps=3, repeats=3,
                     progress=None, **env_kwargs):
    """Env steps per second (B envs x vector steps / s) of a real vector env, Gymnasium's
    ``SyncVectorEnv`` against the id's native vector env (``gymnasium.make_vec(...,
    vectorization_mode="vector_entry_point")``, which returns the same bits) on the same seeds
    and actions."""
    import gymnasium as gym
    import numpy as np

    from . import envs as _envs  # noqa: F401  (registers the ids)

    env_kwargs = {"nx": int(nx), "ny": int(nx), **env_kwargs}
    rows = []
    for b in envs:
        rates = []
        for mode in ("sync", "vector_entry_point"):
            vec = gym.make_vec(env_id, int(b), vectorization_mode=mode, **env_kwargs)
            vec.reset(seed=0)
            actions = np.zeros(vec.action_space.shape, np.float32)
            vec.step(actions)  # warm: compiled kernels, the batch built
            times = []
            for _ in range(max(repeats, 1)):
                times.append(_wall(lambda: [vec.step(actions) for _ in range(steps)]))
            rates.append(b * steps / statistics.median(times))
            vec.close()
        row = VectorRow(env_id=env_id, nx=int(nx), envs=int(b), sync_env_steps_per_s=rates[0],
                        batched_env_steps_per_s=rates[1], ratio=rates[1] / rates[0])
        rows.append(row)
        if progress is not None:
            progress(row)
    return rows


def format_vector(rows) -> str:
    return markdown_table(
        ["env", "size", "envs B", "env steps/s, SyncVectorEnv", "env steps/s, native vector env",
         "ratio"],
        [[r.env_id, f"{r.nx}x{r.nx}", str(r.envs), f"{r.sync_env_steps_per_s:,.1f}",
          f"{r.batched_env_steps_per_s:,.1f}", f"{r.ratio:.2f}"] for r in rows])
