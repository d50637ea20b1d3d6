"""The one env factory: every part of the package (the multi-agent env, the agents, training,
the benchmark) builds its environments here.

``make(task, route=..., **options)``:

=============  =============================================================================
route          what it returns
=============  =============================================================================
``"single"``   ``gymnasium.make(id, **options)``: the task with the registered wrappers (its
               ``TimeLimit`` at ``max_episode_steps``)
``"task"``     the bare task env (no wrapper), what the multi-agent env drives
``"vector"``   ``gymnasium.make_vec(id, num_envs)``: the native vector env
               (``vectorization_mode`` overrides: ``"sync"``, ``"async"``)
``"sb3"``      a stable-baselines3 ``VecEnv`` of ``num_envs`` copies: the native vector env
               (``envs.sb3.SB3VecEnv``)
``"marl"``     the PettingZoo parallel env (``vertex_env.marl.parallel_env``)
=============  =============================================================================

``task`` is a registered id (``"vertex_env/Nematic-v1"``) or its short form
(``"Nematic-v1"``); the ids are those of ``vertex_env.registry``, which holds ``task_id``,
``task_env`` and ``has_native_vector`` (also importable from here). The module sits above the
envs and the multi-agent layer: it imports ``vertex_env.marl`` for the ``"marl"`` route, and
neither of them imports it.
"""
from __future__ import annotations

from ..registry import ConfigError, has_native_vector, task_env, task_id

ROUTES = ("single", "task", "vector", "sb3", "marl")
__all__ = ["ROUTES", "make", "task_id", "task_env", "has_native_vector"]


def make(task: str, route: str = "single", num_envs: int = 1, *, seed=None,
         vectorization_mode=None, **options):
    """An environment of ``task`` along ``route`` (see the module docstring). ``seed``: for
    ``"sb3"``, env ``k`` resets with ``seed + k`` first."""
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
        mode = vectorization_mode or "vector_entry_point"
        return gym.make_vec(env_id, num_envs, vectorization_mode=mode, **options)
    # route == "sb3"
    from .sb3 import make_sb3_vec_env

    return make_sb3_vec_env(env_id, num_envs, seed=seed, **options)
