"""Env steps per second of the vertex_env Gymnasium environments.

    python examples/benchmark_envs.py            # the full table (a few minutes)
    python examples/benchmark_envs.py --quick    # fewer steps, paper effects only

One env step = one control interval (1.0 time units = 20 integrator steps at dt = 0.05) plus
the observation and reward. Random actions (region mode), after a warm-up step (numba
compilation excluded). Two figures per row: steps per CPU-second of this process (what an idle
machine gives, robust to other jobs on a shared machine) and steps per wall-clock second. The
"sim only" rows are the bare ``Simulation.run(1.0)`` rate at constant zeta (the envs' dt), the
ceiling the env overhead is measured against. ``vertex-env bench --envs`` gives the CPU-clock
tables of ``vertex_env.envs.bench``. Printed as a Markdown table.
"""
import argparse
import os
import time

import gymnasium as gym
import numpy as np

import vertex_env
import vertex_env.envs  # noqa: F401  (registers the ids)

EFFECT_SETS = {
    "paper": ("area", "perimeter", "shape_tension", "t1"),
    "no t1": ("area", "perimeter", "shape_tension"),
    "passive": ("area", "perimeter"),
}


def timed(fn, n):
    c0, w0 = time.process_time(), time.perf_counter()
    for _ in range(n):
        fn()
    return n / (time.process_time() - c0), n / (time.perf_counter() - w0)


def env_rate(env_id, n, defects, effects, steps, render=False):
    kw = dict(nx=n, ny=n, effects=effects, max_episode_steps=10**6)
    if "Nematic" in env_id:
        kw["observe_defects"] = defects
    env = gym.make(env_id, render_mode="rgb_array" if render else None, **kw)
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    acts = [rng.uniform(-1, 1, env.action_space.shape).astype(np.float32)
            for _ in range(steps + 1)]
    env.step(acts[-1])
    it = iter(acts)

    def one():
        env.step(next(it))
        if render:
            env.render()

    out = timed(one, steps)
    env.close()
    return out


def sim_rate(n, effects, steps):
    sim = vertex_env.Simulation(vertex_env.Scene(nx=n, ny=n, effects=effects, dt=0.05))
    sim.run(1.0)
    return timed(lambda: sim.run(1.0), steps)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    steps = 15 if args.quick else 40
    sets = {"paper": EFFECT_SETS["paper"]} if args.quick else EFFECT_SETS
    print(f"load average at start: {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs\n")
    print("| what | cells | effects | defect finder | steps/s (CPU) | steps/s (wall) |")
    print("|---|---|---|---|---|---|")

    def row(what, n, name, finder, rates):
        print(f"| {what} | {n}x{n} | {name} | {finder} | {rates[0]:.0f} | {rates[1]:.0f} |",
              flush=True)

    for n in (16, 32):
        for name, effects in sets.items():
            row("sim only", n, name, "-", sim_rate(n, effects, steps))
            for defects in (False, True):
                row("Nematic-v1", n, name, "yes" if defects else "no",
                    env_rate("vertex_env/Nematic-v1", n, defects, effects, steps))
        row("DefectPlacement-v1", n, "paper", "yes",
            env_rate("vertex_env/DefectPlacement-v1", n, True, EFFECT_SETS["paper"], steps))
        row("Nematic-v1 + render()", n, "paper", "yes",
            env_rate("vertex_env/Nematic-v1", n, True, EFFECT_SETS["paper"], steps, True))


if __name__ == "__main__":
    main()
