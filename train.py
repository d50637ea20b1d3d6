"""Train stable-baselines3 agents on a vertex_env task, one or several seeds, then test them.

    python train.py --env vertex_env/Nematic-v1 --algo ppo --seeds 0,1,2 --out runs/nematic
    python train.py ... --timesteps 50000 --n-envs 16     # override the YAML's values
    python train.py ... --hyperparams '{"learning_rate": 1e-4, "policy_kwargs": {"net_arch": [32]}}'
    python train.py ... --marl                            # PettingZoo route, parameter sharing
    python train.py ... --resume runs/nematic/seed0/checkpoints/ppo_40000_steps.zip
    python train.py ... --resume DIR/model.zip --n-steps 512  # continue with other PPO settings

Hyperparameters come from ``agents/hyperparams/<algo>.yml`` (rl-baselines3-zoo format: one
entry per task id; ``--hyperparams-file`` another file, ``--hyperparams`` JSON overrides).

The training env is one native vector env of ``n_envs`` replicas
(``vertex_env.envs.sb3.SB3VecEnv``; the multi-agent route: ``n_envs`` parallel envs in processes,
or with ``--vec dummy`` in this one); every route is in ``VecMonitor`` and, with ``normalize``,
``VecNormalize`` (statistics saved beside every model). During training an ``EvalCallback``
plays ``--val-episodes`` validation episodes every ``--eval-freq`` timesteps (start states
from bank 1, the same episodes at every evaluation; in the multi-agent route
``agents.training.HarnessValidation`` plays them through the evaluation harness, the start model
included) and keeps the best model. At the end the
best model (with its statistics) and the baselines are tested on ``--eval-episodes`` seeds from
``--eval-seed`` (start states from bank 2). Each seed writes ``--out/seed<k>`` (see
``agents.training``); with several seeds ``--out/seeds.md`` sums them up.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ALGOS = ("ppo", "sac")
# what a resumed model may change (``--hyperparams``, ``--n-steps``, ``--batch-size``,
# ``--learning-rate``)
RESUME_OVERRIDES = ("learning_rate", "n_steps", "batch_size", "n_epochs", "ent_coef", "clip_range",
                    "gamma", "gae_lambda", "target_kl")


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--env", default="vertex_env/Nematic-v1", help="Gymnasium id of the task")
    p.add_argument("--algo", default="ppo", choices=ALGOS)
    p.add_argument("--seeds", default=None, help="training seeds, e.g. 0,1,2 (one run each)")
    p.add_argument("--seed", type=int, default=0, help="the training seed (without --seeds)")
    p.add_argument("--out", required=True, help="run folder (one seed<k> folder per seed)")
    p.add_argument("--hyperparams-file", default=None,
                   help="YAML of hyperparameters per task (default agents/hyperparams/<algo>.yml)")
    p.add_argument("--hyperparams", default="{}", help="JSON overrides of the YAML entry")
    p.add_argument("--timesteps", type=int, help="total SB3 timesteps (YAML: n_timesteps; 0: "
                   "no RL, e.g. the cloned policy of --imitate alone)")
    p.add_argument("--learning-rate", type=float, help="override of the YAML's learning_rate")
    p.add_argument("--n-steps", type=int, help="PPO: override of n_steps")
    p.add_argument("--batch-size", type=int, help="override of batch_size")
    p.add_argument("--net-arch", type=int, nargs="*", help="override of policy_kwargs.net_arch")
    p.add_argument("--n-envs", type=int, help="env copies (YAML: n_envs)")
    p.add_argument("--vec", default="auto", choices=("auto", "native", "subproc", "dummy"),
                   help="multi-agent route: its envs in processes (auto, subproc) or in this "
                        "one (dummy, native); single-agent runs use the native vector env")
    p.add_argument("--dummy", action="store_true", help="same as --vec dummy")
    p.add_argument("--marl", action="store_true", help="PettingZoo route, parameter sharing")
    p.add_argument("--reward-mode", default="shared", choices=("shared", "local", "mixed"))
    p.add_argument("--local-weight", type=float, default=None,
                   help="multi-agent, --reward-mode mixed: weight of the local reward")
    p.add_argument("--observe-position", action="store_true",
                   help="multi-agent: each agent observes its region's centre")
    p.add_argument("--window", type=int, default=None, help="multi-agent window (bins)")
    p.add_argument("--nx", type=int)
    p.add_argument("--ny", type=int)
    p.add_argument("--max-episode-steps", type=int, help="the horizon (default registered)")
    p.add_argument("--env-kwargs", default="{}", help="JSON dict of further env options")
    p.add_argument("--checkpoint-freq", type=int, default=10_000)
    p.add_argument("--eval-freq", type=int, default=10_000,
                   help="timesteps between validations (0: no EvalCallback)")
    p.add_argument("--val-episodes", type=int, default=8, help="episodes per validation")
    p.add_argument("--val-seed", type=int, default=2000, help="first validation seed")
    p.add_argument("--no-start-candidate", action="store_true",
                   help="multi-agent --resume: validate the start model but do not keep it as "
                        "the best (its score may be the maximum of an earlier selection)")
    p.add_argument("--eval-episodes", type=int, default=10,
                   help="test episodes at the end (0: no test)")
    p.add_argument("--eval-seed", type=int, default=1000, help="first test seed")
    p.add_argument("--imitate", default=None, metavar="JSON|MODEL",
                   help="clone before RL (agents.imitation): a task's references.json (its "
                        "feedback controller) or a trained single-agent model of the task (a run "
                        "folder or .zip; its statistics beside it), e.g. to distil it into the "
                        "multi-agent route")
    p.add_argument("--imitate-episodes", type=int, default=200)
    p.add_argument("--imitate-change-weight", type=float, default=1.0,
                   help="weight of the samples where the expert changes its command (a guard "
                        "switching on) in the cloning loss (1: unweighted)")
    p.add_argument("--resume", default=None, metavar="PATH", help="checkpoint (.zip) to resume")
    p.add_argument("--device", default="cpu")
    p.add_argument("--torch-threads", type=int, default=1)
    p.add_argument("--numba-threads", type=int, default=1,
                   help="threads of the env's parallel kernels (numba); see "
                        "agents.training.set_threads")
    p.add_argument("--verbose", type=int, default=0)
    a = p.parse_args(argv)
    if a.dummy:
        a.vec = "dummy"
    return a


def seeds_of(a) -> list:
    if a.seeds is None:
        return [a.seed]
    try:
        out = [int(s) for s in str(a.seeds).split(",") if s.strip() != ""]
    except ValueError:
        raise SystemExit(f"--seeds must be integers separated by commas, got {a.seeds!r}")
    if not out:
        raise SystemExit("--seeds is empty")
    return out


def env_options(a, hyper) -> dict:
    kw = dict(hyper["env_kwargs"])
    extra = json.loads(a.env_kwargs)
    if not isinstance(extra, dict):
        raise SystemExit("--env-kwargs must be a JSON object")
    kw.update(extra)
    for key, v in (("nx", a.nx), ("ny", a.ny), ("max_episode_steps", a.max_episode_steps)):
        if v is not None:
            kw[key] = v
    if a.marl:
        kw.pop("flat", None)
    else:
        kw["flat"] = True
    return kw


def algo_kwargs(a, hyper, n_slots) -> dict:
    kw = dict(hyper["algo_kwargs"])
    kw.setdefault("policy_kwargs", {})
    if a.algo == "ppo":
        n_steps = int(kw.get("n_steps", 128))
        if (n_steps * n_slots) % int(kw.get("batch_size", 64)):
            kw["batch_size"] = n_steps * n_slots  # SB3 wants whole mini-batches
    return kw


def _jsonable(value):
    if callable(value):
        return f"lin_{getattr(value, 'initial', '?')}" if hasattr(value, "initial") \
            else getattr(value, "__name__", str(value))
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    return value


def resolve_policy(name):
    """An SB3 policy name ("MlpPolicy") as is; a dotted path ("agents.policies.RegionConvPolicy")
    imported to its class."""
    if "." not in name:
        return name
    import importlib

    module, _, attr = name.rpartition(".")
    return getattr(importlib.import_module(module), attr)


def policy_context(policy, a, marl_kwargs) -> dict:
    """What a policy class of ``agents.policies`` must know of the run: the task (its grid
    layout) and, for the multi-agent window policy, the env's window (default 2)."""
    import inspect

    if isinstance(policy, str):
        return {}
    params = inspect.signature(policy.__init__).parameters
    out = {"task": a.env} if "task" in params else {}
    if "window" in params:
        if not a.marl:
            raise SystemExit(f"{policy.__name__} is the multi-agent route's policy: add --marl")
        out["window"] = marl_kwargs.get("window", 2)
    return out


