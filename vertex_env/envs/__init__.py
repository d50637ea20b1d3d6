"""Gymnasium environments of the shape-tension vertex model.

``import vertex_env`` registers them (``register_envs()``):

==============================  ==================================================================
id                              task
==============================  ==================================================================
``vertex_env/Nematic-v0``       raise the nematic order S of the tissue quickly
``vertex_env/NematicDirected-v0``  the same, for order along a direction drawn at each reset
``vertex_env/DefectPlacement-v0``  a +1 defect at a target position, few stray defects
``vertex_env/Nematic-v1``       the v1 versions (``v1``): Euler dt = 0.05, warmed-up start
``vertex_env/NematicDirected-v1``  states from a cached bank, the horizon registered as
``vertex_env/DefectPlacement-v1``  ``max_episode_steps``, one compiled measurement pass, and
                                a native vector env (``gymnasium.make_vec(id, num_envs=B,
                                vectorization_mode="vector_entry_point")``)
``vertex_env/Disturbance-v1``   keep the tissue intact at least activity when a hidden patch of
                                its cells turns extensile (``disturbance``; needs feedback)
``vertex_env/TwoDisturbances-v1``  the same with two patches at independent times and places
==============================  ==================================================================

Without importing the package first: ``gymnasium.make("vertex_env:vertex_env/Nematic-v0")``.
The class docstrings (``NematicEnv``, ``DefectPlacementEnv``, ``NematicEnvV1``,
``DefectPlacementEnvV1``) are the documentation: spaces, rewards, termination, options.
Modules: ``base`` (v0 episode loop, spaces, failures), ``nematic``, ``defect_placement`` (v0
tasks), ``v1`` (the v1 tasks), ``engine`` (the v1 control step of B tissues), ``measure`` (its
compiled measurement pass), ``bank`` (warmed-up start states), ``native_vector`` (the v1 vector
env), ``sb3`` (an SB3 ``VecEnv`` over it), ``factory`` (the one way to build any of them),
``zeta`` (the action -> zeta map), ``config`` (options and their checks), ``render`` (frames),
``vector`` (``BatchedVectorEnv``: ``SyncVectorEnv`` with the tissues batched, for any env).
"""
from .base import VertexEnv
from .config import ConfigError
from .defect_placement import DefectPlacementEnv
from .disturbance import DisturbanceEnvV1, TwoDisturbancesEnvV1
from .nematic import NematicEnv
from .v1 import DefectPlacementEnvV1, NematicEnvV1, VertexEnvV1
from .vector import BatchedVectorEnv, batched_vector_env
from .zeta import ZetaMap

# id -> (entry point, registration kwargs, max_episode_steps, vector entry point)
ENV_IDS = {
    "vertex_env/Nematic-v0": ("vertex_env.envs.nematic:NematicEnv", {}, None, None),
    "vertex_env/NematicDirected-v0": ("vertex_env.envs.nematic:NematicEnv",
                                      {"direction": "random"}, None, None),
    "vertex_env/DefectPlacement-v0": ("vertex_env.envs.defect_placement:DefectPlacementEnv", {},
                                      None, None),
    "vertex_env/Nematic-v1": ("vertex_env.envs.v1:NematicEnvV1", {}, 50,
                              "vertex_env.envs.native_vector:NematicVectorEnv"),
    "vertex_env/NematicDirected-v1": ("vertex_env.envs.v1:NematicEnvV1", {"direction": "random"},
                                      50, "vertex_env.envs.native_vector:NematicVectorEnv"),
    "vertex_env/DefectPlacement-v1": ("vertex_env.envs.v1:DefectPlacementEnvV1", {}, 100,
                                      "vertex_env.envs.native_vector:DefectPlacementVectorEnv"),
    "vertex_env/Disturbance-v1": ("vertex_env.envs.disturbance:DisturbanceEnvV1", {}, 50,
                                  "vertex_env.envs.native_vector:DisturbanceVectorEnv"),
    "vertex_env/TwoDisturbances-v1": ("vertex_env.envs.disturbance:TwoDisturbancesEnvV1", {}, 50,
                                      "vertex_env.envs.native_vector:TwoDisturbancesVectorEnv"),
}
V1_IDS = tuple(k for k in ENV_IDS if k.endswith("-v1"))


def register_envs() -> list:
    """Register the ids above with Gymnasium (idempotent); returns the ids."""
    from gymnasium.envs.registration import register, registry

    for env_id, (entry_point, kwargs, horizon, vector_entry_point) in ENV_IDS.items():
        if env_id not in registry:
            register(id=env_id, entry_point=entry_point, kwargs=dict(kwargs),
                     max_episode_steps=horizon, vector_entry_point=vector_entry_point)
    return list(ENV_IDS)


register_envs()  # importing the envs registers them, whoever imported gymnasium first

__all__ = ["NematicEnv", "DefectPlacementEnv", "VertexEnv", "NematicEnvV1",
           "DefectPlacementEnvV1", "DisturbanceEnvV1", "TwoDisturbancesEnvV1", "VertexEnvV1", "ConfigError", "register_envs", "ENV_IDS",
           "V1_IDS", "BatchedVectorEnv", "batched_vector_env", "ZetaMap"]
