"""The one map between actions and activities.

An action ``a`` in [-1, 1] stands for ``zeta = lo + (a + 1) / 2 (hi - lo)`` in the env's
``zeta_range = (lo, hi)`` (values outside [-1, 1] are clipped first); ``a = 0`` is the middle of
the range (-0.18, the paper's value, with the default range). Every part of the package that
turns actions into zeta or back (the envs, the compiled ``measure.write_zeta``, the multi-agent
env, the baselines) goes through this class or uses its formula.
"""
from __future__ import annotations

import numpy as np


class ZetaMap:
    """``zeta(action)`` and its inverse ``action(zeta)`` for one ``zeta_range``."""

    __slots__ = ("lo", "hi")

    def __init__(self, zeta_range):
        lo, hi = (float(v) for v in zeta_range)
        if not lo < hi:
            raise ValueError(f"zeta_range must be (low, high) with low < high, got {zeta_range!r}")
        self.lo, self.hi = lo, hi

    def zeta(self, action) -> np.ndarray:
        """float64 zeta of an action (any shape; clipped to [-1, 1] first)."""
        a = np.clip(np.asarray(action, np.float64), -1.0, 1.0)
        return self.lo + (a + 1.0) * 0.5 * (self.hi - self.lo)

    def action(self, zeta) -> np.ndarray:
        """float64 action that applies ``zeta`` (not clipped: outside the range it leaves
        [-1, 1])."""
        return 2.0 * (np.asarray(zeta, np.float64) - self.lo) / (self.hi - self.lo) - 1.0

    def normalised(self, zeta) -> np.ndarray:
        """``action(zeta)`` clipped to [-1, 1]: zeta in action units, as the observations show
        it."""
        return np.clip(self.action(zeta), -1.0, 1.0)

    def cost(self, zeta) -> float:
        """``-<|zeta|> / max(|lo|, |hi|)``: the activity cost of the reward terms, in [-1, 0]."""
        return -float(np.mean(np.abs(zeta))) / max(abs(self.lo), abs(self.hi))

    def __repr__(self):
        return f"ZetaMap(({self.lo}, {self.hi}))"
