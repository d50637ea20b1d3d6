"""The Gymnasium ids, registered without ``import vertex_env`` importing gymnasium.

``import vertex_env`` stays light (no gymnasium, pettingzoo, torch), yet
``gymnasium.make("vertex_env/Nematic-v0")`` works in any process that imported vertex_env:
``register_when_gymnasium_loads`` registers the ids (``vertex_env.envs.register_envs``) at once if
gymnasium is already imported, and otherwise puts a one-shot hook on ``sys.meta_path`` that
registers them right after the ``gymnasium`` package has finished importing. Gymnasium 1.x reads
no plugin entry points; the ``gymnasium.envs`` entry point in ``pyproject.toml`` names the same
function for the versions that do. Without importing vertex_env at all:
``gymnasium.make("vertex_env.envs:vertex_env/Nematic-v0")``.
"""
from __future__ import annotations

import importlib.abc
import importlib.util
import sys
import warnings

PACKAGE = "gymnasium"


def _register() -> None:
    envs = sys.modules.get(f"{__package__}.envs")
    if envs is not None and not hasattr(envs, "register_envs"):
        return  # vertex_env.envs is importing gymnasium: it registers the ids at its own end
    try:
        from .envs import register_envs

        register_envs()
    except Exception as exc:  # never break ``import gymnasium`` because of this package
        warnings.warn(f"vertex_env could not register its Gymnasium ids: {exc!r}", stacklevel=2)


class _AfterGymnasiumImport(importlib.abc.MetaPathFinder):
    """Finds nothing itself: asked for gymnasium, it lets the other finders find it and wraps
    that spec's ``exec_module``, so the ids are registered once gymnasium has run; it leaves
    ``sys.meta_path`` when that happens (a spec looked up but never loaded, as
    ``importlib.util.find_spec`` does, leaves it in place)."""

    def __init__(self):
        self._searching = False

    def find_spec(self, fullname, path=None, target=None):
        if fullname != PACKAGE or self._searching:
            return None
        self._searching = True
        try:
            spec = importlib.util.find_spec(PACKAGE)
        finally:
            self._searching = False
        if spec is None or spec.loader is None or not hasattr(spec.loader, "exec_module"):
            return spec
        exec_module = spec.loader.exec_module
        hook = self

        def exec_then_register(module):
            if hook in sys.meta_path:
                sys.meta_path.remove(hook)
            exec_module(module)
            _register()

        spec.loader.exec_module = exec_then_register
        return spec


def register_when_gymnasium_loads() -> None:
    """Register the ids now if gymnasium is imported, else as soon as it is (idempotent)."""
    if PACKAGE in sys.modules:
        _register()
        return
    if not any(isinstance(f, _AfterGymnasiumImport) for f in sys.meta_path):
        sys.meta_path.insert(0, _AfterGymnasiumImport())
