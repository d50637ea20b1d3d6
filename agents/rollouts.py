"""Rollouts: any policy on a task over N seeds, one ``Result`` per policy.

    from agents.rollouts import compare
    from agents.loading import load_run, sb3_policy
    model, norm, _ = load_run("runs/ppo/seed0")          # best model + its VecNormalize
    results = compare({"constant": "constant", "feedback": "feedback",
                       "ppo": sb3_policy(model, normalizer=norm)},
                      "vertex_env/Nematic-v1", env_kwargs=dict(nx=12, ny=12, flat=True),
                      seeds=range(1000, 1010))

Measures (per episode; ``Result.summary`` holds their mean over the seeds with a Student-t 95%
interval, ``mean +- t_{0.975, n-1} sd / sqrt(n)``):

* ``return``: the sum of the task env's reward over the episode (in the multi-agent route the
  global task reward, ``info["task_reward"]``, whatever the agents were trained on);
* ``final_S``: the nematic order S after the last step (``info["S"]``); ``final_S_direction``
  on NematicDirected;
* ``final_distance``: DefectPlacement only: the distance from the target to the nearest +1
  defect after the last step; an episode ending with no +1 defect counts the largest distance
  on the box (half its diagonal) so that the mean stays finite;
* ``final_order``, ``final_plus``: GlobalOrder only: the global order |<e^{2i psi}>| and the
  number of +1 defects after the last step;
* ``failed``: 1 if the episode ended in a numerical failure;
* ``success``: 1 if the episode succeeded: ``info["is_success"]`` after the last step where the
  task defines it (DefectPlacement), else 1 if it did not fail (Disturbance: the tissue stayed
  intact); reported with a Wilson interval (``stats.success_interval``).

Every policy sees the same seeds, so the same initial tissues (``reset(seed=s)``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from vertex_env.envs import factory

from .baselines import BASELINES, EnvSpec, Policy
from .stats import mean_ci

DEFAULT_ID = "vertex_env/Nematic-v1"
DEFAULT_SEEDS = tuple(range(1000, 1010))  # away from the training seeds (small integers)
MEASURES = ("return", "final_S", "final_S_direction", "final_distance", "final_order",
            "final_plus", "failed", "success")


# ---------------------------------------------------------------------------- envs
def make_env(env_id, env_kwargs=None, marl=False, marl_kwargs=None):
    """The env a policy runs on: a Gymnasium env, or with ``marl`` the parallel env
    (``vertex_env.envs.factory.make``; an option in both ``env_kwargs`` and ``marl_kwargs``,
    such as a single-agent run's ``flat``, takes the multi-agent value)."""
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


def run_episode(env, policy: Policy, seed: int, by_index=False) -> dict:
    """One episode of ``policy`` on ``env`` from ``reset(seed=seed)``; its measures. With
    ``by_index`` the start state is bank state ``seed`` (``options={"start_index": seed}``):
    distinct seeds then start from distinct tissues, where seeds drawn from a 64-state bank
    repeat a state about once in four draws of 16 and fifteen times in 50."""
    policy.reset(seed)
    obs, info = env.reset(seed=seed, options={"start_index": int(seed)} if by_index else None)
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
            "final_distance": float(d),
            "final_order": float(info.get("global_order", math.nan)),
            "final_plus": float(info.get("plus_defects", math.nan)),
            "failed": float(info["failure"] is not None),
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
        self.summary = {m: mean_ci([e.get(m, math.nan) for e in self.episodes])
                        for m in MEASURES}


def shown_measures(results) -> list:
    """The measures a table or plot of ``results`` shows: the return, S, the directed S and the
    distance where some result has them, the failures."""
    cols = ["return", "final_S"]
    if any(math.isfinite(r.summary["final_S_direction"][0]) for r in results):
        cols.append("final_S_direction")
    for key in ("final_distance", "final_order", "final_plus"):
        if any(math.isfinite(r.summary[key][0]) for r in results):
            cols.append(key)
    return cols + ["failed"]


def evaluate(policy, env_id, env_kwargs=None, seeds=DEFAULT_SEEDS, marl=False,
             marl_kwargs=None, name=None, env=None, by_index=False) -> Result:
    """Run ``policy`` (a ``Policy``, a baseline name, or a function ``env -> Policy``) on
    ``env_id`` once per seed (``by_index``: seed = bank state, ``run_episode``); returns a
    ``Result``."""
    own = env is None
    if own:
        env = make_env(env_id, env_kwargs, marl, marl_kwargs)
    try:
        if isinstance(policy, str):
            policy = BASELINES[policy](EnvSpec.of(env))
        elif not isinstance(policy, Policy) and callable(policy):
            policy = policy(env)
        episodes = [run_episode(env, policy, s, by_index) for s in seeds]
    finally:
        if own:
            env.close()
    return Result(name or policy.name, episodes)


def compare(policies: dict, env_id, env_kwargs=None, seeds=DEFAULT_SEEDS, marl=False,
            marl_kwargs=None, progress=None, by_index=False) -> list:
    """``evaluate`` for each ``name -> policy`` (same seeds); a list of ``Result``."""
    out = []
    for name, policy in policies.items():
        if progress:
            progress(f"evaluating {name} on {len(seeds)} seeds")
        out.append(evaluate(policy, env_id, env_kwargs, seeds, marl, marl_kwargs, name=name,
                            by_index=by_index))
    return out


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
