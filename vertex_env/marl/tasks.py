"""PettingZoo's ``parallel_env`` / ``raw_env`` / ``env`` trio for the vertex-model tasks."""
from __future__ import annotations

from pettingzoo.utils import parallel_to_aec, wrappers

from ..registry import DEFAULT_ID
from .parallel import VertexParallelEnv


def parallel_env(task=DEFAULT_ID, render_mode=None, config=None, **options):
    """The multi-agent task as a PettingZoo ``ParallelEnv`` (``VertexParallelEnv``)."""
    return VertexParallelEnv(task, render_mode=render_mode, config=config, **options)


def raw_env(task=DEFAULT_ID, render_mode=None, config=None, **options):
    """The AEC version (agents act in turn; the step runs once all live agents have acted)."""
    return parallel_to_aec(parallel_env(task, render_mode=render_mode, config=config, **options))


def env(task=DEFAULT_ID, render_mode=None, config=None, **options):
    """``raw_env`` with PettingZoo's order-enforcing wrapper (the AEC env to use)."""
    return wrappers.OrderEnforcingWrapper(raw_env(task, render_mode=render_mode, config=config,
                                                  **options))


def fixed_task(task):
    """The trio with the task fixed (the per-task modules ``nematic``, ``defect_placement``
    ...)."""

    def par(render_mode=None, config=None, **options):
        return parallel_env(task, render_mode=render_mode, config=config, **options)

    def raw(render_mode=None, config=None, **options):
        return raw_env(task, render_mode=render_mode, config=config, **options)

    def aec(render_mode=None, config=None, **options):
        return env(task, render_mode=render_mode, config=config, **options)

    for f, what in ((par, "ParallelEnv"), (raw, "raw AEC env"), (aec, "AEC env")):
        f.__doc__ = f"``{task}`` split into one agent per region, as a PettingZoo {what}."
    return par, raw, aec
