"""What one agent of the multi-agent env sees: windows of the observation grids, region
centres, its info; and references of the local rewards, computed from the tissue (the env takes
them from the task's compiled pass; the tests compare the two).

Pure functions of arrays (plus the task env they read); they never change a simulation. Used by
``parallel.VertexParallelEnv``; the definitions are documented in its class docstring.
"""
from __future__ import annotations

import math

import numpy as np


# ---------------------------------------------------------------------------- windows
def window_indices(grid, regions, window):
    """Row and column indices (periodic) of every agent's window on the observation grid.

    Agent ``k = i * rx + j`` (region row ``i``, column ``j``) owns the ``by x bx`` bins
    ``[i by, (i+1) by) x [j bx, (j+1) bx)`` with ``by = gy / ry``, ``bx = gx / rx``; its window
    adds ``window`` bins on every side. Returns ``rows (n, by + 2 window)``,
    ``cols (n, bx + 2 window)``, int64.
    """
    gy, gx = grid
    ry, rx = regions
    by, bx = gy // ry, gx // rx
    i, j = np.divmod(np.arange(ry * rx), rx)
    rows = (i[:, None] * by - window + np.arange(by + 2 * window)[None, :]) % gy
    cols = (j[:, None] * bx - window + np.arange(bx + 2 * window)[None, :]) % gx
    return rows.astype(np.int64), cols.astype(np.int64)


def take_windows(field, rows, cols):
    """``field[..., gy, gx]`` -> ``(n_agents, ..., wy, wx)``: every agent's window."""
    out = field[..., rows[:, :, None], cols[:, None, :]]  # (..., n, wy, wx)
    return np.moveaxis(out, -3, 0)


def region_centres(box, regions):
    """Centre of every region in box units, ``(n_agents, 2)`` (x, y), agent order row-major."""
    ry, rx = regions
    i, j = np.divmod(np.arange(ry * rx), rx)
    return np.stack([(j + 0.5) * box[0] / rx, (i + 0.5) * box[1] / ry], axis=1)


def agent_info(info, k, terms, task_reward, regions) -> dict:
    """Agent ``k``'s info: the task's ``info`` with its own reward terms, the task reward and
    its region (row, column)."""
    out = dict(info)
    out["reward_terms"] = dict(terms)
    out["task_reward"] = float(task_reward)
    out["region"] = divmod(k, regions[1])
    return out


# ---------------------------------------------------------------------------- local rewards
def region_pair_order(sim, director, region_of_cell, n_regions):
    """Pair order ``<cos 2 beta>`` per region: every pair of adjacent cells with directors counts
    for the region of each of its two cells. NaN-free: a region without pairs reads 0."""
    t = sim.tissue
    alive = np.flatnonzero(t.junction_alive == 1)
    a = t.he_cell[2 * alive]
    b = t.he_cell[2 * alive + 1]
    has = (director[:, 0] != 0.0) | (director[:, 1] != 0.0)
    ok = has[a] & has[b]
    a, b = a[ok], b[ok]
    c = np.einsum("ij,ij->i", director[a], director[b])
    ra, rb = region_of_cell[a], region_of_cell[b]
    total = np.bincount(ra, c, n_regions) + np.bincount(rb, c, n_regions)
    count = np.bincount(ra, minlength=n_regions) + np.bincount(rb, minlength=n_regions)
    return np.where(count > 0, total / np.maximum(count, 1), 0.0)


def region_direction_order(director, phi, region_of_cell, n_regions):
    """``<cos 2 (psi_c - phi)>`` over the cells (with a director) of every region (0 if none)."""
    has = (director[:, 0] != 0.0) | (director[:, 1] != 0.0)
    u = np.array([math.cos(2.0 * phi), math.sin(2.0 * phi)])
    s = director @ u
    r = region_of_cell[has]
    total = np.bincount(r, s[has], n_regions)
    count = np.bincount(r, minlength=n_regions)
    return np.where(count > 0, total / np.maximum(count, 1), 0.0)
