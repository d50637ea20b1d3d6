"""``vertex_env/NematicDirected-v1`` as a PettingZoo env, one agent per region (``parallel_env`` /
``raw_env`` / ``env``; see ``vertex_env.marl.VertexParallelEnv``).

    from vertex_env.marl import nematic_directed
    penv = nematic_directed.parallel_env()      # ParallelEnv
    aec = nematic_directed.env()                # AEC env
"""
from .tasks import fixed_task

parallel_env, raw_env, env = fixed_task("vertex_env/NematicDirected-v1")

__all__ = ["parallel_env", "raw_env", "env"]
