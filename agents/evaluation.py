"""Evaluation command: run policies on a task over N seeds; mean and 95% confidence interval
of the episode return, the final order S and the final defect distance to the target; a table
(Markdown, CSV) and a plot.

    python -m agents.evaluation --model runs/nematic/seed0 --bank-seed 2 --episodes 10 \
        --out runs/nematic/seed0/eval      # the best model, normalised as in training
    python -m agents.evaluation --model models/disturbance/ppo_bc/seed0 --seeds 3000-3049

The second evaluates a committed model on any seed range, beside the references its task folder
names (``references.json``: the best open-loop schedule and the feedback controller, both chosen
on validation seeds), and prints the paired differences (with ``--out``: ``paired.md`` and the
forest plot ``paired.png``).

The work is done by ``agents.rollouts`` (episodes, ``evaluate``, ``compare``, the measures),
``agents.stats`` (intervals, paired differences), ``agents.loading`` (saved models and their
statistics), ``agents.reports`` (tables, ``write_report``) and ``agents.plots``; this module is
the command line, and keeps their names importable from here (``from agents.evaluation import
load_run, evaluate``) for the scripts written against it.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

from .baselines import BASELINES
from .controllers import reference_policies
from .loading import (  # noqa: F401  (the names of the harness, importable from here)
    load_normalizer,
    load_run,
    load_sb3,
    run_config_of,
    sb3_policy,
    stats_beside,
)
from .plots import plot, plot_paired  # noqa: F401
from .reports import (  # noqa: F401
    fmt_ci,
    markdown_table,
    paired_table,
    write_csv,
    write_report,
)
from .rollouts import (  # noqa: F401
    DEFAULT_ID,
    DEFAULT_SEEDS,
    MEASURES,
    Result,
    compare,
    evaluate,
    make_env,
    parse_seeds,
    policy_step,
    run_episode,
)
from .stats import (  # noqa: F401
    mean_ci,
    paired_differences,
    paired_rows,
    success_interval,
    t_quantile_975,
)


# ---------------------------------------------------------------------------- command line
def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m agents.evaluation",
                                description=__doc__.split("\n")[0])
    p.add_argument("--env", default=None,
                   help="the task (default: the one the --model was trained on, else "
                        f"{DEFAULT_ID}); given, it runs a model on another task with the same "
                        "spaces")
    p.add_argument("--nx", type=int)
    p.add_argument("--ny", type=int)
    p.add_argument("--max-episode-steps", type=int,
                   help="the horizon (default: the id's registered max_episode_steps)")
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
                   help="the bank of start states (train.py trains on 0, validates on 1, "
                        "tests on 2)")
    p.add_argument("--by-index", action="store_true",
                   help="seed k starts from bank state k (distinct seeds, distinct tissues: the "
                        "tasks whose only draw is the start state, GlobalOrder-v1)")
    p.add_argument("--out", default=None, help="folder for the table, CSV and plot")
    a = p.parse_args(argv)
    env_kwargs = json.loads(a.env_kwargs)
    for key, v in (("nx", a.nx), ("ny", a.ny), ("max_episode_steps", a.max_episode_steps)):
        if v is not None:
            env_kwargs[key] = v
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
    a.env = a.env or DEFAULT_ID
    ref_task = json.loads(refs_path.read_text()).get("task") \
        if refs_path and refs_path.exists() else None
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
        results = compare(refs, a.env, {**env_kwargs, **horizon}, seeds, progress=print,
                          by_index=a.by_index)
        results += compare({k: v for k, v in policies.items() if k not in refs}, a.env,
                           env_kwargs, seeds, True, marl_kwargs, progress=print,
                           by_index=a.by_index)
    else:
        results = compare(policies, a.env, env_kwargs, seeds, a.marl, marl_kwargs,
                          progress=print, by_index=a.by_index)
    for name, policy, marl, run_marl_kwargs, run_kw in runs:
        # each model on its own route (a single-agent and a multi-agent model in one command)
        print(f"evaluating {name} on {len(seeds)} seeds")
        results.append(evaluate(policy, a.env, {**run_kw, **bank}, seeds, marl,
                                run_marl_kwargs, name=name, by_index=a.by_index))
    print(markdown_table(results))
    others = [name for name in policies if name not in model_names] if model_names else []
    if others and len(results) > 1:
        print(paired_table(results, others))
    if a.out:
        paths = write_report(results, a.out, f"{a.env} {env_kwargs}",
                             {"seeds": [seeds.start, seeds.stop - 1], "env": a.env,
                              "env_kwargs": env_kwargs, "seeds_are_start_states": a.by_index})
        if others and len(results) > 1:
            (Path(a.out) / "paired.md").write_text(paired_table(results, others))
            paths["paired"] = plot_paired(results, others, Path(a.out) / "paired.png",
                                          title=f"{a.env}, seeds {seeds.start}-{seeds.stop - 1}")
        print("wrote", ", ".join(str(v) for v in paths.values()))
    return results


if __name__ == "__main__":
    main()
