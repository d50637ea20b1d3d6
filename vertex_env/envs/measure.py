"""One compiled measurement pass per control step, shared by observation, reward and info.

After a control interval the environments (``base``) need, from the same state: the coarse
observation grids, the nematic order S, the order along a direction, the per-region orders of
the local rewards (multi-agent), the exact fine-grained charges (three-cell loops) and the cell
-> region map of the next action. ``measure`` computes all of them in one pass over the cells,
one over the junctions and one over the vertices, from one geometry, and writes the observation
in place into a preallocated float32 row (the Dict observation's arrays are views of it).
``measure_batch`` runs the same kernel over B replicas in parallel (the native vector env), so
a vector env returns exactly what its envs return one by one.

Reads the tissue and its geometry (``Simulation.tissue``, ``Simulation.geometry()``); the only
state it writes is its outputs and scratch, and ``tissue.zeta`` through ``write_zeta`` (what
``Simulation.set_zeta`` does, without the Python call per replica).

Layouts (the ``CI_*``, ``CF_*``, ``OUT_*`` and ``R_*`` names index the arrays):

* ``cfg_i`` int64: grid rows / cols, region rows / cols, the offsets of the ``nematic``,
  ``elongation``, ``zeta`` and ``charge`` entries in the observation row (-1: not observed),
  and whether the cell -> region map follows the cells (``region_update="step"``).
* ``cfg_f`` float64 (per replica): the zeta range, the unit nematic (cos 2phi, sin 2phi) of a
  requested direction and whether there is one, the target (x, y) and the radius around it,
  whether there is a target, and the longest edge the geometry accepts (half the box).
* ``out`` float64: geometry status, S and its pair count, S along the direction and its cell
  count, the elongation-weighted orders |<kappa e^{2i psi}>| and <kappa cos 2(psi - phi)>, the
  mean elongation, sum |q| and the count of charged vertices (fine charges), the net charge
  within the radius of the target and sum |q| outside it, and <|zeta_c|> (the activity cost).
* ``terms`` (4,) float64: the reward terms of the step, weighted (``CF_W*``): for
  ``TASK_ORDER`` (Nematic) order (S, or S along the direction), gain (its change over the
  step, from ``prev``), activity (-<|zeta|> / max(|lo|, |hi|)); for ``TASK_PLACEMENT`` the
  placement term is left at 0 for the finder's distance (added by the env), stray (-sum |q|
  away from the target), activity; the last column, ``failure``, is 0 here. At a reset
  (``active = 2``) the terms are 0. ``prev`` then takes this measurement.
* ``region_acc`` (R, 5) float64: per region of the action grid (cells by their centre now),
  the sum and count of the pair products n_c . n_c' (a pair counts for the region of each of its
  cells) and the sum and count of n_c . u (cells with a director), and sum |q| of the charged
  vertices in the region (by position) farther than the radius from the target.
"""
import numpy as np
from numba import prange

from vertex_env._jit import inline_kernel, kernel, parallel_kernel

from ..geometry import compute_geometry
from ..observables.order import junction_pair

(CI_GY, CI_GX, CI_RY, CI_RX, CI_NEMATIC, CI_ELONGATION, CI_ZETA, CI_CHARGE,
 CI_REBIN, CI_TASK) = range(10)
N_CI = 10
(CF_LO, CF_HI, CF_UX, CF_UY, CF_HAS_DIRECTION, CF_TX, CF_TY, CF_RADIUS, CF_HAS_TARGET,
 CF_MAX_EDGE, CF_W0, CF_W1, CF_W2) = range(13)
N_CF = 13
TASK_ORDER, TASK_PLACEMENT = 0, 1
N_TERMS = 4  # three task terms and ``failure`` (always last)
MEASURE_AFTER_STEP, MEASURE_AT_RESET = 1, 2  # the codes of ``active``
(OUT_STATUS, OUT_S, OUT_PAIRS, OUT_S_DIRECTION, OUT_DIRECTED_CELLS, OUT_S_KAPPA,
 OUT_S_KAPPA_DIRECTION, OUT_MEAN_ELONGATION, OUT_ABS_CHARGE, OUT_CHARGED,
 OUT_CHARGE_NEAR_TARGET, OUT_ABS_CHARGE_AWAY, OUT_MEAN_ABS_ZETA) = range(13)
N_OUT = 13
R_PAIR_SUM, R_PAIR_COUNT, R_DIRECTION_SUM, R_DIRECTION_COUNT, R_CHARGE_AWAY = range(5)
N_R = 5
MAX_CHARGE_DENSITY = 2.0  # bins of the charge grid are clipped to [-2, 2]
INV_PI = 1.0 / np.pi


