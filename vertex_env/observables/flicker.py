"""T1 flicker: the fraction of T1 transitions that the tissue undoes soon after.

A T1 at time t removes the contact between cells (a, b) and creates one between (c, d). It is
*undone* when a later T1, at most ``window`` of simulated time after it, removes (c, d) and
restores (a, b): the junction flickered through the transition and back. Computed from the
simulator's T1 log (``Simulation.t1_events``) alone, so it costs nothing during a run.
"""
import numpy as np


def _pair_keys(pairs: np.ndarray) -> np.ndarray:
    """One integer per unordered cell pair."""
    lo = np.minimum(pairs[:, 0], pairs[:, 1]).astype(np.int64)
    hi = np.maximum(pairs[:, 0], pairs[:, 1]).astype(np.int64)
    return lo * (1 << 31) + hi


def undone_mask(t1_events: np.ndarray, window: float) -> np.ndarray:
    """Boolean per T1 record: True where a later T1 within ``window`` restored the lost contact."""
    window = float(window)
    if not window > 0:
        raise ValueError(f"window must be > 0, got {window}")
    n = len(t1_events)
    undone = np.zeros(n, bool)
    if n == 0:
        return undone
    times = np.asarray(t1_events["time"], np.float64)
    lost = _pair_keys(np.asarray(t1_events["cells_lost"]))
    gained = _pair_keys(np.asarray(t1_events["cells_gained"]))
    earliest_later = {}  # (lost, gained) of a T1 -> earliest time of such a T1 seen so far
    for k in range(n - 1, -1, -1):
        t_back = earliest_later.get((gained[k], lost[k]))
        undone[k] = t_back is not None and t_back - times[k] <= window
        earliest_later[(lost[k], gained[k])] = times[k]
    return undone


def undone_fraction(t1_events: np.ndarray, window: float = 0.1) -> float:
    """Fraction of the T1s in ``t1_events`` undone within ``window`` (NaN when there is none).

    The default, 0.1, is ten of the paper's steps: a little over three hold times.
    """
    if len(t1_events) == 0:
        return float("nan")
    return float(np.mean(undone_mask(t1_events, window)))
