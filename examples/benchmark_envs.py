"""Env steps per second of the vertex_env Gymnasium environments.

    python examples/benchmark_envs.py            # the table of the README (a few minutes)
    python examples/benchmark_envs.py --quick    # fewer steps

Each row: one env id, tissue size, with or without the defect finder, one effect set; the
figure is control steps per second (one step = control_interval = 1.0 time units = 100
integrator steps at dt = 0.01) with random actions, after one warm-up episode (numba
compilation excluded). Printed as a Markdown table.
"""
import argparse
import time

import gymnasium as gym
import numpy as np

import vertex_env  # noqa: F401  (registers the ids)

EFFECT_SETS = {
    "paper (area, perimeter, shape_tension, t1)": ("area", "perimeter", "shape_tension", "t1"),
    "no t1": ("area", "perimeter", "shape_tension"),
    "passive (area, perimeter)": ("area", "perimeter"),
}


def steps_per_second(env_id, n, defects, effects, steps, render=False):
    kw = dict(nx=n, ny=n, effects=effects, episode_steps=steps)
    if env_id.endswith("Nematic-v0"):
        kw["observe_defects"] = defects
    env = gym.make(env_id, render_mode="rgb_array" if render else None, **kw)
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    env.step(env.action_space.sample())  # compile / warm caches
    if render:
        env.render()
    env.reset(seed=1)
    t0 = time.perf_counter()
    done = 0
    for _ in range(steps):
        a = rng.uniform(-1, 1, env.action_space.shape).astype(np.float32)
        _, _, term, trunc, _ = env.step(a)
        if render:
            env.render()
        done += 1
        if term or trunc:
            break
    dt = time.perf_counter() - t0
    env.close()
    return done / dt


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    steps = 20 if args.quick else 50
    print("| env | cells | defect finder | effects | env steps/s |")
    print("|---|---|---|---|---|")
    for n in (16, 32):
        for name, effects in EFFECT_SETS.items():
            for defects in (True, False):
                sps = steps_per_second("vertex_env/Nematic-v0", n, defects, effects, steps)
                print(f"| Nematic-v0 | {n}x{n} | {'yes' if defects else 'no'} | {name} | "
                      f"{sps:.0f} |", flush=True)
        sps = steps_per_second("vertex_env/DefectPlacement-v0", n, True, EFFECT_SETS[
            "paper (area, perimeter, shape_tension, t1)"], steps)
        print(f"| DefectPlacement-v0 | {n}x{n} | yes | paper | {sps:.0f} |", flush=True)
        sps = steps_per_second("vertex_env/Nematic-v0", n, True, EFFECT_SETS[
            "paper (area, perimeter, shape_tension, t1)"], steps, render=True)
        print(f"| Nematic-v0 + render('rgb_array') | {n}x{n} | yes | paper | {sps:.0f} |",
              flush=True)


if __name__ == "__main__":
    main()
