"""Per-cell shape observables: shape index q = p / sqrt(a), elongation kappa, side counts; T1
counts and rates (the energy is ``Simulation.energy()``).

All read one fresh ``sim.geometry()`` and return copies (the geometry buffers are reused by the
simulator).
"""
import numpy as np

from .topology import tables_for


def shape_index(sim) -> np.ndarray:
    """q_c = p_c / sqrt(a_c) for every cell."""
    g = sim.geometry()
    return g.perimeter / np.sqrt(g.area)


def mean_shape_index(sim) -> float:
    """The tissue average <q> the paper reports."""
    return float(np.mean(shape_index(sim)))


def elongation(sim) -> np.ndarray:
    """kappa_c = (g1 - g2) / (g1 + g2) of the gyration tensor, per cell (0 for isotropic cells)."""
    return sim.geometry().elongation.copy()


def sides(sim) -> np.ndarray:
    """Number of sides (= junctions, = neighbours) of every cell, from the half-edge table."""
    return tables_for(sim.tissue).sides.copy()


def side_fractions(sim, n_max: int = 12) -> np.ndarray:
    """f[n] = fraction of n-sided cells for n = 0..n_max (cells with more sides fall in
    f[n_max])."""
    n = np.minimum(tables_for(sim.tissue).sides, n_max)
    return np.bincount(n, minlength=n_max + 1) / len(n)


def t1_count(sim) -> int:
    """Number of T1 transitions (counted at their merge) since the start of the run."""
    return int(len(sim.t1_events))


def t1_rate(sim, window: float) -> float:
    """T1 transitions per unit time over the last ``window`` of simulated time, (t - window, t]."""
    window = float(window)
    if not window > 0:
        raise ValueError(f"window must be > 0, got {window}")
    times = sim.t1_events["time"]
    return float(np.count_nonzero(times > sim.t - window)) / window
