"""Start PPO from a demonstration: behaviour cloning of a controller, then RL.

``train.py --imitate models/disturbance/references.json --imitate-episodes 200`` plays the
task's feedback controller (chosen on validation seeds) on start states of the training bank,
sets the ``VecNormalize`` statistics from what it saw, fits the policy's mean action to the
controller's actions (mean squared error), sets the policy's spread to ``log_std``, and then
lets PPO continue from there. Why: PPO from scratch (3 seeds, 2.5e5 steps) never learned to
react to the hidden patch (``docs/control.md``); a demonstration puts it where that reaction
is already made, and RL can then improve on it or not, which the evaluation shows.
``--imitate models/two_disturbances/ppo_ft/seed0`` plays a trained single-agent model instead
(``expert_of``): with ``--marl`` its whole-tissue actions are distilled into the agents' windows.

The samples that decide an episode are rare: a guard switches on once or twice per episode, in
1% of the multi-agent samples, and a clone that matches 99.5% of all signs matched 25% of those
(``docs/control.md``). Both data functions therefore mark the samples where the expert changes
its command (``changed``), ``pretrain`` can weight them (``change_weight``, ``train.py
--imitate-change-weight``) and reports the agreement on them apart.
"""
from __future__ import annotations

import numpy as np

CHANGE = 0.5  # action units: a command that moves by more than this is a change (a guard on)


def expert_of(source, env_id):
    """``env -> Policy`` of a demonstrator: a task's ``references.json`` gives its feedback
    controller; a trained single-agent model of ``env_id`` (a run folder or a ``.zip``, with its
    ``VecNormalize`` statistics beside it) plays its deterministic action. The multi-agent route
    clones either from the whole-tissue observation (``expert_data_marl``)."""
    import json
    from pathlib import Path

    from .controllers import reference_policies
    from .loading import load_run, run_config_of, sb3_policy

    path = Path(source)
    if not path.exists():
        raise FileNotFoundError(f"--imitate {source}: no such file or folder")
    if path.suffix == ".json":
        refs = reference_policies(path)
        if "feedback" not in refs:
            raise ValueError(f"{source} names no feedback controller")
        return refs["feedback"]
    model, stats, file = load_run(path)
    config = run_config_of(file)
    if config is not None:
        record = json.loads(config.read_text())
        if record.get("marl"):
            raise ValueError(f"{file} is a multi-agent model: the demonstrator acts on the whole "
                             f"tissue (a single-agent model of the task)")
        if record.get("env") not in (None, env_id):
            raise ValueError(f"{file} was trained on {record['env']}, not {env_id}")
    return sb3_policy(model, "teacher", normalizer=stats)


def _changed(a, prev):
    """Per entry: the expert's command moved by more than ``CHANGE`` since its last one."""
    return np.abs(a - (a if prev is None else prev)) > CHANGE


def expert_data(env_id, env_kwargs, make_expert, episodes, seed):
    """(observations (N, D), actions (N, A), changed (N,)) of ``episodes`` episodes of
    ``make_expert(env)`` from ``reset(seed=seed + k)`` (flat observations); ``changed``: any
    region's command moved by more than ``CHANGE`` since the step before (never at step 0)."""
    from .rollouts import make_env

    env = make_env(env_id, {**env_kwargs, "flat": True})
    obs_all, act_all, changed = [], [], []
    try:
        expert = make_expert(env)
        for k in range(episodes):
            expert.reset(seed + k)
            obs, _ = env.reset(seed=seed + k)
            done, prev = False, None
            while not done:
                command = np.asarray(expert.act(obs), np.float32)
                a = command.reshape(-1)
                obs_all.append(obs.copy())
                act_all.append(a)
                changed.append(_changed(a, prev).any())
                prev = a
                obs, _, term, trunc, _ = env.step(command)
                done = term or trunc
    finally:
        env.close()
    return np.array(obs_all, np.float32), np.array(act_all, np.float32), np.array(changed)


