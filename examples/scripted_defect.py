"""Drive ``vertex_env/DefectPlacement-v1`` with a hand-written zeta pattern and save a GIF.

A 24 x 24 tissue (p0 = 3.2). The pattern: a disk of strong activity (zeta = -0.36, action -1)
of radius ``--radius`` around the target, passive tissue (zeta = 0, action +1) outside. At the
border between active and passive tissue the directors of the active cells turn tangential to
the border, so the disk tends to wrap its directors around the centre: a +1 vortex near the
target. The per-cell
action mode is used, and the disk is recomputed every step from the cells' current centres,
so it stays fixed in space while the cells flow.

It is a nudge, not a recipe: on the removed -v0 env (dt = 0.01, fresh lattices at reset) over
6 seeds (``--evaluate 6``) a +1 defect sat within 2 length units of the target during 30% of
the steps 30..100 with the disk, 9% with uniform zeta = -0.18, with a large spread between
seeds (0.03 to 0.7); not measured again on -v1. On smaller boxes (16 x 16) +1 defects
are common everywhere and the pattern makes no difference; finding better ones is the task.

    python examples/scripted_defect.py                      # writes scripted_defect.gif
    python examples/scripted_defect.py --out run.gif --target 0.3 0.6 --seed 4
    python examples/scripted_defect.py --evaluate 8         # pattern vs uniform zeta, no GIF

The GIF shows cells coloured by activity (dark red = active), black directors, blue rings for
+1 defects (with a dot: vortex), green triangles for negative charges, the target as a magenta
cross. Every step prints the distance from the target to the nearest +1 defect.
"""
import argparse

import gymnasium as gym
import numpy as np

import vertex_env.envs  # noqa: F401  (registers the ids)


def disk_action(env, radius):
    """Per-cell action: -1 (most active) for cells within ``radius`` of the target, else +1."""
    u = env.unwrapped
    box = u.sim.box
    d = np.mod(u.sim.geometry().centre, box) - u.episode_parameters["target"]
    d -= box * np.round(d / box)
    inside = np.hypot(d[:, 0], d[:, 1]) < radius
    return np.where(inside, -1.0, 1.0).astype(np.float32)


def run(seed, target, radius, steps, size, pattern=True, frames=None, verbose=False):
    env = gym.make("vertex_env/DefectPlacement-v1", action_mode="cells", target=target,
                   nx=size, ny=size, max_episode_steps=steps,
                   render_mode="rgb_array" if frames is not None else None)
    obs, info = env.reset(seed=seed)
    if frames is not None:
        frames.append(env.render())
    u = env.unwrapped
    uniform = np.full(env.action_space.shape, u.zeta_map.normalised(u.sim.scene.zeta),
                      np.float32)
    total, near = 0.0, []
    for k in range(steps):
        action = disk_action(env, radius) if pattern else uniform
        obs, reward, terminated, truncated, info = env.step(action)
        total += reward
        near.append(info["target_distance"])
        if frames is not None:
            frames.append(env.render())
        if verbose:
            print(f"step {k + 1:3d}  t = {info['t']:6.1f}  nearest +1 at "
                  f"{info['target_distance']:5.2f}  defects {info['defect_count']:2d}  "
                  f"S = {info['S']:+.3f}  reward {reward:+.3f}")
        if terminated or truncated:
            if info["failure"]:
                print("numerical failure:", info["failure_message"])
            break
    env.close()
    return total, np.array(near)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", default="scripted_defect.gif")
    parser.add_argument("--target", type=float, nargs=2, default=(0.5, 0.5),
                        help="target position as fractions of the box (default: the centre)")
    parser.add_argument("--size", type=int, default=24, help="cells along x and y (even)")
    parser.add_argument("--radius", type=float, default=5.0)
    parser.add_argument("--steps", type=int, default=100)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--fps", type=float, default=10.0)
    parser.add_argument("--evaluate", type=int, default=0, metavar="N",
                        help="compare the pattern with uniform zeta over N seeds instead")
    args = parser.parse_args()
    target = tuple(args.target)

    if args.evaluate:
        print("policy    mean return   fraction of steps 30..end with a +1 within 2 of target")
        for pattern in (True, False):
            returns, hits = [], []
            for seed in range(args.evaluate):
                ret, near = run(seed, target, args.radius, args.steps, args.size, pattern)
                returns.append(ret)
                hits.append(np.mean(near[30:] <= 2.0))
            name = "disk" if pattern else "uniform"
            print(f"{name:8s}  {np.mean(returns):11.2f}   {np.mean(hits):.2f} "
                  f"(per seed: {np.round(hits, 2).tolist()})")
        return

    import imageio.v2 as imageio

    frames = []
    ret, near = run(args.seed, target, args.radius, args.steps, args.size, True, frames,
                    verbose=True)
    imageio.mimsave(args.out, frames, duration=1.0 / args.fps, loop=0)
    print(f"return {ret:.2f}; a +1 defect within 2 of the target in "
          f"{np.mean(near <= 2.0):.0%} of the steps; {len(frames)} frames -> {args.out}")


if __name__ == "__main__":
    main()
