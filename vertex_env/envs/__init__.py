"""Gymnasium environments of the shape-tension vertex model.

``import vertex_env`` registers them (``register_envs()``):

==============================  ==================================================================
id                              task
==============================  ==================================================================
``vertex_env/Nematic-v0``       raise the nematic order S of the tissue quickly
``vertex_env/NematicDirected-v0``  the same, for order along a direction drawn at each reset
``vertex_env/DefectPlacement-v0``  a +1 defect at a target position, few stray defects
==============================  ==================================================================

Without importing the package first: ``gymnasium.make("vertex_env:vertex_env/Nematic-v0")``.
The class docstrings (``NematicEnv``, ``DefectPlacementEnv``) are the documentation: spaces,
rewards, termination, options. Modules: ``base`` (episode loop, spaces, failures), ``nematic``,
``defect_placement`` (tasks), ``config`` (options and their checks), ``render`` (frames),
``vector`` (a vector env whose tissues advance in one compiled call).
"""
from .config import ConfigError
from .base import VertexEnv
from .defect_placement import DefectPlacementEnv
from .nematic import NematicEnv
from .vector import BatchedVectorEnv, batched_vector_env

ENV_IDS = {
    "vertex_env/Nematic-v0": ("vertex_env.envs.nematic:NematicEnv", {}),
    "vertex_env/NematicDirected-v0": ("vertex_env.envs.nematic:NematicEnv",
                                      {"direction": "random"}),
    "vertex_env/DefectPlacement-v0": ("vertex_env.envs.defect_placement:DefectPlacementEnv", {}),
}


def register_envs() -> list:
    """Register the ids above with Gymnasium (idempotent); returns the ids."""
    from gymnasium.envs.registration import register, registry

    for env_id, (entry_point, kwargs) in ENV_IDS.items():
        if env_id not in registry:
            register(id=env_id, entry_point=entry_point, kwargs=dict(kwargs))
    return list(ENV_IDS)


__all__ = ["NematicEnv", "DefectPlacementEnv", "VertexEnv", "ConfigError", "register_envs",
           "ENV_IDS", "BatchedVectorEnv", "batched_vector_env"]
