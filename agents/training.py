"""Training machinery behind ``train.py``: the training and evaluation ``VecEnv``s
(single-agent or parameter-shared multi-agent), normalisation, the validation callback, the
episode log, the learning curve, the run folder.

A run folder ``DIR/seed<k>`` (one per training seed) holds:

==========================  =====================================================================
``run_config.json``         the command's arguments, the hyperparameters, the env options
``model.zip``               the final model
``vecnormalize.pkl``        its ``VecNormalize`` statistics (``agents.loading`` loads them)
``best_model.zip``          the model best on the validation seeds (``ValidationCallback``;
                            multi-agent: ``HarnessValidation``), with
``best_vecnormalize.pkl``   the statistics it was evaluated with
``evaluations.npz``         the validation returns at every evaluation (``EvalCallback``'s format)
``checkpoints/``            ``{algo}_{steps}_steps.zip`` (and SAC's replay buffer, and the
                            ``VecNormalize`` statistics) every ``--checkpoint-freq`` timesteps
``tb/``                     TensorBoard logs (``tensorboard --logdir DIR``: every seed)
``monitor/``                SB3 ``VecMonitor`` / ``Monitor`` CSVs
``episodes.csv``            every training episode: timesteps so far, return, length, S
``learning_curve.png``      training returns and validation means against timesteps
``evaluation.*``            the test evaluation (``agents.reports.write_report``)
==========================  =====================================================================

Start states are kept apart: training draws from bank 0 (``bank_seed=0``),
validation from bank 1, the test evaluation from bank 2, so no validation or test episode starts
from a tissue seen in training.
"""
from __future__ import annotations

import csv
import functools
import math
from pathlib import Path

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback, EvalCallback
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecMonitor, VecNormalize

from vertex_env.envs import factory

from . import loading, rollouts
from .loading import load_normalizer  # noqa: F401  (train.py and the tests read it here)

TRAIN_BANK, VALIDATION_BANK, TEST_BANK = 0, 1, 2


def with_bank(env_id, env_kwargs, bank_seed):
    """``env_kwargs`` with the start-state bank of a role (``env_id``: kept for the callers; every
    id starts from a bank)."""
    return {**env_kwargs, "bank_seed": bank_seed}


# ---------------------------------------------------------------------------- envs
def _joint_env(env_id, env_kwargs, marl_kwargs):
    from vertex_env.marl.sb3 import JointEnv

    return JointEnv(factory.make(env_id, "marl", **env_kwargs, **{**marl_kwargs, "flat": True}))


def make_vec_env(env_id, env_kwargs, n_envs=1, seed=0, marl=False, marl_kwargs=None,
                 vec="auto", monitor_dir=None, monitor_tag="run"):
    """The ``VecEnv`` of ``n_envs`` copies of the task, monitored (``VecMonitor``).

    Single-agent: one native vector env (``envs.sb3.SB3VecEnv``) whatever ``vec`` says.
    Multi-agent (``marl``): ``n_envs`` copies of the parallel env, one slot per agent
    (``AgentVecEnv``), one policy for every agent, in processes (``vec="auto"`` or
    ``"subproc"``: ``SubprocVecEnv``) or in this one (``"dummy"`` or ``"native"``).
    """
    mdir = None if monitor_dir is None else Path(monitor_dir)
    if mdir is not None:
        mdir.mkdir(parents=True, exist_ok=True)
    if vec not in ("auto", "native", "subproc", "dummy"):
        raise ValueError(f"vec must be auto, native, subproc or dummy, got {vec!r}")
    if marl:
        from vertex_env.marl.sb3 import AgentVecEnv

        cls = SubprocVecEnv if vec in ("auto", "subproc") and n_envs > 1 else DummyVecEnv
        fns = [functools.partial(_joint_env, env_id, env_kwargs, marl_kwargs or {})
               for _ in range(n_envs)]
        venv = AgentVecEnv(cls(fns))
        venv.seed(seed)
        return VecMonitor(venv, None if mdir is None else str(mdir / f"{monitor_tag}_agents"),
                          info_keywords=("S",))
    venv = factory.make(env_id, "sb3", n_envs, seed=seed, **env_kwargs)
    return VecMonitor(venv, None if mdir is None else str(mdir / f"{monitor_tag}_native"),
                      info_keywords=("S",))


def set_threads(torch_threads=1, numba_threads=1):
    """Thread counts of a training process. Numba's OpenMP pool sets the process's OpenMP thread
    count to its own when it starts (measured: ``torch.get_num_threads()`` 1 -> 2 after the first
    parallel kernel), which undid ``torch.set_num_threads``: torch then trained on more threads
    than asked (other float sums, and three runs on two cores six times slower). So the pool is
    started first (``numba.set_num_threads`` starts it), then torch's count is set."""
    import numba
    import torch

    numba.set_num_threads(max(1, min(int(numba_threads), numba.config.NUMBA_NUM_THREADS)))
    torch.set_num_threads(max(1, int(torch_threads)))


