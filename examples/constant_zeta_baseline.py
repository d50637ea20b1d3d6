"""Uncontrolled baselines: every env episode driven by one constant zeta everywhere.

    python examples/constant_zeta_baseline.py [--seeds 8]

For Nematic-v1 (and NematicDirected-v1) and DefectPlacement-v1 at their defaults, and for a
few constant actions (0 = zeta -0.18, the scene's value; -1 = -0.36; +1 = 0, passive), prints
the mean over seeds of the episode return, of S (S_direction for the directed variant) at the
start, middle and end of the episode, and the DefectPlacement success fraction. A controller is
worth something when it beats these rows.
"""
import argparse

import gymnasium as gym
import numpy as np

import vertex_env.envs  # noqa: F401  (registers the ids)


def episode(env_id, seed, action_value, **kw):
    env = gym.make(env_id, **kw)
    _, info = env.reset(seed=seed)
    a = np.full(env.action_space.shape, action_value, np.float32)
    S, ret, succ = [info.get("S_direction", info["S"])], 0.0, []
    while True:
        _, r, term, trunc, info = env.step(a)
        ret += r
        S.append(info.get("S_direction", info["S"]))
        succ.append(info.get("is_success", False))
        if term or trunc:
            break
    return ret, np.array(S), float(np.mean(succ)), info


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--seeds", type=int, default=8)
    p.add_argument("--env", nargs="*", default=["vertex_env/Nematic-v1",
                                                "vertex_env/NematicDirected-v1",
                                                "vertex_env/DefectPlacement-v1"])
    args = p.parse_args()
    print("| env | action (zeta) | return | S(0) | S(T/2) | S(T) | success |")
    print("|---|---|---|---|---|---|---|")
    for env_id in args.env:
        for value, zeta in ((0.0, -0.18), (-1.0, -0.36), (1.0, 0.0)):
            rets, Ss, succ = [], [], []
            for seed in range(args.seeds):
                ret, S, sc, info = episode(env_id, seed, value)
                rets.append(ret)
                Ss.append(S)
                succ.append(sc)
            Ss = np.array(Ss)
            n = Ss.shape[1] - 1
            print(f"| {env_id.split('/')[1]} | {value:+.0f} ({zeta}) | {np.mean(rets):.2f} "
                  f"+- {np.std(rets):.2f} | {Ss[:, 0].mean():+.3f} | {Ss[:, n // 2].mean():+.3f} "
                  f"| {Ss[:, n].mean():+.3f} | "
                  f"{np.mean(succ):.2f} |" if "Defect" in env_id else
                  f"| {env_id.split('/')[1]} | {value:+.0f} ({zeta}) | {np.mean(rets):.2f} "
                  f"+- {np.std(rets):.2f} | {Ss[:, 0].mean():+.3f} | {Ss[:, n // 2].mean():+.3f} "
                  f"| {Ss[:, n].mean():+.3f} | - |", flush=True)


if __name__ == "__main__":
    main()
