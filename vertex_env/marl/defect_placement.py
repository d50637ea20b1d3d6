"""``vertex_env/DefectPlacement-v1`` as a PettingZoo env, one agent per region (``parallel_env`` /
``raw_env`` / ``env``; see ``vertex_env.marl.VertexParallelEnv``).

    from vertex_env.marl import defect_placement
    penv = defect_placement.parallel_env()      # ParallelEnv
    aec = defect_placement.env()                # AEC env
"""
from .tasks import fixed_task

parallel_env, raw_env, env = fixed_task("vertex_env/DefectPlacement-v1")

__all__ = ["parallel_env", "raw_env", "env"]
