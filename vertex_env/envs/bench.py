"""``vertex-env bench --envs``: what an environment step costs against the simulation it wraps.

Three tables:

* ``bench_single``: one env on one core (numba threads = 1), the default observation, control
  interval 1.0: env steps per CPU-second, the same scene's bare simulation
  (``Simulation.step`` over one control interval), the env's own work as a fraction of it, and
  what a reset costs in steps (the bank of start states loaded first, as after the first
  episodes of a training). Rates are medians of ``repeats`` timings, by CPU time (the
  machine is shared: CPU time counts only this process's work).
* ``bench_vector``: the native vector env of B replicas on ``threads`` threads, env steps per
  wall second, against the single env on one core; and its serial fraction ``s``, measured on one
  thread as the share of a step spent outside the two parallel kernels (the batch advance and the
  measurement pass), with the speed-up Amdahl's law gives for it on ``p`` cores,
  ``1 / (s + (1 - s) / p)``.
"""
from __future__ import annotations

import statistics
import time
from dataclasses import dataclass

import numpy as np

SINGLE_CASES = (
    # label, id, size, options
    ("Nematic-v1", "vertex_env/Nematic-v1", 16, {}),
    ("Nematic-v1", "vertex_env/Nematic-v1", 32, {}),
    ("DefectPlacement-v1", "vertex_env/DefectPlacement-v1", 24, {}),
)


@dataclass
class SingleRow:
    label: str
    nx: int
    dt: float
    env_steps_per_s: float      # CPU clock, median
    sim_steps_per_s: float      # the bare simulation, one control interval per step
    own_work: float             # (1 / env - 1 / sim) / (1 / sim)
    reset_us: float
    reset_in_steps: float


@dataclass
class VectorRow:
    label: str
    nx: int
    envs: int
    threads: int
    env_steps_per_s: float      # wall clock, median
    single_env_steps_per_s: float  # one env, one core, wall clock
    ratio: float
    serial_fraction: float      # measured on one thread
    amdahl_2: float             # 1 / (s + (1 - s) / 2)


def _median_rate(fn, n, repeats, clock):
    rates = []
    for _ in range(max(1, repeats)):
        t0 = clock()
        for _ in range(n):
            fn()
        rates.append(n / (clock() - t0))
    return statistics.median(rates)


def _load_bank(env):
    """Load every start state of a -v1 env's bank now (a bank read from disk loads a state on
    its first use, about 10 ms; the tables measure the steady state of a long training)."""
    bank = getattr(env.unwrapped, "bank", None)
    if bank is not None:
        bank.states  # noqa: B018


def _stepper(env):
    a = np.zeros(env.action_space.shape, np.float32)

    def step():
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
    return step