class Scratch:
    """The per-replica work arrays of ``measure`` (allocated once per env)."""

    def __init__(self, nv, nc, n_bins, n_regions):
        self.region_of_cell = np.zeros(nc, np.int64)
        self.region_acc = np.zeros((n_regions, N_R))
        self.cell_region = np.zeros(nc, np.int64)
        self.bins = np.zeros((n_bins, 6))
        self.psi = np.zeros(nc)
        self.q2 = np.zeros(nv, np.int64)
        self.out = np.zeros(N_OUT)


class BatchScratch:
    """``Scratch`` for B replicas: the same arrays with a leading replica axis."""

    def __init__(self, b, nv, nc, n_bins, n_regions):
        self.region_of_cell = np.zeros((b, nc), np.int64)
        self.region_acc = np.zeros((b, n_regions, N_R))
        self.cell_region = np.zeros((b, nc), np.int64)
        self.bins = np.zeros((b, n_bins, 6))
        self.psi = np.zeros((b, nc))
        self.q2 = np.zeros((b, nv), np.int64)
        self.out = np.zeros((b, N_OUT))


@inline_kernel
def _clip_finite(x, lo, hi):
    if not x == x:
        return 0.0
    return min(max(x, lo), hi)


@kernel
def measure_arrays(he_cell, he_prev, junction_alive, vertex_he, pos, box, zeta, centre,
                   director, elongation, cfg_i, cfg_f, obs, out, region_of_cell, region_acc,
                   cell_region, bins, psi, q2):
    """The pass itself, on plain arrays (see the module docstring for every layout)."""
    lx = box[0]
    ly = box[1]
    gy = cfg_i[CI_GY]
    gx = cfg_i[CI_GX]
    ry = cfg_i[CI_RY]
    rx = cfg_i[CI_RX]
    n_bins = gy * gx
    lo = cfg_f[CF_LO]
    hi = cfg_f[CF_HI]
    ux = cfg_f[CF_UX]
    uy = cfg_f[CF_UY]
    has_direction = cfg_f[CF_HAS_DIRECTION] != 0.0
    rebin = cfg_i[CI_REBIN] != 0
    for b in range(n_bins):
        for k in range(6):
            bins[b, k] = 0.0
    for r in range(region_acc.shape[0]):
        for k in range(N_R):
            region_acc[r, k] = 0.0
    nc = centre.shape[0]
    sum_k0 = 0.0
    sum_k1 = 0.0
    sum_kd = 0.0
    sum_d = 0.0
    n_d = 0
    sum_kappa = 0.0
    sum_abs_zeta = 0.0
    # ---- cells: bins of the grid and of the regions, the per-cell sums
    for c in range(nc):
        x = centre[c, 0]
        y = centre[c, 1]
        x -= lx * np.floor(x / lx)
        y -= ly * np.floor(y / ly)
        ix = min(max(np.int64(x * (gx / lx)), 0), gx - 1)
        iy = min(max(np.int64(y * (gy / ly)), 0), gy - 1)
        jx = min(max(np.int64(x * (rx / lx)), 0), rx - 1)
        jy = min(max(np.int64(y * (ry / ly)), 0), ry - 1)
        b = iy * gx + ix
        r = jy * rx + jx
        cell_region[c] = r
        if rebin:
            region_of_cell[c] = r
        d0 = director[c, 0]
        d1 = director[c, 1]
        kappa = elongation[c]
        sum_abs_zeta += abs(zeta[c])
        zn = 2.0 * (zeta[c] - lo) / (hi - lo) - 1.0
        zn = min(max(zn, -1.0), 1.0)
        bins[b, 0] += 1.0
        bins[b, 1] += d0
        bins[b, 2] += d1
        bins[b, 3] += kappa
        bins[b, 4] += zn
        sum_k0 += kappa * d0
        sum_k1 += kappa * d1
        sum_kappa += kappa
        if d0 != 0.0 or d1 != 0.0:
            psi[c] = 0.5 * np.arctan2(d1, d0)
            if has_direction:
                s = d0 * ux + d1 * uy
                sum_d += s
                n_d += 1
                sum_kd += kappa * s
                region_acc[r, R_DIRECTION_SUM] += s
                region_acc[r, R_DIRECTION_COUNT] += 1.0
        else:
            psi[c] = 0.0  # the gauge of observables.fine_charges for director-less cells
    # ---- junctions: the pair order, globally and per region
    total = 0.0
    pairs = 0
    for j in range(junction_alive.shape[0]):
        if junction_alive[j] == 0:
            continue
        defined, p, a, b = junction_pair(he_cell, director, j)
        if not defined:
            continue
        total += p
        pairs += 1
        ra = cell_region[a]
        rb = cell_region[b]
        region_acc[ra, R_PAIR_SUM] += p
        region_acc[ra, R_PAIR_COUNT] += 1.0
        region_acc[rb, R_PAIR_SUM] += p
        region_acc[rb, R_PAIR_COUNT] += 1.0
    # ---- vertices: exact charges of the three- (four-) cell loops, binned by position
    has_target = cfg_f[CF_HAS_TARGET] != 0.0
    tx = cfg_f[CF_TX]
    ty = cfg_f[CF_TY]
    radius2 = cfg_f[CF_RADIUS] * cfg_f[CF_RADIUS]
    abs_charge = 0.0
    charged = 0
    near = 0.0
    away = 0.0
    for v in range(vertex_he.shape[0]):
        q2[v] = 0
        h0 = vertex_he[v]
        if h0 < 0:
            continue
        first = psi[he_cell[h0]]
        last = first
        turns = 0.0
        h = he_prev[h0] ^ 1
        n = 0
        while h != h0 and n < 64:
            p = psi[he_cell[h]]
            turns += np.rint((p - last) * INV_PI)
            last = p
            h = he_prev[h] ^ 1
            n += 1
        turns += np.rint((first - last) * INV_PI)
        q = -np.int64(turns)
        q2[v] = q
        if q == 0:
            continue
        charge = 0.5 * q
        x = pos[v, 0] - lx * np.floor(pos[v, 0] / lx)
        y = pos[v, 1] - ly * np.floor(pos[v, 1] / ly)
        ix = min(max(np.int64(x * (gx / lx)), 0), gx - 1)
        iy = min(max(np.int64(y * (gy / ly)), 0), gy - 1)
        bins[iy * gx + ix, 5] += charge
        abs_charge += abs(charge)
        charged += 1
        if has_target:
            dx = x - tx
            dy = y - ty
            dx -= lx * np.rint(dx / lx)
            dy -= ly * np.rint(dy / ly)
            if dx * dx + dy * dy <= radius2:
                near += charge
            else:
                away += abs(charge)
                jx = min(max(np.int64(x * (rx / lx)), 0), rx - 1)
                jy = min(max(np.int64(y * (ry / ly)), 0), ry - 1)
                region_acc[jy * rx + jx, R_CHARGE_AWAY] += abs(charge)
    # ---- the observation row
    o_nem = cfg_i[CI_NEMATIC]
    o_el = cfg_i[CI_ELONGATION]
    o_z = cfg_i[CI_ZETA]
    o_q = cfg_i[CI_CHARGE]
    for b in range(n_bins):
        den = max(bins[b, 0], 1.0)
        if o_nem >= 0:
            obs[o_nem + b] = _clip_finite(bins[b, 1] / den, -1.0, 1.0)
            obs[o_nem + n_bins + b] = _clip_finite(bins[b, 2] / den, -1.0, 1.0)
        if o_el >= 0:
            obs[o_el + b] = _clip_finite(bins[b, 3] / den, 0.0, 1.0)
        if o_z >= 0:
            obs[o_z + b] = _clip_finite(bins[b, 4] / den, -1.0, 1.0)
        if o_q >= 0:
            obs[o_q + b] = _clip_finite(bins[b, 5], -MAX_CHARGE_DENSITY, MAX_CHARGE_DENSITY)
    # ---- the scalars
    out[OUT_S] = total / pairs if pairs > 0 else 0.0
    out[OUT_PAIRS] = pairs
    out[OUT_S_DIRECTION] = sum_d / n_d if n_d > 0 else 0.0
    out[OUT_DIRECTED_CELLS] = n_d
    out[OUT_S_KAPPA] = np.sqrt(sum_k0 * sum_k0 + sum_k1 * sum_k1) / nc
    out[OUT_S_KAPPA_DIRECTION] = sum_kd / nc
    out[OUT_MEAN_ELONGATION] = sum_kappa / nc
    out[OUT_ABS_CHARGE] = abs_charge
    out[OUT_CHARGED] = charged
    out[OUT_CHARGE_NEAR_TARGET] = near
    out[OUT_ABS_CHARGE_AWAY] = away
    out[OUT_MEAN_ABS_ZETA] = sum_abs_zeta / nc
    for k in range(N_OUT):
        if not out[k] == out[k]:
            out[k] = 0.0


