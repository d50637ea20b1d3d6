"""``vertex_env/TwoDisturbances-v1`` as a PettingZoo env, one agent per region (``parallel_env`` /
``raw_env`` / ``env``; see ``vertex_env.marl.VertexParallelEnv``).

    from vertex_env.marl import two_disturbances
    penv = two_disturbances.parallel_env()      # ParallelEnv
    aec = two_disturbances.env()                # AEC env
"""
from .tasks import fixed_task

parallel_env, raw_env, env = fixed_task("vertex_env/TwoDisturbances-v1")

__all__ = ["parallel_env", "raw_env", "env"]