def expert_data_marl(env_id, env_kwargs, marl_kwargs, make_expert, episodes, seed):
    """The multi-agent form of ``expert_data``: the expert acts on the task's observation of the
    whole tissue (``state()`` of the parallel env: the single-agent flat observation), and each
    agent's sample is (its own observation, the expert's action for its region). Returns
    (observations (N * agents, d), actions (N * agents, 1), changed (N * agents,): the
    region's command moved by more than ``CHANGE`` since the step before)."""
    from .rollouts import make_env

    single = make_env(env_id, {**env_kwargs, "flat": True})
    env = make_env(env_id, env_kwargs, marl=True, marl_kwargs={**marl_kwargs, "flat": True})
    obs_all, act_all, changed = [], [], []
    try:
        expert = make_expert(single)
        for k in range(episodes):
            expert.reset(seed + k)
            obs, _ = env.reset(seed=seed + k)
            prev = None
            while env.agents:
                a = np.asarray(expert.act(env.state()), np.float32).reshape(-1)
                if a.shape[0] != len(env.agents):
                    raise ValueError(f"the expert gives {a.shape[0]} actions for "
                                     f"{len(env.agents)} agents (one per region expected)")
                changed.extend(_changed(a, prev))
                prev = a
                for i, agent in enumerate(env.agents):
                    obs_all.append(np.asarray(obs[agent], np.float32).copy())
                    act_all.append(a[i:i + 1])
                obs, _, _, _, _ = env.step({agent: a[i:i + 1]
                                            for i, agent in enumerate(env.agents)})
    finally:
        env.close()
        single.close()
    return np.array(obs_all, np.float32), np.array(act_all, np.float32), np.array(changed)


def pretrain(model, obs, acts, epochs=20, batch_size=256, lr=1e-3, log_std=-1.5, seed=0,
             changed=None, change_weight=1.0):
    """Fit ``model.policy``'s mean action to ``acts`` on ``obs`` (normalised as the model's
    ``VecNormalize`` will, whose statistics are set from ``obs``), the samples marked
    ``changed`` weighted ``change_weight`` times the others; returns the final (unweighted)
    mean squared error, the fraction of actions whose sign it matches, and with ``changed``
    that fraction on the changed samples."""
    import torch

    norm = model.get_vec_normalize_env()
    x = obs
    if norm is not None:
        norm.obs_rms.mean = obs.mean(axis=0).astype(np.float64)
        norm.obs_rms.var = obs.var(axis=0).astype(np.float64)
        norm.obs_rms.count = float(len(obs))
        x = norm.normalize_obs(obs)
    policy = model.policy
    dev = policy.device
    X = torch.as_tensor(x, dtype=torch.float32, device=dev)
    Y = torch.as_tensor(acts, dtype=torch.float32, device=dev)
    if change_weight <= 0 or not np.isfinite(change_weight):
        raise ValueError(f"change_weight must be a positive number, got {change_weight}")
    mark = np.zeros(len(obs), bool) if changed is None else np.asarray(changed, bool)
    if mark.shape != (len(obs),):
        raise ValueError(f"changed has shape {mark.shape}, expected ({len(obs)},)")
    W = torch.as_tensor(np.where(mark, change_weight, 1.0), dtype=torch.float32, device=dev)
    opt = torch.optim.Adam(policy.parameters(), lr=lr)
    gen = torch.Generator().manual_seed(seed)
    for _ in range(epochs):
        for idx in torch.randperm(len(X), generator=gen).split(batch_size):
            mean = policy.get_distribution(X[idx]).distribution.mean
            w = W[idx]
            loss = (w[:, None] * (mean - Y[idx]) ** 2).mean() / w.mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
    with torch.no_grad():
        mean = policy.get_distribution(X).distribution.mean
        mse = float(((mean - Y) ** 2).mean())
        same = (torch.sign(mean) == torch.sign(Y)).float()
        agree = float(same.mean())
        out = {"mse": mse, "sign_agreement": agree, "samples": int(len(X))}
        if changed is not None:
            m = torch.as_tensor(mark, device=dev)
            out["changed"] = int(mark.sum())
            out["change_weight"] = float(change_weight)
            out["sign_agreement_changed"] = float(same[m].mean()) if mark.any() else None
        if hasattr(policy, "log_std"):
            policy.log_std.fill_(log_std)
    return out