@kernel
def reward_terms(task, mode, cfg_f, out, prev, terms):
    """The weighted reward terms of one replica (see the module docstring), then prev = out."""
    for k in range(N_TERMS):
        terms[k] = 0.0
    if mode == MEASURE_AFTER_STEP:
        scale = max(abs(cfg_f[CF_LO]), abs(cfg_f[CF_HI]))
        activity = -out[OUT_MEAN_ABS_ZETA] / scale
        if task == TASK_ORDER:
            k = OUT_S_DIRECTION if cfg_f[CF_HAS_DIRECTION] != 0.0 else OUT_S
            terms[0] = cfg_f[CF_W0] * out[k] + 0.0
            terms[1] = cfg_f[CF_W1] * (out[k] - prev[k]) + 0.0
        else:
            terms[1] = -cfg_f[CF_W1] * out[OUT_ABS_CHARGE_AWAY] + 0.0
        terms[2] = cfg_f[CF_W2] * activity + 0.0
    for k in range(N_OUT):
        prev[k] = out[k]


@kernel
def measure(tissue, geom, mode, cfg_i, cfg_f, obs, out, prev, terms, region_of_cell,
            region_acc, cell_region, bins, psi, q2):
    """One replica: its geometry (into ``geom``, the simulation's own buffers, exactly as
    ``Simulation.geometry()`` computes it), ``measure_arrays`` and the reward terms. Returns
    the geometry status."""
    status = compute_geometry(tissue, tissue.pos, geom, cfg_f[CF_MAX_EDGE], True)
    measure_arrays(tissue.he_cell, tissue.he_prev, tissue.junction_alive, tissue.vertex_he,
                   tissue.pos, tissue.box, tissue.zeta, geom.centre, geom.director,
                   geom.elongation, cfg_i, cfg_f, obs, out, region_of_cell, region_acc,
                   cell_region, bins, psi, q2)
    out[OUT_STATUS] = status
    reward_terms(cfg_i[CI_TASK], mode, cfg_f, out, prev, terms)
    return status


