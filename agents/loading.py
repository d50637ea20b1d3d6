"""Saved models: a stable-baselines3 model and the ``VecNormalize`` statistics saved beside it,
as a policy of the evaluation (``sb3_policy``).

    from agents.loading import load_run, sb3_policy
    model, norm, path = load_run("models/disturbance/ppo_bc/seed0")   # its best model
    policy = sb3_policy(model, "ppo", normalizer=norm)                # env -> SB3Policy
"""
from __future__ import annotations

import pickle
import re
from pathlib import Path

from .baselines import EnvSpec, SB3Policy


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


def load_normalizer(path):
    """The ``VecNormalize`` statistics saved beside a model (no env attached), frozen; or None
    if there is no such file."""
    path = Path(path)
    if not path.exists():
        return None
    with open(path, "rb") as f:
        norm = pickle.load(f)
    norm.training = False
    norm.norm_reward = False
    return norm


def sb3_policy(model, name="ppo", deterministic=True, normalizer=None):
    """A function ``env -> SB3Policy`` (for ``rollouts.evaluate`` / ``compare``);
    ``normalizer``: the model's ``VecNormalize`` statistics (or None)."""
    return lambda env: SB3Policy(EnvSpec.of(env), model, deterministic, name, normalizer)


def load_run(path, algo=None):
    """A saved model and the ``VecNormalize`` statistics saved beside it: for ``DIR/model.zip``
    ``DIR/vecnormalize.pkl``, for ``DIR/best_model.zip`` ``DIR/best_vecnormalize.pkl``, for a
    checkpoint ``DIR/checkpoints/ppo_N_steps.zip`` SB3's ``ppo_vecnormalize_N_steps.pkl``; a run
    folder means its best model (or the final one). Returns (model, normalizer or None, path)."""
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
