"""``vertex_env/GlobalOrder-v1`` as a PettingZoo env, one agent per region (``parallel_env`` /
``raw_env`` / ``env``; see ``vertex_env.marl.VertexParallelEnv``)."""
from .tasks import fixed_task

parallel_env, raw_env, env = fixed_task("vertex_env/GlobalOrder-v1")

__all__ = ["parallel_env", "raw_env", "env"]
