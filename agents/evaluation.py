"""Evaluation harness: run any policy on a task over N seeds; mean and 95% confidence interval of
the episode return, the final order S and the final defect distance to the target; a table
(Markdown, CSV) and a plot.

    from agents import compare, markdown_table
    from agents.evaluation import load_run, sb3_policy
    model, norm, _ = load_run("runs/ppo/seed0")          # best model + its VecNormalize
    results = compare({"constant": "constant", "feedback": "feedback",
                       "ppo": sb3_policy(model, normalizer=norm)},
                      "vertex_env/Nematic-v0", env_kwargs=dict(nx=12, ny=12, flat=True),
                      seeds=range(1000, 1010))
    print(markdown_table(results))

    python -m agents.evaluation --model runs/nematic/seed0 --bank-seed 2 --episodes 10 \
        --out runs/nematic/seed0/eval      # the best model, normalised as in training

Measures (per episode; the harness reports their mean over the seeds with a Student-t 95%
interval, ``mean +- t_{0.975, n-1} sd / sqrt(n)``):

* ``return``: the sum of the task env's reward over the episode (in the multi-agent route the
  global task reward, ``info["task_reward"]``, whatever the agents were trained on);
* ``final_S``: the nematic order S after the last step (``info["S"]``); ``final_S_direction``
  on NematicDirected;
* ``final_distance``: DefectPlacement only: the distance from the target to the nearest +1
  defect after the last step; an episode ending with no +1 defect counts the largest distance
  on the box (half its diagonal) so that the mean stays finite;
* ``failed``: 1 if the episode ended in a numerical failure;
* ``success``: 1 if the episode succeeded: ``info["is_success"]`` after the last step where the
  task defines it (DefectPlacement), else 1 if it did not fail (Disturbance: the tissue stayed
  intact); reported with a Wilson interval (``success_interval``).

``paired_differences`` compares policies seed by seed (the same start tissue and task draws):
the mean of the per-seed differences of a measure with its Student-t 95% interval.
``python -m agents.evaluation --model models/disturbance/seed0 --seeds 3000-3049`` evaluates a
committed model on any seed range, beside the references its task folder names
(``references.json``: the best open-loop schedule and the feedback controller, both chosen on
validation seeds), and prints the paired differences (with ``--out``: ``paired.md`` and the
forest plot ``paired.png``).

Every policy sees the same seeds, so the same initial tissues (``reset(seed=s)``).
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import vertex_env  # noqa: F401  (registers the ids)
from vertex_env.stats import mean_ci as stats_mean_ci
from vertex_env.stats import student_t_quantile

from .baselines import BASELINES, EnvSpec, Policy, SB3Policy

DEFAULT_SEEDS = tuple(range(1000, 1010))  # away from the training seeds (small integers)
MEASURES = ("return", "final_S", "final_S_direction", "final_distance", "failed", "success")


# ---------------------------------------------------------------------------- envs
def make_env(env_id, env_kwargs=None, marl=False, marl_kwargs=None):
    """The env a policy runs on: a Gymnasium env, or with ``marl`` the parallel env
    (``vertex_env.envs.factory.make``; an option in both ``env_kwargs`` and ``marl_kwargs``,
    such as a single-agent run's ``flat``, takes the multi-agent value)."""
    from vertex_env.envs import factory

    env_kwargs = dict(env_kwargs or {})
    if marl:
        return factory.make(env_id, "marl", **{**env_kwargs, **(marl_kwargs or {})})
    return factory.make(env_id, "single", **env_kwargs)


# ---------------------------------------------------------------------------- one episode
def policy_step(env, policy: Policy, obs):
    """One control step of ``policy`` on a Gymnasium env, or on a PettingZoo parallel env (one
    action per agent, ``act_batch``): (its actions flattened, the next observation, the task
    reward, done, the info of the task; of the first agent in the parallel env)."""
    if hasattr(env, "possible_agents"):
        agents = list(env.agents)
        acts = policy.act_batch([obs[a] for a in agents])
        obs, _, _, _, infos = env.step({a: acts[k] for k, a in enumerate(agents)})
        info = infos[agents[0]]
        return np.asarray(acts).reshape(-1), obs, float(info["task_reward"]), not env.agents, info
    act = policy.act(obs)
    obs, reward, terminated, truncated, info = env.step(act)
    return np.asarray(act).reshape(-1), obs, float(reward), terminated or truncated, info


def run_episode(env, policy: Policy, seed: int) -> dict:
    """One episode of ``policy`` on ``env`` from ``reset(seed=seed)``; its measures."""
    policy.reset(seed)
    obs, info = env.reset(seed=seed)
    total, steps, done = 0.0, 0, False
    while not done:
        _, obs, reward, done, info = policy_step(env, policy, obs)
        total += reward
        steps += 1
    box = (env.task if hasattr(env, "possible_agents") else env.unwrapped).sim.tissue.box
    d = info.get("target_distance", math.nan)
    if d is not None and math.isinf(d):
        d = 0.5 * math.hypot(box[0], box[1])
    return {"seed": int(seed), "return": total, "final_S": float(info["S"]),
            "final_S_direction": float(info.get("S_direction", math.nan)),
            "final_distance": float(d), "failed": float(info["failure"] is not None),
            "success": float(info["is_success"] if "is_success" in info
                             else info["failure"] is None),
            "steps": steps}


# ---------------------------------------------------------------------------- many episodes
@dataclass
class Result:
    """The episodes of one policy and their summary (``summary[measure] = (mean, lo, hi)``)."""

    policy: str
    episodes: list
    summary: dict = field(default_factory=dict)

    def __post_init__(self):
        self.summary = {m: mean_ci([e[m] for e in self.episodes]) for m in MEASURES}


def t_quantile_975(df: int) -> float:
    """``t_{0.975, df}`` (``vertex_env.stats.student_t_quantile``)."""
    if df < 1:
        raise ValueError(f"df must be >= 1, got {df}")
    return student_t_quantile(0.975, df)


def mean_ci(values):
    """Mean and Student-t 95% confidence interval ``(mean, lo, hi)``; NaN if no finite value
    (``vertex_env.stats.mean_ci`` without its count)."""
    return tuple(stats_mean_ci(values)[:3])


def evaluate(policy, env_id, env_kwargs=None, seeds=DEFAULT_SEEDS, marl=False,
             marl_kwargs=None, name=None, env=None) -> Result:
    """Run ``policy`` (a ``Policy``, a baseline name, or a function ``env -> Policy``) on
    ``env_id`` once per seed; returns a ``Result``."""
    own = env is None
    if own:
        env = make_env(env_id, env_kwargs, marl, marl_kwargs)
    try:
        if isinstance(policy, str):
            policy = BASELINES[policy](EnvSpec.of(env))
        elif not isinstance(policy, Policy) and callable(policy):
            policy = policy(env)
        episodes = [run_episode(env, policy, s) for s in seeds]
    finally:
        if own:
            env.close()
    return Result(name or policy.name, episodes)


def compare(policies: dict, env_id, env_kwargs=None, seeds=DEFAULT_SEEDS, marl=False,
            marl_kwargs=None, progress=None) -> list:
    """``evaluate`` for each ``name -> policy`` (same seeds); a list of ``Result``."""
    out = []
    for name, policy in policies.items():
        if progress:
            progress(f"evaluating {name} on {len(seeds)} seeds")
        out.append(evaluate(policy, env_id, env_kwargs, seeds, marl, marl_kwargs, name=name))
    return out


def load_sb3(path, algo=None):
    """A saved stable-baselines3 model (PPO or SAC; ``algo`` or guessed from the file)."""
    from stable_baselines3 import PPO, SAC

    classes = {"ppo": PPO, "sac": SAC}
    if algo is not None:
        return classes[algo.lower()].load(path, device="cpu")
    errors = []
    for cls in (PPO, SAC):
        try:
            return cls.load(path, device="cpu")
        except Exception as exc:  # the wrong class fails while loading its parameters
            errors.append(f"{cls.__name__}: {exc}")
    raise ValueError(f"{path} is not a PPO or SAC model: {errors}")


def sb3_policy(model, name="ppo", deterministic=True, normalizer=None):
    """A function ``env -> SB3Policy`` (for ``evaluate`` / ``compare``); ``normalizer``: the
    model's ``VecNormalize`` statistics (or None)."""
    return lambda env: SB3Policy(EnvSpec.of(env), model, deterministic, name, normalizer)


def load_run(path, algo=None):
    """A saved model and the ``VecNormalize`` statistics saved beside it: for ``DIR/model.zip``
    ``DIR/vecnormalize.pkl``, for ``DIR/best_model.zip`` ``DIR/best_vecnormalize.pkl``, for a
    checkpoint ``DIR/checkpoints/ppo_N_steps.zip`` SB3's ``ppo_vecnormalize_N_steps.pkl``; a run
    folder means its best model (or the final one). Returns (model, normalizer or None, path)."""
    from agents.training import load_normalizer

    path = Path(path)
    if path.is_dir():
        path = path / "best_model.zip" if (path / "best_model.zip").exists() else \
            path / "model.zip"
    return load_sb3(path, algo), load_normalizer(stats_beside(path)), path


def stats_beside(path: Path) -> Path:
    """Where the ``VecNormalize`` statistics of the model file ``path`` are saved (see
    ``load_run``; ``train.py --resume`` continues with them)."""
    stem = path.stem
    checkpoint = re.fullmatch(r"(\w+?)_(\d+)_steps", stem)
    return path.with_name("best_vecnormalize.pkl" if stem == "best_model" else
                          "vecnormalize.pkl" if stem == "model" else
                          f"{checkpoint[1]}_vecnormalize_{checkpoint[2]}_steps.pkl" if checkpoint
                          else f"{stem}_vecnormalize.pkl")


def run_config_of(file: Path):
    """The ``run_config.json`` of a model file: beside it, or one folder up for a checkpoint."""
    for folder in (file.parent, file.parent.parent):
        if (folder / "run_config.json").exists():
            return folder / "run_config.json"
    return None


def parse_seeds(text: str) -> range:
    """``"A-B"`` (inclusive) or ``"A"`` -> a range of seeds."""
    try:
        if "-" in text:
            a, b = (int(x) for x in text.split("-", 1))
        else:
            a = b = int(text)
    except ValueError:
        raise ValueError(f"seeds must be A-B or A (whole numbers), got {text!r}") from None
    if b < a:
        raise ValueError(f"seeds {text!r}: the last seed is before the first")
    return range(a, b + 1)


def success_interval(result: Result):
    """The success rate of a result with its Wilson 95% interval (``vertex_env.stats``)."""
    from vertex_env.stats import wilson_interval

    k = int(round(sum(e["success"] for e in result.episodes)))
    return wilson_interval(k, len(result.episodes))


def paired_differences(results, reference: str, measure="return") -> dict:
    """``{policy: Interval}``: mean over seeds of (policy - ``reference``) of ``measure`` with
    its Student-t 95% interval, pairing episodes by seed (every result must hold the seeds of
    the reference)."""
    from vertex_env.stats import paired_difference_ci

    by = {r.policy: {e["seed"]: e[measure] for e in r.episodes} for r in results}
    if reference not in by:
        raise ValueError(f"no result named {reference!r}; have {sorted(by)}")
    ref = by[reference]
    out = {}
    for name, eps in by.items():
        if name == reference:
            continue
        if set(eps) != set(ref):
            raise ValueError(f"{name} and {reference} were run on different seeds")
        seeds = sorted(ref)
        out[name] = paired_difference_ci([eps[s] for s in seeds], [ref[s] for s in seeds])
    return out


def paired_rows(results, references, measure="return") -> list:
    """``[(reference, [(policy, Interval), ...]), ...]``: every policy against each of
    ``references`` (``paired_differences``), a pair of two references once."""
    out = []
    for k, ref in enumerate(references):
        rows = [(name, iv) for name, iv in paired_differences(results, ref, measure).items()
                if name not in references[:k]]  # else that pair is a row already, reversed
        out.append((ref, rows))
    return out


def paired_table(results, references, measure="return", digits=2) -> str:
    """Markdown rows ``policy - reference | mean difference [95% CI] | n | above 0`` for every
    policy against each of ``references``."""
    lines = [f"| difference of {measure} (paired by seed) | mean [95% CI] | seeds | CI above 0 |",
             "|---|---|---|---|"]
    for ref, rows in paired_rows(results, references, measure):
        for name, iv in rows:
            lines.append(f"| {name} - {ref} | {iv.estimate:.{digits}f} [{iv.low:.{digits}f}, "
                         f"{iv.high:.{digits}f}] | {iv.n} | {'yes' if iv.low > 0 else 'no'} |")
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------- reports
def fmt_ci(ci, digits):
    """``mean [lo, hi]`` of a ``mean_ci`` triple (``-`` when undefined)."""
    m, lo, hi = ci
    if not math.isfinite(m):
        return "-"
    if not math.isfinite(lo):
        return f"{m:.{digits}f}"
    return f"{m:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def _columns(results):
    cols = ["return", "final_S"]
    if any(math.isfinite(r.summary["final_S_direction"][0]) for r in results):
        cols.append("final_S_direction")
    if any(math.isfinite(r.summary["final_distance"][0]) for r in results):
        cols.append("final_distance")
    return cols + ["failed"]


def markdown_table(results) -> str:
    """One row per policy: mean [95% CI] of each measure, the success rate [Wilson 95% CI],
    the number of episodes."""
    cols = _columns(results)
    head = ("| policy | episodes | " + " | ".join(f"{c} (mean [95% CI])" for c in cols)
            + " | success [Wilson 95% CI] |")
    lines = [head, "|" + "---|" * (len(cols) + 3)]
    for r in results:
        cells = [fmt_ci(r.summary[c], 2 if c == "return" else 3) for c in cols]
        w = success_interval(r)
        cells.append(f"{w.estimate:.2f} [{w.low:.2f}, {w.high:.2f}]")
        lines.append(f"| {r.policy} | {len(r.episodes)} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def write_csv(results, path):
    """``policy, measure, mean, ci_low, ci_high, n`` rows; and the episodes next to it."""
    path = Path(path)
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["policy", "measure", "mean", "ci_low", "ci_high", "n"])
        for r in results:
            for m in MEASURES:
                w.writerow([r.policy, m, *r.summary[m], len(r.episodes)])
    episodes = path.with_name(path.stem + "_episodes.csv")
    with open(episodes, "w", newline="") as f:
        keys = ["policy", "seed", *MEASURES, "steps"]
        w = csv.DictWriter(f, keys)
        w.writeheader()
        for r in results:
            for e in r.episodes:
                w.writerow({"policy": r.policy, **{k: e[k] for k in keys[1:]}})
    return path


def _pyplot():
    """``matplotlib.pyplot`` on the Agg backend unless one was chosen (files, no display)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path, title=None):
    """Title, lay out, write (PNG) and close ``fig``; returns the path."""
    import matplotlib.pyplot as plt

    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return Path(path)


def plot(results, path, title=None):
    """Means with 95% intervals, one policy a row and one panel per measure, the policies named
    once on the left (PNG): a forest plot, readable with long policy names."""
    plt = _pyplot()
    cols = [c for c in _columns(results) if c != "failed"]
    names = [r.policy for r in results]
    rows = np.arange(len(results))[::-1]  # the first policy on top
    fig, axes = plt.subplots(1, len(cols), figsize=(2.0 + 2.6 * len(cols),
                                                    0.9 + 0.32 * len(results)),
                             squeeze=False, sharey=True)
    for ax, c in zip(axes[0], cols):
        m = np.array([r.summary[c][0] for r in results])
        lo = np.array([r.summary[c][1] for r in results])
        hi = np.array([r.summary[c][2] for r in results])
        err = np.nan_to_num(np.stack([m - lo, hi - m]), nan=0.0)
        ax.errorbar(m, rows, xerr=err, fmt="o", color="k", ecolor="#4a78b0", capsize=3, ms=4)
        ax.set_title(c.replace("_", " "), fontsize=9)
        ax.grid(axis="x", alpha=0.3)
        ax.tick_params(labelsize=8)
    axes[0][0].set_yticks(rows, names)
    axes[0][0].set_ylim(-0.6, len(results) - 0.4)
    return _save(fig, path, title)


def plot_paired(results, references, path, measure="return", title=None):
    """The rows of ``paired_table`` (``paired_rows``) as a forest plot (PNG): per reference one
    panel, every other policy's mean paired difference with its 95% interval, a line at 0;
    intervals above 0 dark, the others grey. The picture of the claims of ``docs/control.md``."""
    plt = _pyplot()
    panels = paired_rows(results, references, measure)
    n = max(len(rows) for _, rows in panels)
    fig, axes = plt.subplots(1, len(panels), figsize=(2.4 + 3.0 * len(panels), 0.9 + 0.32 * n),
                             squeeze=False)
    for ax, (ref, rows) in zip(axes[0], panels):
        y = np.arange(len(rows))[::-1]
        for yy, (name, iv) in zip(y, rows):
            c = "k" if iv.low > 0 else "#999999"
            err = [[iv.estimate - iv.low], [iv.high - iv.estimate]]
            ax.errorbar([iv.estimate], [yy], xerr=err, fmt="o", color=c, ecolor=c, capsize=3,
                        ms=4)
        ax.axvline(0.0, color="#c0392b", lw=1)
        ax.set_yticks(y, [name for name, _ in rows], fontsize=8)
        ax.set_ylim(-0.6, n - 0.4)
        ax.set_title(f"minus {ref}", fontsize=8)
        ax.set_xlabel(f"paired difference of {measure}", fontsize=8)
        ax.tick_params(axis="x", labelsize=8)
        ax.grid(axis="x", alpha=0.3)
    return _save(fig, path, title)


def write_report(results, out_dir, title=None, meta=None) -> dict:
    """``evaluation.md``, ``evaluation.csv`` (+ episodes), ``evaluation.png``, ``evaluation.json``
    in ``out_dir``; returns their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    md = out / "evaluation.md"
    md.write_text((f"{title}\n\n" if title else "") + markdown_table(results))
    paths = {"markdown": md, "csv": write_csv(results, out / "evaluation.csv"),
             "plot": plot(results, out / "evaluation.png", title)}
    record = {"meta": meta or {}, "results": [{"policy": r.policy, "summary": r.summary,
                                               "episodes": r.episodes} for r in results]}
    paths["json"] = out / "evaluation.json"
    paths["json"].write_text(json.dumps(record, indent=1, default=float))
    return paths


# ---------------------------------------------------------------------------- command line
def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m agents.evaluation", description=__doc__.split("\n")[0])
    p.add_argument("--env", default=None,
                   help="the task (default: the one the --model was trained on, else "
                        "vertex_env/Nematic-v0); given, it runs a model on another task with "
                        "the same spaces")
    p.add_argument("--nx", type=int)
    p.add_argument("--ny", type=int)
    p.add_argument("--episode-steps", type=int)
    p.add_argument("--env-kwargs", default="{}", help="JSON dict of further env options")
    p.add_argument("--marl", action="store_true", help="run on the PettingZoo parallel env")
    p.add_argument("--episodes", type=int, default=10, help="number of seeds (from --first-seed)")
    p.add_argument("--seeds", default=None, metavar="A-B",
                   help="the seeds A..B (inclusive); replaces --episodes and --first-seed")
    p.add_argument("--references", default=None, metavar="JSON",
                   help="a task's references.json (default: the one beside a --model's folder)")
    p.add_argument("--first-seed", type=int, default=DEFAULT_SEEDS[0])
    p.add_argument("--baselines", nargs="*", default=None,
                   help=f"baselines by name ({', '.join(BASELINES)}); default all of them, "
                        "or none when a task's references are found")
    p.add_argument("--model", action="append", default=[], metavar="PATH",
                   help="a saved SB3 model (zip, or a run folder: its best model; repeatable); "
                        "its run_config.json beside it, if any, gives the task and env options "
                        "it was trained with, and its vecnormalize.pkl the normalisation")
    p.add_argument("--bank-seed", type=int, default=None,
                   help="-v1 ids: the bank of start states (train.py trains on 0, validates on "
                        "1, tests on 2)")
    p.add_argument("--out", default=None, help="folder for the table, CSV and plot")
    a = p.parse_args(argv)
    env_kwargs = json.loads(a.env_kwargs)
    for key, v in (("nx", a.nx), ("ny", a.ny), ("episode_steps", a.episode_steps)):
        if v is not None:
            env_kwargs[key] = v
    from .controllers import reference_policies

    refs, refs_path = {}, None
    if a.references is not None:
        refs_path = Path(a.references)
    elif a.model:
        run_dir = Path(a.model[0]).resolve()
        for folder in list((run_dir if run_dir.is_dir() else run_dir.parent).parents)[:3]:
            if (folder / "references.json").exists():  # the task folder, models/<task>/
                refs_path = folder / "references.json"
                break
    if refs_path is not None:
        refs = reference_policies(refs_path)
    baselines = a.baselines if a.baselines is not None else ([] if refs else list(BASELINES))
    policies = {name: name for name in baselines}
    policies.update(refs)
    marl_kwargs = {}
    asked_kw = dict(env_kwargs)
    runs = []  # per model: its name, policy, route, multi-agent and env options (its run's)
    asked_env = a.env
    for path in a.model:
        model, norm, file = load_run(path)
        cfg = run_config_of(file)
        run = json.loads(cfg.read_text()) if cfg is not None else {}
        if norm is None and run.get("hyperparams", {}).get("normalize") is not None:
            raise SystemExit(f"{file}: trained with VecNormalize, but its statistics are "
                             "not beside it; evaluating without them would be meaningless")
        env_kwargs = {**run.get("env_kwargs", {}), **env_kwargs}
        marl = a.marl or run.get("marl", False)
        if marl:
            marl_kwargs = run.get("marl_kwargs", {})
        trained_on = run.get("env")
        if asked_env is None and trained_on is not None:
            if a.env is not None and a.env != trained_on:
                raise SystemExit(f"the models were trained on {a.env} and {trained_on}: "
                                 "give --env to run them on one task")
            a.env = trained_on
        name = f"{file.parent.parent.name}/{file.parent.name}" if file.stem == "best_model" \
            else f"{file.parents[2].name}/{file.parents[1].name}/{file.stem}" \
            if file.parent.name == "checkpoints" \
            else f"{file.parent.name}/{file.stem}"
        runs.append((name, sb3_policy(model, name, normalizer=norm), marl,
                     {"flat": True, **run.get("marl_kwargs", {})} if marl else {},
                     {**run.get("env_kwargs", {}), **asked_kw}))
    model_names = [r[0] for r in runs]
    a.marl = a.marl or any(r[2] for r in runs)
    a.env = a.env or "vertex_env/Nematic-v0"
    ref_task = json.loads(refs_path.read_text()).get("task") if refs_path and refs_path.exists() \
        else None
    if ref_task is not None and ref_task != a.env:
        raise SystemExit(f"{refs_path} holds the references of {ref_task}, not of {a.env}: "
                         "give --references of the task")
    bank = {} if a.bank_seed is None else {"bank_seed": a.bank_seed}
    env_kwargs.update(bank)
    if a.marl:
        marl_kwargs = {"flat": True, **marl_kwargs}
    seeds = parse_seeds(a.seeds) if a.seeds else range(a.first_seed, a.first_seed + a.episodes)
    if a.marl and refs:
        # the references command the whole tissue: they run on the single-agent env, which
        # starts each seed from the same state with the same draws as the multi-agent one
        horizon = {k: marl_kwargs[k] for k in ("max_episode_steps",) if k in marl_kwargs}
        results = compare(refs, a.env, {**env_kwargs, **horizon}, seeds, progress=print)
        results += compare({k: v for k, v in policies.items() if k not in refs}, a.env,
                           env_kwargs, seeds, True, marl_kwargs, progress=print)
    else:
        results = compare(policies, a.env, env_kwargs, seeds, a.marl, marl_kwargs,
                          progress=print)
    for name, policy, marl, run_marl_kwargs, run_kw in runs:
        # each model on its own route (a single-agent and a multi-agent model in one command)
        print(f"evaluating {name} on {len(seeds)} seeds")
        results.append(evaluate(policy, a.env, {**run_kw, **bank}, seeds, marl,
                                run_marl_kwargs, name=name))
    print(markdown_table(results))
    others = [name for name in policies if name not in model_names] if model_names else []
    if others and len(results) > 1:
        print(paired_table(results, others))
    if a.out:
        paths = write_report(results, a.out, f"{a.env} {env_kwargs}",
                             {"seeds": [seeds.start, seeds.stop - 1], "env": a.env,
                              "env_kwargs": env_kwargs})
        if others and len(results) > 1:
            (Path(a.out) / "paired.md").write_text(paired_table(results, others))
            paths["paired"] = plot_paired(results, others, Path(a.out) / "paired.png",
                                          title=f"{a.env}, seeds {seeds.start}-{seeds.stop - 1}")
        print("wrote", ", ".join(str(v) for v in paths.values()))
    return results


if __name__ == "__main__":
    main()
