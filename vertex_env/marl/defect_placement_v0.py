"""``vertex_env/DefectPlacement-v0`` with one agent per region (see ``vertex_env.marl.VertexParallelEnv``).

    from vertex_env.marl import defect_placement_v0
    penv = defect_placement_v0.parallel_env(nx=12, ny=12)      # ParallelEnv
    aec = defect_placement_v0.env(nx=12, ny=12)                # AEC env
"""
from .tasks import fixed_task

parallel_env, raw_env, env = fixed_task("vertex_env/DefectPlacement-v0")

__all__ = ["parallel_env", "raw_env", "env"]
