"""Training machinery behind ``train.py``: vectorised envs (single-agent or parameter-shared
multi-agent), the episode log, the learning curve, the run folder.

A run folder ``DIR`` holds:

==========================  =====================================================================
``run_config.json``         the command's arguments, the env options, the route
``model.zip``               the final model
``checkpoints/``            ``{algo}_{steps}_steps.zip`` (and SAC's replay buffer) every
                            ``--checkpoint-freq`` timesteps
``tb/``                     TensorBoard logs (``tensorboard --logdir DIR/tb``)
``monitor/``                SB3 ``Monitor`` / ``VecMonitor`` CSVs (one set per run or resume)
``episodes.csv``            every training episode: timesteps so far, return, length (appended
                            across resumes; the learning curve's data)
``learning_curve.png``      training returns against timesteps, with the baselines' evaluation
``evaluation.*``            the final evaluation (``agents.evaluation.write_report``)
==========================  =====================================================================
"""
from __future__ import annotations

import csv
import functools
import math
from pathlib import Path

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecMonitor


# ---------------------------------------------------------------------------- envs
def _single_env(env_id, env_kwargs, monitor_file):
    import gymnasium as gym

    import vertex_env  # noqa: F401  (registers the ids in a fresh subprocess)

    env = gym.make(env_id, **env_kwargs)
    info_keywords = ("S",)
    return Monitor(env, monitor_file, info_keywords=info_keywords)


def _joint_env(env_id, env_kwargs, marl_kwargs):
    from vertex_env.marl import VertexParallelEnv
    from vertex_env.marl.sb3 import JointEnv

    return JointEnv(VertexParallelEnv(env_id, **env_kwargs, **{**marl_kwargs, "flat": True}))


def make_vec_env(env_id, env_kwargs, n_envs=1, seed=0, marl=False, marl_kwargs=None,
                 subprocess=True, monitor_dir=None, monitor_tag="run"):
    """The training ``VecEnv``: ``n_envs`` copies of the task, in subprocesses
    (``SubprocVecEnv``) or in process (``DummyVecEnv``), monitored.

    Single-agent: one slot per copy, each wrapped in ``Monitor``. Multi-agent (``marl``): the
    copies are ``vertex_env.marl`` parallel envs, one slot per agent (``AgentVecEnv``), one
    policy shared by every agent, monitored per slot with ``VecMonitor``.
    """
    cls = SubprocVecEnv if subprocess and n_envs > 1 else DummyVecEnv
    mdir = None if monitor_dir is None else Path(monitor_dir)
    if mdir is not None:
        mdir.mkdir(parents=True, exist_ok=True)
    if marl:
        from vertex_env.marl.sb3 import AgentVecEnv

        fns = [functools.partial(_joint_env, env_id, env_kwargs, marl_kwargs or {})
               for _ in range(n_envs)]
        venv = AgentVecEnv(cls(fns))
        venv = VecMonitor(venv, None if mdir is None else str(mdir / f"{monitor_tag}_agents"),
                          info_keywords=("S",))
    else:
        fns = [functools.partial(_single_env, env_id, env_kwargs,
                                 None if mdir is None else str(mdir / f"{monitor_tag}_env{k}"))
               for k in range(n_envs)]
        venv = cls(fns)
    venv.seed(seed)
    return venv


# ---------------------------------------------------------------------------- episode log
class EpisodeLog(BaseCallback):
    """Appends every finished training episode (from ``info["episode"]`` of ``Monitor`` /
    ``VecMonitor``) to a CSV: ``timesteps, return, length, S``. In the multi-agent route one row
    per agent and episode."""

    def __init__(self, path):
        super().__init__()
        self.path = Path(path)

    def _on_training_start(self):
        new = not self.path.exists()
        self._f = open(self.path, "a", newline="")
        self._w = csv.writer(self._f)
        if new:
            self._w.writerow(["timesteps", "return", "length", "S"])

    def _on_step(self) -> bool:
        for info in self.locals.get("infos", ()):
            ep = info.get("episode")
            if ep is not None:
                self._w.writerow([self.num_timesteps, float(ep["r"]), int(ep["l"]),
                                  float(info.get("S", math.nan))])
        return True

    def _on_rollout_end(self):
        self._f.flush()

    def _on_training_end(self):
        self._f.close()


def read_episodes(path):
    rows = list(csv.DictReader(open(path)))
    t = np.array([float(r["timesteps"]) for r in rows])
    ret = np.array([float(r["return"]) for r in rows])
    return t, ret


def plot_learning_curve(episodes_csv, path, baselines=None, title=None, window=None,
                        agents_per_step=1):
    """Training episode returns against timesteps (points and a running mean over ``window``
    episodes, default 1/40 of them and at least 20), with a band per baseline (its evaluation
    mean and 95% interval). ``agents_per_step``: timesteps per env step
    (the number of agents in the multi-agent route), to label the env-step axis."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    t, ret = read_episodes(episodes_csv) if Path(episodes_csv).exists() else (np.zeros(0),) * 2
    fig, ax = plt.subplots(figsize=(6.0, 3.6))
    x = t / agents_per_step
    if len(t):
        order = np.argsort(t, kind="stable")
        x, ret = x[order], ret[order]
        shown = slice(None, None, max(1, len(ret) // 2000))  # at most ~2000 points drawn
        ax.plot(x[shown], ret[shown], ".", ms=2, color="#9ab", alpha=0.5,
                label="training episodes")
        k = max(1, min(window or max(20, len(ret) // 40), len(ret)))
        run = np.convolve(ret, np.ones(k) / k, mode="valid")
        ax.plot(x[k - 1:], run, color="#1f4e79", lw=2, label=f"running mean ({k})")
    colours = ["#d62728", "#7f7f7f", "#2ca02c", "#9467bd", "#ff7f0e"]
    for (name, (m, lo, hi)), c in zip((baselines or {}).items(), colours):
        if not math.isfinite(m):
            continue
        ax.axhline(m, color=c, lw=1.2, ls="--", label=f"{name} (eval)")
        if math.isfinite(lo):
            ax.axhspan(lo, hi, color=c, alpha=0.12)
    ax.set_xlabel("env steps" if agents_per_step == 1 else
                  f"env steps (one env step = {agents_per_step} agent steps)")
    ax.set_ylabel("episode return")
    if title:
        ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return Path(path)
