"""Gymnasium environments of the shape-tension vertex model.

``import vertex_env.envs`` registers them with Gymnasium (``register_envs()``; the table is
``vertex_env.registry.ENV_IDS``); ``gymnasium.make("vertex_env.envs:vertex_env/Nematic-v1")``
does the same import by itself. ``import vertex_env`` alone registers nothing (it loads no
gymnasium).

==================================  ==============================================================
id                                  task
==================================  ==============================================================
``vertex_env/Nematic-v1``           raise the nematic order S of the tissue (``NematicEnv``)
``vertex_env/NematicDirected-v1``   the same, for order along a direction drawn at each reset
``vertex_env/DefectPlacement-v1``   a +1 defect at a target position (``DefectPlacementEnv``)
``vertex_env/GlobalOrder-v1``       global order and no more than one +1 defect after 1000 time
                                    units (``GlobalOrderEnv``; needs feedback)
``vertex_env/Disturbance-v1``       keep the tissue intact at least activity when a hidden patch
                                    of its cells turns extensile (``DisturbanceEnv``; needs
                                    feedback)
``vertex_env/TwoDisturbances-v1``   the same with two patches at independent times and places
                                    (``TwoDisturbancesEnv``)
==================================  ==============================================================

Every id has its horizon registered as ``max_episode_steps`` and a native vector env
(``gymnasium.make_vec(id, num_envs=B, vectorization_mode="vector_entry_point")``). The ids
carry the version; the classes and modules do not. The class docstrings (``NematicEnv`` first)
are the documentation: spaces, rewards, termination, options.

Modules: ``base`` (``VertexEnv``: the episode loop, spaces, failures), ``nematic``,
``defect_placement``, ``global_order``, ``disturbance`` (the tasks), ``engine`` (the control
step of B tissues),
``measure`` (its compiled measurement pass), ``finder`` (the windowed defect finder), ``bank``
(warmed-up start states), ``native_vector`` (the vector env), ``sb3`` (an SB3 ``VecEnv`` over
it), ``factory`` (the one way to build any of them, multi-agent included), ``zeta`` (the action
-> zeta map), ``config`` (options and their checks), ``render`` (frames).
"""
from ..registry import ENV_IDS, MARL_IDS, register_envs
from .base import VertexEnv
from .config import ConfigError
from .defect_placement import DefectPlacementEnv
from .disturbance import DisturbanceEnv, TwoDisturbancesEnv
from .global_order import GlobalOrderEnv
from .nematic import NematicEnv
from .zeta import ZetaMap

register_envs()  # importing the envs registers them, whoever imported gymnasium first

__all__ = ["VertexEnv", "NematicEnv", "DefectPlacementEnv", "GlobalOrderEnv", "DisturbanceEnv",
           "TwoDisturbancesEnv", "ConfigError", "register_envs", "ENV_IDS", "MARL_IDS", "ZetaMap"]
