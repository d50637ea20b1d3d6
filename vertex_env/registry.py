"""The task ids of the package and where their classes live: the one table that the Gymnasium
envs (``vertex_env.envs``), the multi-agent envs (``vertex_env.marl``) and the agents read.

It imports neither ``vertex_env.envs`` nor ``vertex_env.marl`` (both import it), and nothing
heavy at import: gymnasium only inside ``register_envs`` and ``task_env``, which find the
classes by their entry-point strings.

``import vertex_env.envs`` registers every id with Gymnasium (``register_envs``); without it,
``gymnasium.make("vertex_env.envs:vertex_env/Nematic-v1")`` imports the module first.
"""
from __future__ import annotations

import re

PREFIX = "vertex_env/"

# id -> (entry point, registration kwargs, max_episode_steps, vector entry point)
ENV_IDS = {
    "vertex_env/Nematic-v1": ("vertex_env.envs.nematic:NematicEnv", {}, 50,
                              "vertex_env.envs.native_vector:NematicVectorEnv"),
    "vertex_env/NematicDirected-v1": ("vertex_env.envs.nematic:NematicEnv",
                                      {"direction": "random"}, 50,
                                      "vertex_env.envs.native_vector:NematicVectorEnv"),
    "vertex_env/DefectPlacement-v1": ("vertex_env.envs.defect_placement:DefectPlacementEnv", {},
                                      100,
                                      "vertex_env.envs.native_vector:DefectPlacementVectorEnv"),
    "vertex_env/GlobalOrder-v1": ("vertex_env.envs.global_order:GlobalOrderEnv", {}, 200,
                                  "vertex_env.envs.native_vector:GlobalOrderVectorEnv"),
    "vertex_env/Disturbance-v1": ("vertex_env.envs.disturbance:DisturbanceEnv", {}, 50,
                                  "vertex_env.envs.native_vector:DisturbanceVectorEnv"),
    "vertex_env/TwoDisturbances-v1": ("vertex_env.envs.disturbance:TwoDisturbancesEnv", {}, 50,
                                      "vertex_env.envs.native_vector:TwoDisturbancesVectorEnv"),
}
# the multi-agent (PettingZoo) versions: every task, one agent per region of its zeta grid
MARL_IDS = tuple(ENV_IDS)
DEFAULT_ID = "vertex_env/Nematic-v1"


class ConfigError(ValueError):
    """An env option is unknown, out of range, or cannot change at ``reset`` (also raised for a
    task name that is not an id; ``vertex_env.envs.ConfigError`` is this class)."""


def task_id(task: str) -> str:
    """The full id of a task name (the prefix ``vertex_env/`` may be left out)."""
    full = task if str(task).startswith(PREFIX) else f"{PREFIX}{task}"
    if full not in ENV_IDS:
        raise ConfigError(f"task must be one of {list(ENV_IDS)} (the prefix {PREFIX!r} may be "
                          f"left out), got {task!r}")
    return full


def has_native_vector(task: str) -> bool:
    """Whether the id has a native vector env (every id has one now)."""
    return ENV_IDS[task_id(task)][3] is not None


def max_episode_steps(task: str):
    """The registered horizon of an id."""
    return ENV_IDS[task_id(task)][2]


def env_name(task: str) -> str:
    """The PettingZoo-style name of a task: ``vertex_env/NematicDirected-v1`` ->
    ``nematic_directed_v1``."""
    base, version = task_id(task)[len(PREFIX):].rsplit("-", 1)
    return re.sub(r"(?<!^)(?=[A-Z])", "_", base).lower() + "_" + version


def task_env(task: str, render_mode=None, config=None, **options):
    """The bare task env of an id (its class with the id's registration kwargs and
    ``options``), without Gymnasium's wrappers; the class is loaded from its entry point."""
    from gymnasium.envs.registration import load_env_creator

    entry_point, kwargs = ENV_IDS[task_id(task)][:2]
    return load_env_creator(entry_point)(render_mode=render_mode, config=config,
                                         **{**kwargs, **options})


def register_envs() -> list:
    """Register every id with Gymnasium (idempotent); returns the ids. ``import
    vertex_env.envs`` calls it, and so does Gymnasium for the ``gymnasium.envs`` entry point
    in the versions that read plugin entry points."""
    from gymnasium.envs.registration import register, registry

    for env_id, (entry_point, kwargs, horizon, vector_entry_point) in ENV_IDS.items():
        if env_id not in registry:
            register(id=env_id, entry_point=entry_point, kwargs=dict(kwargs),
                     max_episode_steps=horizon, vector_entry_point=vector_entry_point)
    return list(ENV_IDS)