def train_one(a, seed, hyper, kw, out) -> dict:
    """One training seed into ``out``; returns its record (paths, timesteps, test results)."""
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback

    from agents import loading, reports, rollouts, training

    training.set_threads(a.torch_threads, a.numba_threads)
    cls = {"ppo": PPO, "sac": SAC}[a.algo]
    out.mkdir(parents=True, exist_ok=True)
    marl_kwargs = {"reward_mode": a.reward_mode}
    if a.window is not None:
        marl_kwargs["window"] = a.window
    if a.local_weight is not None:
        marl_kwargs["local_weight"] = a.local_weight
    if a.observe_position:
        marl_kwargs["observe_position"] = True
    if a.marl and "max_episode_steps" in kw:
        marl_kwargs["max_episode_steps"] = kw.pop("max_episode_steps")
    n_envs = a.n_envs or hyper["n_envs"]
    # 0 is a run of its own: with --imitate, the behaviour-cloned policy before any RL
    timesteps = hyper["n_timesteps"] if a.timesteps is None else a.timesteps
    record = {"argv": list(sys.argv[1:]), "env": a.env, "algo": a.algo, "seed": seed,
              "env_kwargs": kw, "marl": a.marl,
              "marl_kwargs": {**marl_kwargs, "flat": True} if a.marl else {},
              "n_envs": n_envs, "timesteps": timesteps, "vec": a.vec,
              "hyperparams": _jsonable({**hyper, "algo_kwargs": hyper["algo_kwargs"]}),
              "banks": {"train": training.TRAIN_BANK, "validation": training.VALIDATION_BANK,
                        "test": training.TEST_BANK}}

    def save_record():  # run_config.json, rewritten as the record grows
        (out / "run_config.json").write_text(json.dumps(record, indent=2, default=str))

    save_record()

    train_kw = training.with_bank(a.env, kw, training.TRAIN_BANK)
    segment = "resume" + time.strftime("%Y%m%d-%H%M%S") if a.resume else "run"
    venv = training.make_vec_env(a.env, train_kw, n_envs, seed, a.marl, marl_kwargs, a.vec,
                                 out / "monitor", segment)
    gamma = float(hyper["algo_kwargs"].get("gamma", 0.99))
    normalize = hyper["normalize"]
    if a.resume and normalize is not None:
        from stable_baselines3.common.vec_env import VecNormalize

        stats = loading.stats_beside(Path(a.resume))
        if not stats.exists():  # fresh statistics would feed the policy inputs it never saw
            raise SystemExit(f"--resume {a.resume}: its normalisation statistics {stats} are "
                             f"missing")
        venv = VecNormalize.load(str(stats), venv)
    else:
        venv = training.normalized(venv, normalize, gamma)
    n_slots = venv.num_envs
    t0 = time.perf_counter()
    if a.resume:
        custom = getattr(a, "resume_overrides", {})
        model = cls.load(a.resume, env=venv, device=a.device, tensorboard_log=str(out / "tb"),
                         custom_objects=custom)
        if a.algo == "ppo" and (model.n_steps * model.n_envs) % model.batch_size:
            raise SystemExit(f"--resume: n_steps x slots = {model.n_steps * model.n_envs} is not a "
                             f"multiple of batch_size {model.batch_size}")
        record["resume_overrides"] = _jsonable(custom)
        # the loaded model keeps its saved settings where nothing overrides them, so the
        # YAML's values in "hyperparams" need not be what trains: record what does
        record["trained_with"] = _jsonable({k: getattr(model, k) for k in RESUME_OVERRIDES
                                            if isinstance(getattr(model, k, None),
                                                          (int, float))})
        save_record()
        buffer = Path(a.resume).with_name(Path(a.resume).name.replace(
            f"{a.algo}_", f"{a.algo}_replay_buffer_").replace(".zip", ".pkl"))
        if a.algo == "sac" and buffer.exists():
            model.load_replay_buffer(buffer)
        remaining = max(0, timesteps - model.num_timesteps)
        reset = False
    else:
        policy = resolve_policy(hyper["policy"])
        akw = algo_kwargs(a, hyper, n_slots)
        akw["policy_kwargs"] = {**akw["policy_kwargs"], **policy_context(policy, a, marl_kwargs)}
        model = cls(policy, venv, seed=seed, device=a.device, verbose=a.verbose,
                    tensorboard_log=str(out / "tb"), **akw)
        remaining = timesteps
        reset = True
        if a.imitate:
            from agents import imitation

            expert = imitation.expert_of(a.imitate, a.env)
            if a.marl:
                obs, acts, changed = imitation.expert_data_marl(
                    a.env, train_kw, marl_kwargs, expert, a.imitate_episodes,
                    10_000 * (seed + 1))
            else:
                obs, acts, changed = imitation.expert_data(
                    a.env, train_kw, expert, a.imitate_episodes, 10_000 * (seed + 1))
            record["imitation"] = {"references": a.imitate, "episodes": a.imitate_episodes,
                                   **imitation.pretrain(
                                       model, obs, acts, seed=seed, changed=changed,
                                       change_weight=a.imitate_change_weight)}
            save_record()
            if a.verbose:
                print("imitation:", record["imitation"])
    callbacks = [CheckpointCallback(max(1, a.checkpoint_freq // n_slots), str(out / "checkpoints"),
                                    name_prefix=a.algo, save_replay_buffer=a.algo == "sac",
                                    save_vecnormalize=True),
                 training.EpisodeLog(out / "episodes.csv")]
    eval_env = None
    if a.marl and a.eval_freq > 0 and a.val_episodes > 0:
        callbacks.append(training.HarnessValidation(
            a.env, training.with_bank(a.env, kw, training.VALIDATION_BANK),
            range(a.val_seed, a.val_seed + a.val_episodes), max(1, a.eval_freq // n_slots), out,
            marl=True, marl_kwargs=record["marl_kwargs"], verbose=a.verbose,
            start_candidate=not a.no_start_candidate))
    elif a.eval_freq > 0 and a.val_episodes > 0:
        val_kw = training.with_bank(a.env, kw, training.VALIDATION_BANK)
        n_val = max(1, min(a.val_episodes, 4))
        eval_env = training.make_vec_env(a.env, val_kw, n_val, a.val_seed, a.marl, marl_kwargs,
                                         "dummy" if a.vec == "dummy" else "auto")
        eval_env = training.normalized(eval_env, normalize, gamma, training=False)
        callbacks.append(training.ValidationCallback(
            eval_env, a.val_seed, n_eval_episodes=a.val_episodes,
            eval_freq=max(1, a.eval_freq // n_slots),
            best_model_save_path=str(out), log_path=str(out), deterministic=True,
            callback_on_new_best=training.SaveVecNormalize(out / "best_vecnormalize.pkl"),
            verbose=a.verbose))
    if remaining > 0:
        model.learn(remaining, callback=CallbackList(callbacks), reset_num_timesteps=reset,
                    tb_log_name=f"{a.algo}_seed{seed}", progress_bar=False)
    train_seconds = time.perf_counter() - t0
    model_path = out / "model.zip"
    model.save(model_path)
    norm = model.get_vec_normalize_env()
    if norm is not None:
        norm.save(str(out / "vecnormalize.pkl"))
    venv.close()
    if eval_env is not None:
        eval_env.close()
    result = {"seed": seed, "model": model_path, "timesteps": int(model.num_timesteps),
              "train_seconds": train_seconds, "out": out,
              "env_steps_per_second": model.num_timesteps / max(train_seconds, 1e-9)}
    best = out / "best_model.zip"
    result["best_model"] = best if best.exists() else None

    if a.eval_episodes > 0:
        t1 = time.perf_counter()
        test_kw = training.with_bank(a.env, kw, training.TEST_BANK)
        seeds = range(a.eval_seed, a.eval_seed + a.eval_episodes)
        name = a.algo + (" (marl)" if a.marl else "")
        tested, stats, tested_path = loading.load_run(out)  # the best model if there is one
        policies = {name: loading.sb3_policy(tested, name, normalizer=stats),
                    "constant": "constant", "random": "random", "feedback": "feedback"}
        results = rollouts.compare(policies, a.env, test_kw, seeds, a.marl, record["marl_kwargs"],
                             progress=print if a.verbose else None)
        title = (f"{a.env} {a.algo}{' marl' if a.marl else ''} seed {seed}, "
                 f"{model.num_timesteps} steps, {tested_path.name}")
        paths = reports.write_report(results, out, title,
                                meta={**record, "timesteps": int(model.num_timesteps),
                                      "train_seconds": train_seconds,
                                      "tested": str(tested_path)})
        per_step = (n_slots // n_envs) if a.marl else 1
        curve_baselines = ({r.policy: r.summary["return"] for r in results}
                           if (not a.marl or a.reward_mode == "shared") else {})
        paths["curve"] = training.plot_learning_curve(
            out / "episodes.csv", out / "learning_curve.png", curve_baselines, title,
            agents_per_step=per_step, validation=training.read_validation(out / "evaluations.npz"))
        result.update(results=results, paths=paths, eval_seconds=time.perf_counter() - t1,
                      tested=tested_path)
        print(reports.markdown_table(results))
    else:
        training.plot_learning_curve(out / "episodes.csv", out / "learning_curve.png",
                                     agents_per_step=(n_slots // n_envs) if a.marl else 1,
                                     validation=training.read_validation(out / "evaluations.npz"))
    print(f"seed {seed}: {model.num_timesteps} timesteps in {train_seconds:.0f} s "
          f"({result['env_steps_per_second']:.0f}/s); model {model_path}")
    return result


def summary_table(runs) -> str:
    """One row per seed: the tested model's return and final S (mean [95% CI])."""
    from agents.reports import fmt_ci
    from agents.stats import mean_ci

    lines = ["| seed | timesteps | train s | tested | return (mean [95% CI]) | final S |",
             "|---|---:|---:|---|---|---|"]
    means = []
    for r in runs:
        res = r.get("results")
        if not res:
            continue
        ours = res[0]
        means.append(ours.summary["return"][0])
        lines.append(f"| {r['seed']} | {r['timesteps']} | {r['train_seconds']:.0f} | "
                     f"{Path(r['tested']).name} | {fmt_ci(ours.summary['return'], 2)} | "
                     f"{fmt_ci(ours.summary['final_S'], 3)} |")
    if len(means) > 1:
        lines.append(f"\nAcross seeds: mean return {fmt_ci(mean_ci(means), 2)} "
                     f"({len(means)} seeds).")
    return "\n".join(lines) + "\n"


def main(argv=None):
    a = parse_args(argv)
    from agents import hyperparams as hp

    overrides = json.loads(a.hyperparams)
    for key, value in (("learning_rate", a.learning_rate), ("n_steps", a.n_steps),
                       ("batch_size", a.batch_size)):
        if value is not None:
            overrides[key] = value
    if a.net_arch is not None:
        overrides["policy_kwargs"] = {**overrides.get("policy_kwargs", {}),
                                      "net_arch": list(a.net_arch)}
    hyper = hp.load(a.algo, a.env, a.hyperparams_file, overrides)
    # with --resume the saved model keeps its settings except those given on the command line
    a.resume_overrides = {k: overrides[k] for k in RESUME_OVERRIDES if k in overrides}
    kw = env_options(a, hyper)
    out = Path(a.out)
    seeds = seeds_of(a)
    if a.resume and len(seeds) > 1:
        raise SystemExit("--resume continues one run: give one --seed")
    runs = [train_one(a, seed, hyper, dict(kw), out / f"seed{seed}") for seed in seeds]
    if len(runs) > 1:
        (out / "seeds.md").write_text(summary_table(runs))
    return runs[0] if len(runs) == 1 else runs


if __name__ == "__main__":
    main()
