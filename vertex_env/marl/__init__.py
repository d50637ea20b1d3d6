"""The vertex-model tasks as PettingZoo environments: one agent per region of the zeta grid.

PettingZoo's trio (as in Pistonball), for any task id of ``vertex_env.envs.ENV_IDS``:

* ``parallel_env(task="vertex_env/Nematic-v0", **options)``: the native ``ParallelEnv``
  (``VertexParallelEnv``; its class docstring documents agents, spaces, rewards, options);
* ``raw_env(...)``: the same as an AEC env, through PettingZoo's ``parallel_to_aec``;
* ``env(...)``: ``raw_env`` wrapped in PettingZoo's ``OrderEnforcingWrapper`` (use this one).

One module per task with a version suffix (``nematic_v0``, ``nematic_directed_v0``,
``defect_placement_v0``, and ``nematic_v1``, ``nematic_directed_v1``, ``defect_placement_v1`` on
the -v1 tasks: ``parallel_v1.VertexParallelEnvV1``, whose observations are one precomputed gather
and whose local rewards come from the task's compiled pass) holds the same trio with the task
fixed; the suffix is bumped on any
change of behaviour. ``vertex_env.parallel_env`` / ``vertex_env.env`` are these functions.

Parameter sharing with stable-baselines3: ``sb3.make_agent_vec_env`` (an SB3 ``VecEnv`` with one
slot per agent, see ``sb3``).

Modules: ``parallel`` (the v0 env), ``parallel_v1`` (the v1 env), ``local`` (windows, local defects, local rewards), ``sb3``
(the SB3 adapter), ``tasks`` (the trio).
"""
from .parallel import VertexParallelEnv, make_task_env, task_id
from .parallel_v1 import VertexParallelEnvV1
from .tasks import env, parallel_env, raw_env

__all__ = ["parallel_env", "env", "raw_env", "VertexParallelEnv", "VertexParallelEnvV1",
           "make_task_env", "task_id",
           "make_agent_vec_env", "AgentVecEnv", "JointEnv"]


def __getattr__(name):  # the SB3 adapter imports stable-baselines3 (torch): load it on demand
    if name in ("make_agent_vec_env", "AgentVecEnv", "JointEnv", "from_parallel_env"):
        from . import sb3

        return getattr(sb3, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