def bench_single(cases=SINGLE_CASES, steps=60, repeats=5, progress=None):
    """``SingleRow`` per case (see the module docstring)."""
    import gymnasium as gym
    import numba

    import vertex_env.envs  # noqa: F401  (registers the ids)

    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    rows = []
    try:
        for label, env_id, n, options in cases:
            env = gym.make(env_id, nx=n, ny=n, **options)
            env.reset(seed=0)
            _load_bank(env)
            step = _stepper(env)
            for _ in range(3):
                step()  # warm: kernels loaded, the finder's tables built
            u = env.unwrapped
            sim = u.sim.copy()
            n_interval = int(round(u.config["control_interval"] / sim.scene.dt))
            env_rate = _median_rate(step, steps, repeats, time.process_time)
            sim_rate = _median_rate(lambda: sim.step(n_interval), steps, repeats,
                                    time.process_time)
            reset_rate = _median_rate(env.reset, max(10, steps // 3), repeats,
                                      time.process_time)
            row = SingleRow(label, n, sim.scene.dt, env_rate, sim_rate, sim_rate / env_rate - 1.0,
                            1e6 / reset_rate, env_rate / reset_rate)
            rows.append(row)
            env.close()
            if progress is not None:
                progress(row)
    finally:
        numba.set_num_threads(threads)
    return rows


def _serial_fraction(venv, actions, n):
    """Share of a vector step spent outside the parallel kernels, on one thread."""
    import numba

    eng = venv.unwrapped.engine
    spent = [0.0]
    originals = {}
    for name in ("advance", "measure"):
        f = getattr(eng, name)
        originals[name] = f

        def timed(*args, _f=f, **kw):
            t0 = time.perf_counter()
            try:
                return _f(*args, **kw)
            finally:
                spent[0] += time.perf_counter() - t0
        setattr(eng, name, timed)
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        venv.step(actions)
        spent[0] = 0.0
        t0 = time.perf_counter()
        for _ in range(n):
            venv.step(actions)
        total = time.perf_counter() - t0
    finally:
        numba.set_num_threads(threads)
        for name, f in originals.items():
            setattr(eng, name, f)
    return max(0.0, 1.0 - spent[0] / total)


def bench_vector(env_id="vertex_env/Nematic-v1", nx=16, envs=(1, 8, 64), threads=2, steps=10,
                 repeats=3, progress=None, label=None):
    """``VectorRow`` per number of replicas (see the module docstring)."""
    import gymnasium as gym
    import numba

    import vertex_env.envs  # noqa: F401  (registers the ids)

    label = label or env_id.split("/")[-1]
    old = numba.get_num_threads()
    numba.set_num_threads(1)
    env = gym.make(env_id, nx=nx, ny=nx)
    env.reset(seed=0)
    _load_bank(env)
    step = _stepper(env)
    for _ in range(3):
        step()
    single = _median_rate(step, steps * 4, repeats, time.perf_counter)
    env.close()
    rows = []
    try:
        for b in envs:
            venv = gym.make_vec(env_id, int(b), vectorization_mode="vector_entry_point", nx=nx,
                                ny=nx)
            venv.reset(seed=0)
            bank = venv.unwrapped.engine.bank
            if bank is not None:
                bank.states  # noqa: B018  (see _load_bank)
            a = np.zeros(venv.action_space.shape, np.float32)
            s = _serial_fraction(venv, a, max(2, steps // 2))
            numba.set_num_threads(min(int(threads), numba.config.NUMBA_NUM_THREADS))
            venv.step(a)
            rate = b * _median_rate(lambda: venv.step(a), steps, repeats, time.perf_counter)
            numba.set_num_threads(1)
            row = VectorRow(label, nx, int(b), int(threads), rate, single, rate / single, s,
                            1.0 / (s + (1.0 - s) / 2.0))
            rows.append(row)
            venv.close()
            if progress is not None:
                progress(row)
    finally:
        numba.set_num_threads(old)
    return rows


def _table(head, rows):
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(out) + "\n"


def format_single(rows) -> str:
    head = ["env", "size", "dt", "env steps/s (cpu)", "simulation steps/s (cpu)",
            "env's own work", "reset (us)", "reset in env steps"]
    return _table(head, [[r.label, f"{r.nx}x{r.nx}", f"{r.dt:g}", f"{r.env_steps_per_s:,.0f}",
                          f"{r.sim_steps_per_s:,.0f}", f"{100 * r.own_work:.0f}%",
                          f"{r.reset_us:,.0f}", f"{r.reset_in_steps:.2f}"] for r in rows])


def format_vector(rows) -> str:
    head = ["env", "size", "envs B", "threads", "env steps/s (wall)",
            "single env, one core (wall)", "ratio", "serial fraction s (1 thread)",
            "Amdahl on 2 cores"]
    return _table(head, [[r.label, f"{r.nx}x{r.nx}", str(r.envs), str(r.threads),
                          f"{r.env_steps_per_s:,.0f}", f"{r.single_env_steps_per_s:,.0f}",
                          f"{r.ratio:.2f}", f"{r.serial_fraction:.3f}", f"{r.amdahl_2:.2f}"]
                         for r in rows])
