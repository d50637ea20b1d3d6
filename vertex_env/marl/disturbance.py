"""``vertex_env/Disturbance-v1`` as a PettingZoo env, one agent per region (``parallel_env`` /
``raw_env`` / ``env``; see ``vertex_env.marl.VertexParallelEnv``).

    from vertex_env.marl import disturbance
    penv = disturbance.parallel_env()      # ParallelEnv
    aec = disturbance.env()                # AEC env
"""
from .tasks import fixed_task

parallel_env, raw_env, env = fixed_task("vertex_env/Disturbance-v1")

__all__ = ["parallel_env", "raw_env", "env"]
