"""Batched replicas: B tissues advanced together in one compiled call, in parallel over replicas.

For ensembles and vectorised environments. Each replica is an ordinary ``Simulation`` (its own
topology, state, checkpoints); the batch only holds numba typed lists of their arrays and runs
the same serial step loop on each, one replica per thread (``numba.set_num_threads`` sets how
many). Replicas never interact, so a batch gives bit-identical results to running each
simulation alone. A replica that fails keeps its last good state, is reported in ``errors`` and
sits out further steps.
"""
from __future__ import annotations

import numpy as np
from numba import prange
from numba.typed import List

from . import parameters as P
from ._jit import parallel_kernel
from .scene import Scene
from .simulation import Simulation
from .stepper import advance


@parallel_kernel
def advance_batch(tissues, geoms, works, params, flags, active, nsteps, t_end, out):
    """Advance every active replica ``b`` up to ``nsteps[b]`` steps; ``out[b] = (status, steps
    committed)``."""
    n = np.int64(len(tissues))
    for i in prange(n):
        b = np.int64(i)  # prange's index is unsigned: numba warned of an unsafe cast below
        if active[b] == 0:
            out[b, 0] = P.OK
            out[b, 1] = 0
            continue
        # threads go to the replicas: each runs the serial passes (the same bits as threaded)
        status, done = advance(tissues[b], geoms[b], works[b], params[b], flags, nsteps[b],
                               t_end, None)
        out[b, 0] = status
        out[b, 1] = done


class SimulationBatch:
    """``B`` simulations of one effect set and integrator, stepped in one compiled call."""

    def __init__(self, simulations):
        sims = list(simulations)
        if not sims:
            raise ValueError("a batch needs at least one simulation")
        states = [s.kernel_state for s in sims]
        flags = {k.flags for k in states}
        if len(flags) != 1:
            raise ValueError("all simulations of a batch need the same effects and integrator")
        if any(s.scene.integrator == "adaptive" for s in sims):
            raise ValueError("batches take fixed-step schemes (their replicas stay in step)")
        self.simulations = sims
        self._flags = flags.pop()
        self._tissues, self._geoms, self._works = List(), List(), List()
        for k in states:
            self._tissues.append(k.tissue)
            self._geoms.append(k.geometry)
            self._works.append(k.work)
        self._params = np.stack([k.params for k in states])
        self._active = np.ones(len(sims), np.int64)
        self._out = np.zeros((len(sims), 2), np.int64)
        self.errors = {}

    @classmethod
    def from_scene(cls, scene: Scene, n: int, seeds=None) -> "SimulationBatch":
        """``n`` replicas of ``scene`` with seeds ``scene.seed, scene.seed + 1, ...`` (or
        ``seeds``)."""
        seeds = list(range(scene.seed, scene.seed + n)) if seeds is None else list(seeds)
        return cls(Simulation(scene.replace(seed=int(s))) for s in seeds)

    def __len__(self):
        return len(self.simulations)

    def __getitem__(self, i) -> Simulation:
        return self.simulations[i]

    @property
    def active(self) -> np.ndarray:
        return self._active.astype(bool)

    def step(self, n: int = 1) -> np.ndarray:
        """Advance every active replica ``n`` steps; returns the per-replica status codes."""
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
            raise ValueError(f"n must be a whole number >= 0, got {n!r}")
        left = np.where(self._active == 1, int(n), 0)
        status = np.zeros(len(self), np.int64)
        chunk = Simulation.chunk_steps
        while left.max() > 0:
            # replicas that stopped early (full T1 log) catch up in the next round, each
            # with its own count (one count for all overshot the others: a start bank's
            # 24x24 states ended 187-686 steps past their warm-up)
            self._active[:] = (left > 0).astype(np.int64)
            advance_batch(self._tissues, self._geoms, self._works, self._params, self._flags,
                          self._active, np.minimum(left, chunk).astype(np.int64), np.inf,
                          self._out)
            for b, sim in enumerate(self.simulations):
                if not self._active[b]:
                    continue
                code, done = int(self._out[b, 0]), int(self._out[b, 1])
                error = sim.kernel_returned(code)
                left[b] -= done
                if error is not None:
                    status[b] = code
                    self.errors[b] = error
                    left[b] = 0
        self._active[:] = np.array([b not in self.errors for b in range(len(self))], np.int64)
        return status

    def run(self, duration: float) -> np.ndarray:
        scene = self.simulations[0].scene
        if any(s.scene.dt != scene.dt for s in self.simulations):
            raise ValueError("run() needs one dt across the batch; use step()")
        return self.step(scene.steps_in(duration))
