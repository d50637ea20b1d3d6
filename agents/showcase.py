"""What a trained controller is shown with: learning curves over its training seeds, a
side-by-side GIF of a controlled and an uncontrolled episode from the same start state, and the
committed model folder.

    python -m agents.showcase curves runs/dist/ppo --out models/disturbance/learning_curves.png
    python -m agents.showcase gif models/disturbance --controller feedback --seed 3000 \
        --out models/disturbance/feedback_vs_uncontrolled.gif   # or a model folder
    python -m agents.showcase gif models/global_order --controller feedback --bank-seed 3 \
        --seed 0 --start-index 0 --every 20 --width 240 \
        --out models/global_order/feedback_vs_uncontrolled.gif
    python -m agents.showcase collect runs/dist/ppo/seed0 models/disturbance/seed0
    python -m agents.showcase response models/disturbance/seed0 --seeds 3000-3029
"""
from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

import numpy as np


def learning_curves(run_dirs, path, title=None):
    """Mean validation return (``evaluations.npz`` of SB3's ``EvalCallback``) against
    timesteps, one line per training seed, with the seeds' mean (PNG)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    missing = [str(d) for d in run_dirs if not (Path(d) / "evaluations.npz").exists()]
    if missing or not run_dirs:
        raise SystemExit(f"no validation log (evaluations.npz) in {', '.join(missing)}: "
                         "trained with --eval-freq 0?")
    marl = [json.loads(c.read_text()).get("marl", False) for c in
            (Path(d) / "run_config.json" for d in run_dirs) if c.exists()]
    fig, ax = plt.subplots(figsize=(5.0, 3.4))
    curves = []
    for d in run_dirs:
        data = np.load(Path(d) / "evaluations.npz")
        t, r = data["timesteps"], data["results"].mean(axis=1)
        curves.append((t, r))
        ax.plot(t, r, "-o", ms=3, lw=1, alpha=0.7, label=Path(d).name)
    n = min(len(t) for t, _ in curves)
    same_steps = all(np.array_equal(t[:n], curves[0][0][:n]) for t, _ in curves)
    if len(curves) > 1 and n and same_steps:  # (runs resumed from different steps: no mean)
        ax.plot(curves[0][0][:n], np.mean([r[:n] for _, r in curves], axis=0), "k-", lw=2,
                label="mean over seeds")
    ax.ticklabel_format(axis="x", style="sci", scilimits=(0, 0))
    ax.set_xlabel("agent steps (SB3 timesteps: environment steps x agents)" if any(marl)
                  else "environment steps (SB3 timesteps)")
    ax.set_ylabel("mean validation return")
    if title:
        ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return Path(path)


def side_by_side_gif(env_id, env_kwargs, left, right, seed, path, fps=6, labels=("", ""),
                     marl_kwargs=(None, None), every=1, reset_options=None):
    """Run ``left`` and ``right`` (functions env -> Policy) from ``reset(seed=seed)`` (the same
    start state and task draws; ``reset_options`` such as ``{"start_index": k}``) and write
    their frames side by side (imageio GIF), each panel titled with its label (default: the
    policy's name), the time and the running return, under one colour bar of zeta; the
    frames mark the defects by charge (``vertex_env.envs.render``). ``every``: keep one frame
    in so many steps. ``marl_kwargs``: per side, the multi-agent env's options for a
    multi-agent policy (None: the single-agent env)."""
    import imageio.v2 as imageio

    from .rollouts import make_env, policy_step

    envs = [make_env(env_id, {**env_kwargs, "render_mode": "rgb_array"}, marl=m is not None,
                     marl_kwargs=m) for m in marl_kwargs]
    try:
        pols = [make(e) for make, e in zip((left, right), envs)]
        names = [lab or getattr(p, "name", "policy") for lab, p in zip(labels, pols)]
        task = [e.task if hasattr(e, "possible_agents") else e.unwrapped for e in envs]
        zeta_range = tuple(task[0].config["zeta_range"])
        obs = []
        for e, p in zip(envs, pols):
            p.reset(seed)
            obs.append(e.reset(seed=seed, options=reset_options)[0])
        returns = [0.0, 0.0]
        start = [t.sim.t for t in task]  # the bank states carry their warm-up's time

        def titles():
            return [f"{n}\nt = {t.sim.t - t0:.0f}, return {r:+.3f}"
                    for n, t, t0, r in zip(names, task, start, returns)]

        frames, alive, n = [], [True, True], 0
        last = [e.render() for e in envs]
        frames.append(_panels(last, titles(), zeta_range))
        while any(alive):
            for k, (e, p) in enumerate(zip(envs, pols)):
                if not alive[k]:
                    continue
                _, obs[k], reward, done, _ = policy_step(e, p, obs[k])
                returns[k] += reward
                last[k] = e.render()
                alive[k] = not done
            n += 1
            if n % every == 0 or not any(alive):
                frames.append(_panels(last, titles(), zeta_range))
        imageio.mimsave(path, frames, duration=1.0 / fps, loop=0)
    finally:
        for e in envs:
            e.close()
    return Path(path)


# the layout of a GIF frame in pixels: margin, gap between the panels, title band, key band,
# colour-bar band; each panel is its frame at one pixel per pixel (``panel_boxes``)
MARGIN, GAP, TITLE, KEY, BAR = 8, 8, 40, 22, 90


def panel_boxes(h, w):
    """(rows, cols) slices of the two panels in a frame of ``_panels`` for h x w frames."""
    rows = slice(TITLE, TITLE + h)
    return [(rows, slice(MARGIN + k * (w + GAP), MARGIN + k * (w + GAP) + w)) for k in range(2)]


def _panels(frames, titles, zeta_range):
    """Two frames side by side with their titles and one colour bar of zeta (RGB array); each
    frame is copied pixel for pixel into its panel (``panel_boxes``)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap, Normalize

    from vertex_env.envs.render import PALETTE

    h = max(f.shape[0] for f in frames)
    w = max(f.shape[1] for f in frames)
    W, H = 2 * MARGIN + 2 * w + GAP + BAR, TITLE + h + KEY
    fig = plt.figure(figsize=(W / 100, H / 100), dpi=100)
    for k, title in enumerate(titles):
        x = MARGIN + k * (w + GAP) + w / 2
        fig.text(x / W, 1 - 4 / H, title, ha="center", va="top", fontsize=8, family="monospace")
    fig.text(MARGIN / W, 5 / H, "defects: blue ring +1 (dot: vortex), blue square other "
             "positive charge, green triangle negative charge", fontsize=7)
    cax = fig.add_axes([(2 * MARGIN + 2 * w + GAP + 12) / W, (KEY + 0.1 * h) / H, 14 / W,
                        0.8 * h / H])
    lo, hi = zeta_range
    # the frames colour the passive end (hi) pale and the active end (lo) dark
    cmap = ListedColormap(PALETTE[::-1] / 255.0)
    sm = plt.cm.ScalarMappable(norm=Normalize(lo, hi), cmap=cmap)
    fig.colorbar(sm, cax=cax).set_label("zeta", fontsize=8)
    cax.tick_params(labelsize=7)
    fig.canvas.draw()
    img = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
    plt.close(fig)
    for (rows, cols), f in zip(panel_boxes(h, w), frames):  # the frames, exactly
        img[rows, cols] = 255
        img[rows.start:rows.start + f.shape[0], cols.start:cols.start + f.shape[1]] = f
    return img


def patch_response(make_policy, env_kwargs, seeds, window=8, env_id="vertex_env/Disturbance-v1",
                   marl_kwargs=None):
    """Does a Disturbance-v1 controller use the state? For each seed, the same start state and
    draws with and without the patch: the mean action over the regions holding the patch's
    cells minus that over the other regions, in the ``window`` steps after the onset. A policy
    that ignores the tissue gives the same number in both runs. With several patches
    (TwoDisturbances-v1) it is the first to appear, and the window ends where the next one
    appears. ``marl_kwargs``: a multi-agent policy, run on the parallel env (one action per
    agent = region). Returns per-seed rows ``(seed, with_patch, without_patch)`` (NaN where the
    window is empty: the episode ended, or the next patch came on the same step)."""
    from vertex_env.envs.disturbance import patch_cells

    from .rollouts import make_env, policy_step

    marl = marl_kwargs is not None
    rows = []
    for seed in seeds:
        out = []
        for disturbance in (True, False):
            env = make_env(env_id, {**env_kwargs, "disturbance": disturbance}, marl=marl,
                           marl_kwargs=marl_kwargs)
            task = env.task if marl else env.unwrapped
            try:
                pol = make_policy(env)
                pol.reset(seed)
                obs, _ = env.reset(seed=seed)
                eng = task.engine
                patches = sorted(eng.params[0]["patches"], key=lambda q: q["onset"])
                onset, centre = patches[0]["onset"], patches[0]["centre"]
                stop = min([onset + window] + [q["onset"] for q in patches[1:]])
                acts, n, done = [], 0, False
                while not done and n < stop:
                    if n == onset:  # the patch: the cells near the centre at the onset
                        cells = patch_cells(task.sim, eng.geoms[0], centre,
                                            task.config["patch_radius"])
                        regions = np.unique(task.region_of_cell[cells])
                    a, obs, _, done, _ = policy_step(env, pol, obs)
                    if n > onset:
                        acts.append(a.astype(float))
                    n += 1
            finally:
                env.close()
            if not acts:
                out.append(float("nan"))
                continue
            acts = np.array(acts)
            inside = np.zeros(acts.shape[1], bool)
            inside[regions] = True
            out.append(float(acts[:, inside].mean() - acts[:, ~inside].mean()))
        rows.append((int(seed), out[0], out[1]))
    return rows


MODEL_FILES = ("best_model.zip", "best_vecnormalize.pkl", "run_config.json", "evaluations.npz")


def collect(run_dir, dest):
    """Copy what a trained seed is evaluated from into ``dest`` (``models/<task>/seed<k>``):
    the best model, its normalisation statistics, the config, the learning curve, and a
    ``retrain.txt`` with the command that retrains it."""
    run_dir, dest = Path(run_dir), Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    for name in MODEL_FILES:
        shutil.copy2(run_dir / name, dest / name)
    cfg = json.loads((run_dir / "run_config.json").read_text())
    seed = cfg.get("seed", run_dir.name.removeprefix("seed"))
    reached = int(np.load(run_dir / "evaluations.npz")["timesteps"][-1])
    argv = list(cfg.get("argv", []))
    if "--out" in argv:
        argv[argv.index("--out") + 1] = "runs/retrain"
    (dest / "retrain.txt").write_text(
        f"# seed {seed}: the command it was trained with (--out changed); it reached {reached} "
        f"timesteps at its last validation (the run asked {cfg['timesteps']}; runs stopped "
        f"early were stopped by hand). The model kept is the best on the validation seeds.\n"
        f"python train.py {' '.join(argv)}\n")
    return dest


def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m agents.showcase",
                                description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("curves")
    c.add_argument("runs", help="folder of seed<k> run folders")
    c.add_argument("--out", required=True)
    g = sub.add_parser("gif")
    g.add_argument("model", help="a model folder (models/<task>/<run>/seed<k>), or a task "
                                 "folder with references.json and --controller feedback")
    g.add_argument("--controller", choices=("model", "feedback"), default="model")
    g.add_argument("--seed", type=int, default=3000)
    g.add_argument("--bank-seed", type=int, default=2)
    g.add_argument("--start-index", type=int, default=None,
                   help="start from this bank state (the tasks tested on bank states)")
    g.add_argument("--every", type=int, default=1, help="one frame in so many steps")
    g.add_argument("--width", type=int, default=None, help="pixels of a panel (render_width)")
    g.add_argument("--out", required=True)
    r = sub.add_parser("response", help="Disturbance-v1: does the model react to the patch?")
    r.add_argument("model")
    r.add_argument("--seeds", default="3000-3029")
    r.add_argument("--bank-seed", type=int, default=2)
    r.add_argument("--out", default=None, help="CSV of the per-seed rows")
    r.add_argument("--env", default=None, help="the task (default: the one it was trained on)")
    k = sub.add_parser("collect")
    k.add_argument("run")
    k.add_argument("dest")
    a = p.parse_args(argv)
    if a.cmd == "curves":
        dirs = sorted(Path(a.runs).glob("seed*"))
        print(learning_curves(dirs, a.out, Path(a.runs).name))
    elif a.cmd == "collect":
        print(collect(a.run, a.dest))
    elif a.cmd == "response":
        from vertex_env.stats import paired_difference_ci

        from .loading import load_run, sb3_policy
        from .rollouts import parse_seeds

        model, norm, file = load_run(a.model)
        run = json.loads(file.with_name("run_config.json").read_text())
        kw = {**run["env_kwargs"], "bank_seed": a.bank_seed}
        marl_kwargs = run["marl_kwargs"] if run.get("marl") else None
        rows = patch_response(sb3_policy(model, "ppo", normalizer=norm), kw, parse_seeds(a.seeds),
                              env_id=a.env or run["env"], marl_kwargs=marl_kwargs)
        full = [r for r in rows if np.isfinite(r[1]) and np.isfinite(r[2])]
        iv = paired_difference_ci([r[1] for r in full], [r[2] for r in full])
        print(f"patch regions minus the others, mean action over the 8 steps after the onset: "
              f"with the patch minus without = {iv.estimate:.3f} [{iv.low:.3f}, {iv.high:.3f}] "
              f"({iv.n} seeds; {len(rows) - len(full)} with an empty window)")
        if a.out:
            import csv

            with open(a.out, "w", newline="") as f:
                w = csv.writer(f)
                w.writerow(["seed", "with_patch", "without_patch"])
                w.writerows(rows)
    else:
        from .baselines import ConstantZeta, EnvSpec
        from .controllers import reference_policies
        from .loading import load_run, sb3_policy

        sides = (None, None)
        if a.controller == "feedback":
            refs = json.loads((Path(a.model) / "references.json").read_text())
            env_id, kw = refs["task"], {"bank_seed": a.bank_seed}
            left = reference_policies(Path(a.model) / "references.json")["feedback"]
        else:
            model, norm, file = load_run(a.model)
            run = json.loads(file.with_name("run_config.json").read_text())
            env_id, kw = run["env"], {**run["env_kwargs"], "bank_seed": a.bank_seed}
            left = sb3_policy(model, "ppo", normalizer=norm)
            if run.get("marl"):
                sides = ({"flat": True, **run["marl_kwargs"]}, None)
        opts = None if a.start_index is None else {"start_index": a.start_index}
        if a.width is not None:
            kw["render_width"] = a.width
        print(side_by_side_gif(env_id, kw, left, lambda env: ConstantZeta(EnvSpec.of(env)),
                               a.seed, a.out, marl_kwargs=sides, every=a.every,
                               reset_options=opts,
                               labels=(a.controller, "uncontrolled (zeta = -0.18)")))


if __name__ == "__main__":
    main()
