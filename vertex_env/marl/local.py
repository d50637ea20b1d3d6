"""What one agent of the multi-agent env sees and earns: windows of the observation grids, the
defects near its region, and the local versions of the task rewards.

Pure functions of arrays (plus the task env they read); they never change a simulation. Used by
``parallel.VertexParallelEnv``; the definitions are documented in its class docstring.
"""
from __future__ import annotations

import math

import numpy as np

from ..envs.base import MAX_CHARGE
from ..periodic import minimum_image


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


def local_defect_tables(found, centres, half, box, rows):
    """Defects inside every agent's window, nearest to its region centre first.

    ``found``: structured array with fields charge, x, y, alignment (or None: no finder).
    ``half``: half extent of a window in box units (x, y). Writes ``(n_agents, rows, 4)`` =
    charge (clipped to [-2, 2]), dx / half_x, dy / half_y (in [-1, 1]), alignment; and the mask
    ``(n_agents, rows)``.
    """
    n = len(centres)
    table = np.zeros((n, rows, 4), np.float32)
    mask = np.zeros((n, rows), np.float32)
    if found is None or len(found) == 0:
        return table, mask
    p = np.stack([found["x"], found["y"]], axis=1)
    d = minimum_image(p[None, :, :] - centres[:, None, :], box)  # (n, D, 2)
    inside = (np.abs(d[..., 0]) <= half[0]) & (np.abs(d[..., 1]) <= half[1])
    dist = np.hypot(d[..., 0], d[..., 1])
    charge = np.clip(found["charge"], -MAX_CHARGE, MAX_CHARGE)
    align = np.clip(found["alignment"], -1.0, 1.0)
    for k in range(n):
        idx = np.flatnonzero(inside[k])
        if len(idx) == 0:
            continue
        idx = idx[np.lexsort((-found["charge"][idx], dist[k, idx]))][:rows]
        m = len(idx)
        table[k, :m, 0] = charge[idx]
        table[k, :m, 1] = np.clip(d[k, idx, 0] / half[0], -1.0, 1.0)
        table[k, :m, 2] = np.clip(d[k, idx, 1] / half[1], -1.0, 1.0)
        table[k, :m, 3] = align[idx]
        mask[k, :m] = 1.0
    return table, mask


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


def region_stray_charge(found, box, regions, matched=-1):
    """``sum |charge|`` per region (of the defect positions) of every defect but row ``matched``
    (the +1 defect matched to the target; -1 for none)."""
    ry, rx = regions
    out = np.zeros(ry * rx)
    if found is None or len(found) == 0:
        return out
    x = np.mod(found["x"], box[0])
    y = np.mod(found["y"], box[1])
    ix = np.minimum((x * (rx / box[0])).astype(np.int64), rx - 1)
    iy = np.minimum((y * (ry / box[1])).astype(np.int64), ry - 1)
    q = np.abs(found["charge"]).astype(np.float64)
    if matched >= 0:
        q[matched] = 0.0
    return np.bincount(iy * rx + ix, q, ry * rx)
