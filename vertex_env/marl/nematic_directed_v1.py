"""``vertex_env/NematicDirected-v1`` as a PettingZoo env, one agent per region (``parallel_env`` / ``raw_env`` /
``env``); see ``vertex_env.marl.parallel_v1.VertexParallelEnvV1``."""
from .tasks import fixed_task

parallel_env, raw_env, env = fixed_task("vertex_env/NematicDirected-v1")

__all__ = ["parallel_env", "raw_env", "env"]
