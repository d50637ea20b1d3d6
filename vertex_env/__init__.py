"""vertex_env: the shape-tension vertex model (Rozman, Sknepnek, Yeomans, PRL 2023) as a fast
numba simulator and a reinforcement-learning environment.

Main names: ``Scene`` (parameters, effects, numerics), ``Simulation`` (state and stepping),
``NumericalInstabilityError``; observables in ``vertex_env.observables``.

``import vertex_env`` loads the simulator and the observables only: no gymnasium, pettingzoo,
torch or dask. The environments (``vertex_env.envs``, ``vertex_env.marl``; the ``[rl]`` extra)
load on first use: ``vertex_env.parallel_env``, ``vertex_env.env`` and
``vertex_env.register_envs`` are looked up on demand. The Gymnasium ids
(``vertex_env/Nematic-v1`` ...) are registered by ``import vertex_env.envs``.
"""
from ._numba_cache import configure as _configure_numba_cache

_configure_numba_cache()

from .io import CheckpointError  # noqa: E402
from .mesh import InvalidTilingError, TopologyError  # noqa: E402
from .scene import ExtensileWarning, Scene, SceneError, extensile_limit  # noqa: E402
from .simulation import Energy, KernelState, NumericalInstabilityError, Simulation  # noqa: E402

__version__ = "0.1.0"
__all__ = ["Scene", "SceneError", "ExtensileWarning", "extensile_limit", "Simulation", "Energy",
           "KernelState",
           "NumericalInstabilityError", "InvalidTilingError", "TopologyError", "CheckpointError",
           "__version__"]

# names that load a heavier subpackage on first use: name -> (module, attribute or None)
_LAZY = {
    "parallel_env": ("vertex_env.marl", "parallel_env"),  # PettingZoo, one agent per zeta region
    "env": ("vertex_env.marl", "env"),                    # the same as an AEC env
    "register_envs": ("vertex_env.envs", "register_envs"),
    "envs": ("vertex_env.envs", None),
    "marl": ("vertex_env.marl", None),
    "accuracy": ("vertex_env.accuracy", None),
    "reproduce": ("vertex_env.reproduce", None),
}


def __getattr__(name):
    if name not in _LAZY:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    import importlib

    module_name, attribute = _LAZY[name]
    module = importlib.import_module(module_name)
    return module if attribute is None else getattr(module, attribute)


def __dir__():
    return sorted(set(globals()) | set(_LAZY))
