"""Train a stable-baselines3 agent on a vertex_env task, then evaluate it against the baselines.

    python train.py --env vertex_env/Nematic-v0 --algo ppo --timesteps 100000 --n-envs 2 \
        --seed 0 --out runs/nematic-ppo --nx 12 --ny 12 --episode-steps 50
    python train.py ... --algo sac                       # SAC instead of PPO
    python train.py ... --marl                           # PettingZoo route: one agent per region,
                                                         # one shared policy (parameter sharing)
    python train.py ... --resume runs/nematic-ppo/checkpoints/ppo_40000_steps.zip

Single-agent route: ``n-envs`` Gymnasium envs in subprocesses (``SubprocVecEnv``; ``--dummy``
keeps them in process), each in ``Monitor``. Multi-agent route (``--marl``): ``n-envs`` copies of
``vertex_env.marl.parallel_env`` with one SB3 slot per agent (``vertex_env.marl.sb3``); timesteps
then count agent steps (one env step = n_agents timesteps). Observations are flat in both routes
(``MlpPolicy``).

Writes into ``--out`` (see ``agents.training``): ``run_config.json``, ``model.zip``,
``checkpoints/``, ``tb/`` (TensorBoard), ``monitor/``, ``episodes.csv``, and at the end (unless
``--eval-episodes 0``) ``evaluation.md`` / ``.csv`` / ``.png`` / ``.json`` (the model against the
constant, random and feedback baselines on ``--eval-episodes`` seeds from ``--eval-seed``) and
``learning_curve.png``. ``--resume PATH`` continues from a checkpoint until ``--timesteps`` in
total (the step count is kept; SAC's replay buffer is reloaded when it was saved beside it).

Task options: ``--nx``, ``--ny``, ``--episode-steps``, ``--env-kwargs '{"regions": [4, 4]}'``
(JSON, any option of the env); ``--reward-mode`` / ``--window`` for the multi-agent route.
Algorithm options: ``--learning-rate``, ``--n-steps``, ``--batch-size``, ``--hyperparams`` (JSON
of further keyword arguments of the SB3 class, e.g. ``{"ent_coef": 0.01}``).
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ALGOS = ("ppo", "sac")


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--env", default="vertex_env/Nematic-v0", help="Gymnasium id of the task")
    p.add_argument("--algo", default="ppo", choices=ALGOS)
    p.add_argument("--timesteps", type=int, default=100_000, help="total SB3 timesteps")
    p.add_argument("--n-envs", type=int, default=2, help="env copies (subprocesses)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", required=True, help="run folder")
    p.add_argument("--marl", action="store_true", help="PettingZoo route, parameter sharing")
    p.add_argument("--reward-mode", default="shared", choices=("shared", "local"),
                   help="multi-agent reward (default shared)")
    p.add_argument("--window", type=int, default=None, help="multi-agent window (bins)")
    p.add_argument("--nx", type=int)
    p.add_argument("--ny", type=int)
    p.add_argument("--episode-steps", type=int)
    p.add_argument("--env-kwargs", default="{}", help="JSON dict of further env options")
    p.add_argument("--learning-rate", type=float)
    p.add_argument("--n-steps", type=int, help="PPO: steps per env per update")
    p.add_argument("--batch-size", type=int)
    p.add_argument("--hyperparams", default="{}", help="JSON dict of SB3 keyword arguments")
    p.add_argument("--net-arch", type=int, nargs="*", default=[64, 64])
    p.add_argument("--checkpoint-freq", type=int, default=10_000, help="timesteps between "
                   "checkpoints")
    p.add_argument("--resume", default=None, metavar="PATH", help="checkpoint (.zip) to resume")
    p.add_argument("--eval-episodes", type=int, default=10, help="seeds of the final evaluation "
                   "(0: no evaluation)")
    p.add_argument("--eval-seed", type=int, default=1000, help="first evaluation seed")
    p.add_argument("--dummy", action="store_true", help="DummyVecEnv (in process; tests)")
    p.add_argument("--device", default="cpu")
    p.add_argument("--torch-threads", type=int, default=1)
    p.add_argument("--verbose", type=int, default=0)
    return p.parse_args(argv)


def env_options(a) -> dict:
    kw = json.loads(a.env_kwargs)
    if not isinstance(kw, dict):
        raise SystemExit("--env-kwargs must be a JSON object")
    for key, v in (("nx", a.nx), ("ny", a.ny), ("episode_steps", a.episode_steps)):
        if v is not None:
            kw[key] = v
    if not a.marl:
        kw["flat"] = True
    return kw


def algo_kwargs(a, n_slots) -> dict:
    kw = {"policy_kwargs": {"net_arch": list(a.net_arch)}}
    if a.algo == "ppo":
        kw["n_steps"] = a.n_steps or 256
        kw["batch_size"] = a.batch_size or 64
        if (kw["n_steps"] * n_slots) % kw["batch_size"]:
            kw["batch_size"] = kw["n_steps"] * n_slots  # SB3 wants whole mini-batches
    else:
        kw["batch_size"] = a.batch_size or 256
        kw["learning_starts"] = 500
        kw["buffer_size"] = 100_000
    if a.learning_rate is not None:
        kw["learning_rate"] = a.learning_rate
    extra = json.loads(a.hyperparams)
    if "policy_kwargs" in extra:
        kw["policy_kwargs"].update(extra.pop("policy_kwargs"))
    kw.update(extra)
    return kw


def main(argv=None) -> dict:
    a = parse_args(argv)
    import torch

    torch.set_num_threads(max(1, a.torch_threads))
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback

    from agents import evaluation as ev
    from agents import training

    cls = {"ppo": PPO, "sac": SAC}[a.algo]
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    kw = env_options(a)
    marl_kwargs = {"reward_mode": a.reward_mode}
    if a.window is not None:
        marl_kwargs["window"] = a.window
    record = {"argv": list(sys.argv[1:] if argv is None else argv), "env": a.env,
              "algo": a.algo, "env_kwargs": kw, "marl": a.marl,
              "marl_kwargs": {**marl_kwargs, "flat": True} if a.marl else {}}
    (out / "run_config.json").write_text(json.dumps(record, indent=2))

    segment = "resume" + time.strftime("%Y%m%d-%H%M%S") if a.resume else "run"
    venv = training.make_vec_env(a.env, kw, a.n_envs, a.seed, a.marl, marl_kwargs,
                                 subprocess=not a.dummy, monitor_dir=out / "monitor",
                                 monitor_tag=segment)
    n_agents = venv.num_envs // a.n_envs  # slots per env copy
    t0 = time.perf_counter()
    if a.resume:
        model = cls.load(a.resume, env=venv, device=a.device, tensorboard_log=str(out / "tb"))
        buffer = Path(a.resume).with_name(Path(a.resume).name.replace(
            f"{a.algo}_", f"{a.algo}_replay_buffer_").replace(".zip", ".pkl"))
        if a.algo == "sac" and buffer.exists():
            model.load_replay_buffer(buffer)
        remaining = max(0, a.timesteps - model.num_timesteps)
        reset = False
    else:
        model = cls("MlpPolicy", venv, seed=a.seed, device=a.device, verbose=a.verbose,
                    tensorboard_log=str(out / "tb"), **algo_kwargs(a, venv.num_envs))
        remaining = a.timesteps
        reset = True
    callbacks = CallbackList([
        CheckpointCallback(max(1, a.checkpoint_freq // venv.num_envs), str(out / "checkpoints"),
                           name_prefix=a.algo, save_replay_buffer=a.algo == "sac"),
        training.EpisodeLog(out / "episodes.csv"),
    ])
    if remaining > 0:
        model.learn(remaining, callback=callbacks, reset_num_timesteps=reset,
                    tb_log_name=a.algo, progress_bar=False)
    train_seconds = time.perf_counter() - t0
    model_path = out / "model.zip"
    model.save(model_path)
    venv.close()
    result = {"model": model_path, "timesteps": int(model.num_timesteps),
              "train_seconds": train_seconds, "out": out}

    if a.eval_episodes > 0:
        t1 = time.perf_counter()
        seeds = range(a.eval_seed, a.eval_seed + a.eval_episodes)
        name = a.algo + (" (marl)" if a.marl else "")
        policies = {name: ev.sb3_policy(model, name),
                    "constant": "constant", "random": "random", "feedback": "feedback"}
        results = ev.compare(policies, a.env, kw, seeds, a.marl, record["marl_kwargs"],
                             progress=print if a.verbose else None)
        title = f"{a.env} {a.algo}{' marl' if a.marl else ''} {model.num_timesteps} steps"
        paths = ev.write_report(results, out, title,
                                meta={**record, "timesteps": int(model.num_timesteps),
                                      "train_seconds": train_seconds})
        baselines = {r.policy: r.summary["return"] for r in results}
        per_step = n_agents if a.marl else 1
        curve_baselines = baselines if (not a.marl or a.reward_mode == "shared") else {}
        paths["curve"] = training.plot_learning_curve(out / "episodes.csv",
                                                      out / "learning_curve.png",
                                                      curve_baselines, title,
                                                      agents_per_step=per_step)
        result.update(results=results, paths=paths, eval_seconds=time.perf_counter() - t1)
        print(ev.markdown_table(results))
    print(f"trained {model.num_timesteps} timesteps in {train_seconds:.0f} s; model {model_path}")
    return result


if __name__ == "__main__":
    main()