def clone_agreement(model, normalizer, env_id, env_kwargs, marl_kwargs, make_expert, seeds):
    """Where a multi-agent clone departs from its expert, on the clone's own episodes.

    The clone acts; the expert is fed the same states, its guard memory set each step to the
    regions the clone has guarded (``guarded``: commanded below 0), and says what it would do.
    Returns counts of sign agreement on the expert's three kinds of sample: ``on`` (it switches a
    guard on), ``hold`` (a guard already on) and ``free``, and the clone's returns."""
    from .loading import sb3_policy
    from .rollouts import make_env, policy_step

    single = make_env(env_id, {**env_kwargs, "flat": True})
    env = make_env(env_id, env_kwargs, marl=True, marl_kwargs={**marl_kwargs, "flat": True})
    clone = sb3_policy(model, "clone", normalizer=normalizer)(env)
    counts = {f"{k}_{x}": 0 for k in ("on", "hold", "free") for x in ("agree", "n")}
    returns = []
    try:
        for seed in seeds:
            expert = make_expert(single)
            expert.reset(seed)
            obs, _ = env.reset(seed=seed)
            total = 0.0
            while env.agents:
                before = expert.guarded.reshape(-1).copy()
                t = np.asarray(expert.act(env.state()), np.float32).reshape(-1)
                a, obs, reward, _, _ = policy_step(env, clone, obs)
                same = np.sign(a) == np.sign(t)
                for kind, m in (("on", (t < 0) & ~before), ("hold", (t < 0) & before),
                                ("free", t >= 0)):
                    counts[f"{kind}_n"] += int(m.sum())
                    counts[f"{kind}_agree"] += int(same[m].sum())
                expert.guarded = (a < 0).reshape(expert.guarded.shape)
                total += reward
            returns.append(total)
    finally:
        env.close()
        single.close()
    return {**counts, "returns": returns}


def main(argv=None):
    """``python -m agents.imitation agreement RUN --seeds A-B --bank-seed 1``: a multi-agent
    clone's agreement with its expert by kind of sample (``clone_agreement``)."""
    import argparse
    import json
    from pathlib import Path

    from .controllers import reference_policies
    from .loading import load_run, run_config_of
    from .rollouts import parse_seeds

    p = argparse.ArgumentParser(description=clone_agreement.__doc__.split("\n")[0])
    p.add_argument("what", choices=("agreement",))
    p.add_argument("run", help="a multi-agent run folder (model.zip, vecnormalize.pkl)")
    p.add_argument("--references", default=None,
                   help="references.json of the expert (default: the run's --imitate)")
    p.add_argument("--seeds", default="2000-2015")
    p.add_argument("--bank-seed", type=int, default=1)
    a = p.parse_args(argv)
    model, norm, path = load_run(a.run)
    cfg = json.loads(Path(run_config_of(path)).read_text())
    if not cfg.get("marl"):
        raise SystemExit(f"{a.run} is not a multi-agent run")
    refs = a.references or cfg.get("imitation", {}).get("references")
    if refs is None:
        raise SystemExit("give --references: the run was not cloned from one")
    if Path(refs).suffix != ".json":  # the kinds of sample are the feedback controller's guards
        raise SystemExit(f"{a.run} was cloned from the model {refs}; the agreement by kind of "
                         f"sample needs a feedback controller's references.json (--references)")
    marl_kwargs = {k: v for k, v in cfg["marl_kwargs"].items() if k != "flat"}
    out = clone_agreement(model, norm, cfg["env"], {**cfg["env_kwargs"], "bank_seed": a.bank_seed},
                          marl_kwargs, reference_policies(refs)["feedback"], parse_seeds(a.seeds))
    for kind in ("on", "hold", "free"):
        n = out[f"{kind}_n"]
        print(f"{kind:>5}: {out[f'{kind}_agree']} / {n} signs agree"
              + (f" ({out[f'{kind}_agree'] / n:.0%})" if n else ""))
    print(f"return: mean {np.mean(out['returns']):.2f} over {len(out['returns'])} seeds")
    return out


if __name__ == "__main__":
    main()