def normalized(venv, normalize, gamma, training=True):
    """``venv`` in ``VecNormalize`` (``normalize``: its keyword arguments, or None: as is)."""
    if normalize is None:
        return venv
    kw = {"gamma": gamma, **normalize}
    out = VecNormalize(venv, **kw)
    if not training:
        out.training = False
        out.norm_reward = False
    return out


# ---------------------------------------------------------------------------- callbacks
class SaveVecNormalize(BaseCallback):
    """Saves the training env's ``VecNormalize`` statistics to ``path`` (used when the
    ``EvalCallback`` finds a new best model, and beside every checkpoint)."""

    def __init__(self, path):
        super().__init__()
        self.path = Path(path)

    def _on_step(self) -> bool:
        norm = self.model.get_vec_normalize_env()
        if norm is not None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            norm.save(str(self.path))
        return True


class ValidationCallback(EvalCallback):
    """``EvalCallback`` that re-seeds its env before every evaluation, so every evaluation
    plays the same validation episodes (the best model is chosen on one fixed set)."""

    def __init__(self, eval_env, validation_seed, **kwargs):
        super().__init__(eval_env, **kwargs)
        self.validation_seed = int(validation_seed)

    def _on_step(self) -> bool:
        if self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
            self.eval_env.seed(self.validation_seed)
        return super()._on_step()


class HarnessValidation(BaseCallback):
    """Validation through ``agents.rollouts`` (the harness that tests the models): every
    ``eval_freq`` calls, and once before training (a resumed model is a candidate too), the
    current policy plays the validation ``seeds`` deterministically with the training env's
    current normalisation (``start_candidate=False``: the start is validated and recorded but
    not a candidate); the best mean task return is saved as ``best_model.zip`` with
    ``best_vecnormalize.pkl``, every evaluation appended to ``evaluations.npz`` (the format of
    ``EvalCallback``). Used for the multi-agent route, whose vectorised env counts agents, not
    episodes, so ``EvalCallback`` would average agent returns over mixed episodes."""

    def __init__(self, env_id, env_kwargs, seeds, eval_freq, out, marl=True, marl_kwargs=None,
                 verbose=0, start_candidate=True):
        super().__init__(verbose)
        self.start_candidate = bool(start_candidate)
        self.env_id, self.env_kwargs, self.seeds = env_id, dict(env_kwargs), list(seeds)
        self.eval_freq, self.out = int(eval_freq), Path(out)
        self.marl, self.marl_kwargs = marl, dict(marl_kwargs or {})
        self.best = -math.inf
        self.timesteps, self.results, self.lengths = [], [], []

    def _validate(self):
        norm = self.model.get_vec_normalize_env()  # normalize_obs reads, never updates
        result = rollouts.evaluate(loading.sb3_policy(self.model, "validation", normalizer=norm),
                                   self.env_id, self.env_kwargs, self.seeds, self.marl,
                                   self.marl_kwargs)
        returns = [e["return"] for e in result.episodes]
        self.timesteps.append(self.num_timesteps)
        self.results.append(returns)
        self.lengths.append([e["steps"] for e in result.episodes])
        np.savez(self.out / "evaluations.npz", timesteps=np.asarray(self.timesteps),
                 results=np.asarray(self.results), ep_lengths=np.asarray(self.lengths))
        mean = float(np.mean(returns))
        if self.verbose:
            print(f"validation at {self.num_timesteps}: {mean:.3f} (best {self.best:.3f})")
        if len(self.results) == 1 and not self.start_candidate:
            return  # recorded, not a candidate: the start's score may itself be a selected maximum
        if mean > self.best:
            self.best = mean
            self.model.save(self.out / "best_model.zip")
            if norm is not None:
                norm.save(str(self.out / "best_vecnormalize.pkl"))

    def _on_training_start(self):
        self.out.mkdir(parents=True, exist_ok=True)
        self._validate()

    def _on_step(self) -> bool:
        if self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
            self._validate()
        return True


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


def read_validation(path):
    """(timesteps, mean return, std) of an ``EvalCallback`` log (``evaluations.npz``)."""
    path = Path(path)
    if not path.exists():
        return None
    data = np.load(path)
    results = np.asarray(data["results"], float)
    return data["timesteps"], results.mean(axis=1), results.std(axis=1)


def plot_learning_curve(episodes_csv, path, baselines=None, title=None, window=None,
                        agents_per_step=1, validation=None):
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
    if validation is not None and len(validation[0]):
        vt, vm, vs = validation
        ax.errorbar(np.asarray(vt) / agents_per_step, vm, yerr=vs, fmt="o-", ms=3, lw=1,
                    color="#ff7f0e", capsize=2, label="validation (mean, sd)")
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