@kernel
def measure_list(tissues, geoms, active, cfg_i, cfg_f, obs, out, prev, terms, region_of_cell,
                 region_acc, cell_region, bins, psi, q2):
    """``measure`` of every replica with ``active[b]`` != 0 (1: after a step, 2: at a reset),
    one after another. The replicas come as numba typed lists, so a call costs the same few
    microseconds for one replica as for many (a tissue and its geometry passed directly are 35
    arrays to unbox at every call)."""
    for b in range(len(tissues)):
        if active[b] != 0:
            measure(tissues[b], geoms[b], active[b], cfg_i, cfg_f[b], obs[b], out[b], prev[b],
                    terms[b], region_of_cell[b], region_acc[b], cell_region[b], bins[b], psi[b],
                    q2[b])


@parallel_kernel
def measure_batch(tissues, geoms, active, cfg_i, cfg_f, obs, out, prev, terms, region_of_cell,
                  region_acc, cell_region, bins, psi, q2):
    """``measure_list`` in parallel over replicas (one replica per thread)."""
    n = np.int64(len(tissues))
    for i in prange(n):
        b = np.int64(i)
        if active[b] == 0:
            continue
        measure(tissues[b], geoms[b], active[b], cfg_i, cfg_f[b], obs[b], out[b], prev[b],
                terms[b], region_of_cell[b], region_acc[b], cell_region[b], bins[b], psi[b],
                q2[b])


@kernel
def write_zeta(zeta, action, region_of_cell, lo, hi, per_cell):
    """zeta of every cell from an action in [-1, 1] (clipped): ``lo + (a + 1) / 2 (hi - lo)``
    of its own entry (``per_cell``) or of its region's; the formula of ``envs.zeta.ZetaMap``."""
    for c in range(zeta.shape[0]):
        a = action[c] if per_cell else action[region_of_cell[c]]
        a = min(max(a, -1.0), 1.0)
        zeta[c] = lo + (a + 1.0) * 0.5 * (hi - lo)


@kernel
def write_zeta_batch(tissues, active, actions, region_of_cell, lo, hi, per_cell):
    """``write_zeta`` for every active replica (row b of ``actions`` and ``region_of_cell``)."""
    for b in range(len(tissues)):
        if active[b] != 0:
            write_zeta(tissues[b].zeta, actions[b], region_of_cell[b], lo, hi, per_cell)
