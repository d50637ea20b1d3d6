"""The one env factory: every part of the package (the multi-agent env, the agents, training,
the benchmark) builds its environments here.

``make(task, route=..., **options)``:

=============  =============================================================================
route          what it returns
=============  =============================================================================
``"single"``   ``gymnasium.make(id, **options)``: the task with the registered wrappers (its
               ``TimeLimit`` at ``max_episode_steps``)
``"task"``     the bare task env (no wrapper), what the multi-agent env drives
``"vector"``   ``gymnasium.make_vec(id, num_envs)``: the native vector env for the -v1 ids,
               ``SyncVectorEnv`` for the others (``vectorization_mode`` overrides)
``"sb3"``      a stable-baselines3 ``VecEnv`` of ``num_envs`` copies: the native vector env
               (``envs.sb3.SB3VecEnv``) for the -v1 ids, ``SubprocVecEnv`` (``DummyVecEnv``
               with ``subprocess=False``) of ``Monitor``-ed envs for the others
``"marl"``     the PettingZoo parallel env (``vertex_env.marl.parallel_env``)
=============  =============================================================================

``task`` is a registered id (``"vertex_env/Nematic-v1"``) or its short form
(``"Nematic-v1"``).
"""
from __future__ import annotations

import functools

from .config import ConfigError

ROUTES = ("single", "task", "vector", "sb3", "marl")


def task_id(task: str) -> str:
    """The full id of a task name (the prefix ``vertex_env/`` may be left out)."""
    from . import ENV_IDS

    full = task if str(task).startswith("vertex_env/") else f"vertex_env/{task}"
    if full not in ENV_IDS:
        raise ConfigError(f"task must be one of {list(ENV_IDS)} (the prefix 'vertex_env/' may be "
                          f"left out), got {task!r}")
    return full


def has_native_vector(task: str) -> bool:
    """Whether the id has a native vector env (the -v1 ids)."""
    from . import ENV_IDS

    return ENV_IDS[task_id(task)][3] is not None


def task_env(task: str, render_mode=None, config=None, **options):
    """The bare task env of an id (its class with the id's registration kwargs and
    ``options``), without Gymnasium's wrappers."""
    from gymnasium.envs.registration import load_env_creator

    from . import ENV_IDS

    entry_point, kwargs = ENV_IDS[task_id(task)][:2]
    return load_env_creator(entry_point)(render_mode=render_mode, config=config,
                                         **{**kwargs, **options})


def _monitored(env_id, options, monitor_file, info_keywords):
    import gymnasium as gym
    from stable_baselines3.common.monitor import Monitor

    import vertex_env  # noqa: F401  (registers the ids in a fresh subprocess)

    return Monitor(gym.make(env_id, **options), monitor_file, info_keywords=info_keywords)


def make(task: str, route: str = "single", num_envs: int = 1, *, seed=None,
         vectorization_mode=None, subprocess=True, monitor_dir=None,
         info_keywords=("S",), **options):
    """An environment of ``task`` along ``route`` (see the module docstring). ``seed``: for
    ``"sb3"``, env ``k`` resets with ``seed + k`` first. ``monitor_dir``: for ``"sb3"`` with a
    -v0 id, one ``Monitor`` CSV per env there."""
    if route not in ROUTES:
        raise ConfigError(f"route must be one of {ROUTES}, got {route!r}")
    env_id = task_id(task)
    if route == "task":
        return task_env(env_id, **options)
    if route == "marl":
        from ..marl import parallel_env

        return parallel_env(env_id, **options)
    import gymnasium as gym

    if route == "single":
        return gym.make(env_id, **options)
    if route == "vector":
        mode = vectorization_mode or ("vector_entry_point" if has_native_vector(env_id)
                                      else "sync")
        return gym.make_vec(env_id, num_envs, vectorization_mode=mode, **options)
    # route == "sb3"
    if has_native_vector(env_id):
        from .sb3 import make_sb3_vec_env

        return make_sb3_vec_env(env_id, num_envs, seed=seed, **options)
    from pathlib import Path

    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    mdir = None if monitor_dir is None else Path(monitor_dir)
    if mdir is not None:
        mdir.mkdir(parents=True, exist_ok=True)
    fns = [functools.partial(_monitored, env_id, options,
                             None if mdir is None else str(mdir / f"env{k}"), info_keywords)
           for k in range(num_envs)]
    venv = (SubprocVecEnv if subprocess and num_envs > 1 else DummyVecEnv)(fns)
    if seed is not None:
        venv.seed(seed)
    return venv
