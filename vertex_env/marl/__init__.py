"""The vertex-model tasks as PettingZoo environments: one agent per region of the zeta grid.

PettingZoo's trio (as in Pistonball), for any task id of ``vertex_env.registry.ENV_IDS``:

* ``parallel_env(task="vertex_env/Nematic-v1", **options)``: the native ``ParallelEnv``
  (``VertexParallelEnv``; its class docstring documents agents, spaces, rewards, options);
* ``raw_env(...)``: the same as an AEC env, through PettingZoo's ``parallel_to_aec``;
* ``env(...)``: ``raw_env`` wrapped in PettingZoo's ``OrderEnforcingWrapper`` (use this one).

One module per task (``nematic``, ``nematic_directed``, ``defect_placement``, ``global_order``,
``disturbance``, ``two_disturbances``) holds the same trio with the task fixed; the version is
in the task id (and in the env's ``metadata["name"]``, ``nematic_v1``).
``vertex_env.parallel_env`` / ``vertex_env.env`` are these functions.

Parameter sharing with stable-baselines3: ``sb3.make_agent_vec_env`` (an SB3 ``VecEnv`` with one
slot per agent, see ``sb3``).

Modules: ``parallel`` (the env), ``local`` (windows and region centres), ``sb3`` (the SB3
adapter), ``tasks`` (the trio).
"""
from ..registry import MARL_IDS, task_id
from .parallel import VertexParallelEnv
from .tasks import env, parallel_env, raw_env

__all__ = ["parallel_env", "env", "raw_env", "VertexParallelEnv", "MARL_IDS", "task_id",
           "make_agent_vec_env", "AgentVecEnv", "JointEnv"]


def __getattr__(name):  # the SB3 adapter imports stable-baselines3 (torch): load it on demand
    if name in ("make_agent_vec_env", "AgentVecEnv", "JointEnv", "from_parallel_env"):
        from . import sb3

        return getattr(sb3, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
