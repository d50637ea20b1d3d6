"""The measurements behind the control suite's design (docs/control.md): what the actuator
(zeta in [-0.36, 0], 4 x 4 regions) can change within an episode of 50 time units.

    python scripts/control_probes.py authority   # uniform zeta: S and S_kappa after 40-50 steps
    python scripts/control_probes.py patch       # a contractile patch: S and S_kappa
    python scripts/control_probes.py oracle      # Disturbance-v1 with the patch known: the ceiling

Each prints one line per setting (means over start states of bank 1 or 0, as printed).
"""
from __future__ import annotations

import sys

import gymnasium as gym
import numpy as np

import vertex_env  # noqa: F401


def authority(seeds=range(8)):
    env = gym.make("vertex_env/Nematic-v1", regions=(1, 1), crossings="collapse")
    for a in (-1.0, -0.5, 0.0, 0.5, 1.0):
        sk, s, fails = [], [], 0
        for seed in seeds:
            env.reset(seed=seed, options={"start_index": seed})
            tr = []
            for _ in range(50):
                _, _, term, _, info = env.step(np.full((1, 1), a, np.float32))
                tr.append((info["S"], info["S_kappa"]))
                if term:
                    fails += 1
                    break
            s.append(np.mean([x[0] for x in tr[-10:]]))
            sk.append(np.mean([x[1] for x in tr[-10:]]))
        print(f"uniform a = {a:+.1f} (zeta = {-0.18 * (1 - a):+.3f}): S = {np.mean(s):.3f}, "
              f"S_kappa = {np.mean(sk):.3f} (sd over starts {np.std(sk):.3f}), failed {fails}")


def _patch_run(offset, compensate, seeds):
    env = gym.make("vertex_env/Disturbance-v1", onset=(0, 1), patch_offset=offset,
                   bank_seed=1).unwrapped
    s, sk = [], []
    for seed in seeds:
        env.reset(seed=seed)
        for k in range(40):
            p, a = env.engine.params[0]["patches"][0], np.zeros(16)
            if compensate and p["cells"] is not None:
                a[np.unique(env.region_of_cell[p["cells"]])] = 1.0
            _, _, term, _, info = env.step(a.reshape(4, 4).astype(np.float32))
            if k >= 10:
                s.append(info["S"])
                sk.append(info["S_kappa"])
            if term:
                break
    return np.mean(s), np.mean(sk)


def patch(seeds=range(8)):
    for off, comp in ((0.0, False), (-0.18, False), (-0.18, True), (-0.36, False),
                      (-0.36, True)):
        s, sk = _patch_run(off, comp, seeds)
        print(f"patch offset {off:+.2f} {'compensated' if comp else 'left alone '}: "
              f"S = {s:.3f}, S_kappa = {sk:.3f} (steps 10-40)")


def oracle(seeds=range(20), delays=(0, 3)):
    from agents.baselines import EnvSpec, Policy
    from agents.evaluation import make_env, run_episode

    env = make_env("vertex_env/Disturbance-v1", {"bank_seed": 0})

    class Oracle(Policy):
        def __init__(self, spec, delay):
            super().__init__(spec)
            self.delay, self.n = delay, 0

        def reset(self, seed=None):
            self.n = 0

        def act(self, observation):
            eng = env.unwrapped.engine
            p, a = eng.params[0]["patches"][0], np.ones(16)
            if p["cells"] is not None and self.n >= p["onset"] + self.delay:
                a[np.unique(env.unwrapped.region_of_cell[p["cells"]])] = -1.0
            self.n += 1
            return a.reshape(4, 4).astype(np.float32)

    for d in delays:
        eps = [run_episode(env, Oracle(EnvSpec.of(env), d), s) for s in seeds]
        r = np.array([e["return"] for e in eps])
        print(f"oracle guard, {d} steps after the onset: return {r.mean():.2f} "
              f"(sd {r.std():.2f}), failed {np.mean([e['failed'] for e in eps]):.2f}")


if __name__ == "__main__":
    {"authority": authority, "patch": patch, "oracle": oracle}[sys.argv[1]]()
