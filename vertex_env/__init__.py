"""vertex_env: the shape-tension vertex model (Rozman, Sknepnek, Yeomans, PRL 2023) as a fast
numba simulator and a reinforcement-learning environment.

Main names: ``Scene`` (parameters, effects, numerics), ``Simulation`` (state and stepping),
``NumericalInstabilityError``; observables in ``vertex_env.observables``.
"""
from ._numba_cache import configure as _configure_numba_cache

_configure_numba_cache()

from .scene import Scene, SceneError  # noqa: E402
from .simulation import Energy, NumericalInstabilityError, Simulation  # noqa: E402
from .mesh import InvalidTilingError, TopologyError  # noqa: E402
from .io import CheckpointError  # noqa: E402
from .envs import register_envs  # noqa: E402
from .marl import parallel_env  # noqa: E402  (PettingZoo, one agent per zeta region)
from .marl import env  # noqa: E402  (the same as an AEC env)

register_envs()

__version__ = "0.1.0"
__all__ = ["Scene", "SceneError", "Simulation", "Energy", "NumericalInstabilityError",
           "InvalidTilingError", "TopologyError", "CheckpointError", "__version__"]
