"""Numbers from the stored runs: means over runs with intervals, the arrest test, pooled
profiles with error bars over defects, the zeta_c(p0) scan.

Everything here reads ``store.RunData`` (the HDF5 contents) and nothing else. Intervals over
runs are 95 % Student-t intervals of the mean (``vertex_env.stats``); profile error bars are
jackknife standard errors over the pooled +1 defects.
"""
from __future__ import annotations

import warnings

import numpy as np

from ..observables.profiles import DefectProfiles, correlation_from_moments
from ..stats import mean_ci, student_t_quantile
from .store import read_runs


def t95(n: int) -> float:
    """The 97.5 % quantile of Student's t with n - 1 degrees of freedom (NaN for n < 2): the
    half-width of a 95 % interval of a mean of n values is t95(n) * standard error."""
    return student_t_quantile(0.975, int(n) - 1) if n >= 2 else float("nan")


class quiet:
    """A context that silences numpy's RuntimeWarnings (means of empty or all-NaN slices)."""

    def __enter__(self):
        self._w = warnings.catch_warnings()
        self._w.__enter__()
        warnings.simplefilter("ignore", RuntimeWarning)

    def __exit__(self, *exc):
        self._w.__exit__(*exc)


def mean_interval(values) -> tuple:
    """(mean, half-width of its 95 % interval, n) of the finite ``values`` (``stats.mean_ci``)."""
    ci = mean_ci(values)
    return ci.estimate, ci.half_width, ci.n


def series_matrix(runs, key):
    """(steps, times, data (runs, steps)): the record ``key`` of every run on the union of
    their record steps, NaN where a run has no record (it stopped earlier, or its grid lacks
    the step)."""
    steps = np.unique(np.concatenate([r.records["step"] for r in runs]))
    times = np.full(len(steps), np.nan)
    data = np.full((len(runs), len(steps)), np.nan)
    for i, r in enumerate(runs):
        idx = np.searchsorted(steps, r.records["step"])
        data[i, idx] = np.asarray(r.records[key], float)
        times[idx] = r.records["time"]
    return steps, times, data


def reached(runs) -> list:
    """The runs that reached their end time (not stopped on an instability such as a
    crossing): their last records are all of one time, so end values and last-decade slopes
    compare."""
    return [r for r in runs if r.attrs.get("status") != "failed"]


def stop_times(runs) -> list:
    """When the runs that stopped on an instability stopped (their last record), sorted."""
    return sorted(float(r.records["time"][-1]) for r in runs if r.attrs.get("status") == "failed")


def mean_series(runs, key):
    """(t, mean, half-width of the 95 % interval over runs, number of runs) of a record; a run
    that stopped early counts only where it has data."""
    _, t, data = series_matrix(runs, key)
    with quiet():
        count = np.sum(np.isfinite(data), axis=0)
        mean = np.nanmean(data, axis=0)
        sd = np.nanstd(data, axis=0, ddof=1) if len(runs) > 1 else np.full(len(t), np.nan)
        half = np.array([t95(c) for c in count]) * sd / np.sqrt(np.maximum(count, 1))
    return t, mean, np.where(count > 1, half, np.nan), count


def value_at(run, key, time):
    """The record ``key`` of ``run`` at the record time nearest to ``time``."""
    t = run.records["time"]
    return run.records[key][int(np.argmin(np.abs(t - time)))]


def msd_slope(run, t_lo: float, t_hi: float) -> float:
    """Least-squares slope of log MSD against log t over the records with t_lo <= t <= t_hi
    (NaN with fewer than 3 such records or a non-positive MSD): 1 is diffusive, 2 ballistic,
    0 arrested."""
    t = np.asarray(run.records["time"], float)
    m = np.asarray(run.records["msd"], float)
    sel = (t >= t_lo * (1 - 1e-12)) & (t <= t_hi * (1 + 1e-12)) & (m > 0)
    if np.count_nonzero(sel) < 3:
        return float("nan")
    return float(np.polyfit(np.log(t[sel]), np.log(m[sel]), 1)[0])


def arrest_test(runs, t_end: float | None = None) -> dict:
    """The MSD log-log slope over the last decade of time, [t_end / 10, t_end], of every run,
    and its mean with a 95 % interval over the runs. ``t_end``: the latest time every run
    reached (by default)."""
    if t_end is None:
        t_end = min(float(r.records["time"][-1]) for r in runs)
    slopes = np.array([msd_slope(r, t_end / 10.0, t_end) for r in runs])
    mean, half, n = mean_interval(slopes)
    return dict(t_lo=t_end / 10.0, t_hi=t_end, slopes=slopes, mean=mean, half=half, n=n)


def pick_defect(run, step=None):
    """(snapshot, defect) for the +1 defect with the most vortex-like alignment in the
    snapshot at ``step`` (the run's earliest by default) of one run (vortices before asters);
    None if there is none."""
    if not run.snapshot_steps:
        return None
    snap = run.snapshot(run.snapshot_steps[0] if step is None else step)
    table = snap["defects"]
    best = None
    for row in table[table["charge"] == 1.0]:
        key = (0 if row["kind"] == 1 else 1, float(row["alignment"]))
        if best is None or key < best[0]:
            best = (key, {n: row[n] for n in table.dtype.names})
    return None if best is None else (snap, best[1])


# --------------------------------------------------------------------------- profiles
def _profile_values(cells, sides, junctions, n_def, annulus):
    """area, q, kappa, f (17, nbin), C from sums; the leading axes of the sums broadcast."""
    with np.errstate(invalid="ignore", divide="ignore"):
        n = cells[..., 0]
        area, q, kappa = (cells[..., k] / n for k in (1, 2, 3))
        f = np.moveaxis(sides / annulus[:, None], -1, -2) / np.asarray(n_def)[..., None, None]
        c = correlation_from_moments(junctions.reshape(-1, 6)).reshape(n.shape)
    return area, q, kappa, f, c


def _jackknife(loo):
    """Jackknife standard error over the first axis of leave-one-out values (NaN-aware)."""
    with quiet():
        n = np.sum(np.isfinite(loo), axis=0)
        mean = np.nanmean(loo, axis=0)
        var = np.nansum((loo - mean) ** 2, axis=0) * (n - 1) / np.maximum(n, 1)
    return np.where(n >= 2, np.sqrt(var), np.nan)


def pool_profiles(runs) -> dict:
    """{step: pooled profile} over runs, through ``observables.DefectProfiles`` (``from_sums``
    and ``merge``): exact pooled means, f_n and C_phi,gamma, with jackknife standard errors
    over the pooled defects (``<key>_err``) and the number of defects with a cell in each bin
    (``defects_in_bin``)."""
    out = {}
    steps = sorted({s for r in runs for s in r.profile_steps})
    for step in steps:
        parts = [r.profile(step) for r in runs if step in r.profile_steps]
        first = parts[0]
        dr, r_max = float(first["dr"]), float(first["r_max"])
        acc = None
        for p in parts:
            one = DefectProfiles.from_sums(
                dict(cells=p["cell_sums"], sides=p["side_counts"], junctions=p["junction_moments"],
                     n_defects=int(p["n_defects"]), n_snapshots=1), dr=dr, r_max=r_max)
            acc = one if acc is None else acc.merge(one)
        res = acc.result()
        edges = res.r_edges
        annulus = np.pi * (edges[1:] ** 2 - edges[:-1] ** 2)
        pooled = dict(r_edges=edges, r=res.r, area=res.area, q=res.q, kappa=res.kappa,
                      f=res.f, C_phi_gamma=res.C_phi_gamma, cell_counts=res.cell_counts,
                      junction_counts=res.junction_counts, n_defects=res.n_defects,
                      time=float(first["time"]), n_runs=len(parts), dr=dr)
        per_c = np.concatenate([p["defect_cell_sums"] for p in parts])
        per_s = np.concatenate([p["defect_side_counts"] for p in parts])
        per_j = np.concatenate([p["defect_junction_moments"] for p in parts])
        nd = len(per_c)
        pooled["defects_in_bin"] = (np.count_nonzero(per_c[..., 0] > 0, axis=0)
                                    if nd else np.zeros(len(annulus), np.int64))
        sums = acc.sums()
        if nd >= 2:
            loo = _profile_values(sums["cells"][None] - per_c, sums["sides"][None] - per_s,
                                  sums["junctions"][None] - per_j, np.full(nd, nd - 1.0),
                                  annulus)
            for key, values in zip(("area", "q", "kappa", "f", "C_phi_gamma"), loo):
                err = _jackknife(values)
                pooled[f"{key}_err"] = ({n: err[n] for n in range(err.shape[0])}
                                        if key == "f" else err)
        else:
            for key in ("area", "q", "kappa", "C_phi_gamma"):
                pooled[f"{key}_err"] = np.full(len(annulus), np.nan)
            pooled["f_err"] = {n: np.full(len(annulus), np.nan) for n in res.f}
        out[step] = pooled
    return out


def tissue_means(runs, step) -> dict:
    """Tissue-wide references at a step: mean area (box area / cells = 1), <q>, <kappa>, side
    fractions."""
    q, k, f = [], [], []
    for r in runs:
        i = np.flatnonzero(r.records["step"] == step)
        if len(i):
            q.append(r.records["mean_q"][i[0]])
            k.append(r.records["mean_kappa"][i[0]])
            f.append(r.records["side_fraction"][i[0]])
    return dict(area=1.0, mean_q=float(np.mean(q)) if q else np.nan,
                mean_kappa=float(np.mean(k)) if k else np.nan,
                side_fraction=np.mean(f, axis=0) if f else None)


# --------------------------------------------------------------------------- zeta_c(p0)
def onset_times(t_end: float) -> list:
    """The times at which the scan reports zeta_c: 100, 300, 1000, 3000, ... up to t_end, and
    t_end."""
    marks = [m * 10.0 ** k for k in range(1, 7) for m in (1.0, 3.0)]
    return sorted({m for m in marks if m < t_end * (1 - 1e-9)} | {float(t_end)})


def onset_bracket(zeta, first_t1, t) -> dict:
    """zeta_c at time ``t`` from the first-T1 times ``first_t1`` (len(zeta), seeds) of the runs
    at the grid ``zeta`` (sorted from the largest down; inf: no T1 at all).

    Each seed's bracket is (the last zeta without a T1 by t, the first with one), scanning
    down; returns ``zeta_c`` (mean of the seeds' midpoints), ``lo`` / ``hi`` (lowest and
    highest bracket end), ``n`` (seeds with a bracket) and ``status`` ("in" when every seed has
    one, else which of "above" (a T1 already at the largest zeta), "below" (none) occurred).
    """
    zeta = np.asarray(zeta, float)
    if np.any(np.diff(zeta) >= 0):
        raise ValueError("zeta must be sorted from the largest down")
    first_t1 = np.asarray(first_t1, float).reshape(len(zeta), -1)
    mids, lows, highs, states = [], [], [], set()
    for s in range(first_t1.shape[1]):
        if np.isnan(first_t1[:, s]).any():
            states.add("missing")  # a run not stored (yet): this seed says nothing
            continue
        hit = np.flatnonzero(first_t1[:, s] <= t)
        if len(hit) == 0:
            states.add("below")
        elif hit[0] == 0:
            states.add("above")
        else:
            j = hit[0]
            mids.append(0.5 * (zeta[j - 1] + zeta[j]))
            lows.append(zeta[j])
            highs.append(zeta[j - 1])
    n = len(mids)
    if n:
        states.add("in")
    nan = float("nan")
    return dict(zeta_c=float(np.mean(mids)) if n else nan, lo=float(min(lows)) if n else nan,
                hi=float(max(highs)) if n else nan, n=n, status="+".join(sorted(states)))


def zetac_scan(path, times=None) -> dict:
    """The zeta_c(p0) scan: grids over p0 x zeta (means over seeds at the common end time)
    and zeta_c(p0) with an interval at several times.

    zeta_c of one seed at time t: scanning zeta from its largest value down, the midpoint
    between the last zeta at which that seed had no T1 by t and the first at which it had one
    (the bracket). zeta_c(p0, t) is the mean of the seeds' midpoints; its interval runs from
    the lowest to the highest bracket end over the seeds, so it holds both the grid's
    resolution and the spread of the seeds. NaN (with ``zeta_c_status`` "above" or "below")
    when no seed has its onset inside the grid.
    """
    runs = read_runs(path)
    p0 = np.array(sorted({round(r.scene["p0"], 6) for r in runs}))
    zeta = np.array(sorted({round(r.scene["zeta"], 6) for r in runs}, reverse=True))
    seeds = sorted({int(r.scene["seed"]) for r in runs})
    # a run stopped on an instability ends early: the maps leave it out after its stop, and its
    # first T1 (if it had one) counts at every later time; only a stopped run without a T1 says
    # nothing after its stop. So the common time is that of the runs that did not stop.
    ended = [float(r.records["time"][-1]) for r in reached(runs)]
    t_end = min(ended) if ended else min(float(r.records["time"][-1]) for r in runs)
    times = onset_times(t_end) if times is None else sorted(float(t) for t in times)
    first = np.full((len(p0), len(zeta), len(seeds)), np.nan)  # time of the first T1
    stop = np.full_like(first, np.inf)  # when a stopped run stopped
    keys = ("non_hex", "S", "mean_kappa", "order_kappa", "t1_count", "n_plus1", "msd")
    grids = {k: np.full((len(p0), len(zeta), len(seeds)), np.nan) for k in keys}
    for r in runs:
        i = int(np.searchsorted(p0, round(r.scene["p0"], 6)))
        j = int(np.flatnonzero(zeta == round(r.scene["zeta"], 6))[0])
        s = seeds.index(int(r.scene["seed"]))
        t1 = np.asarray(r.records["t1_first"], float)
        done = np.isfinite(t1)
        first[i, j, s] = t1[done][0] if done.any() else np.inf
        last = float(r.records["time"][-1])
        if r.attrs.get("status") == "failed":
            stop[i, j, s] = last
        if last < t_end * (1 - 1e-9):
            continue  # stopped before the maps' time: not in them
        k_end = int(np.argmin(np.abs(r.records["time"] - t_end)))
        for key in keys:
            if key == "non_hex":
                grids[key][i, j, s] = 1.0 - r.records["side_fraction"][k_end][6]
            else:
                grids[key][i, j, s] = float(r.records[key][k_end])
    out = dict(p0=p0, zeta=zeta, seeds=seeds, t=t_end, times=np.array(times), first_t1=first,
               stopped=np.isfinite(stop))
    with quiet():
        for key, g in grids.items():
            out[key] = np.nanmean(g, axis=2)
    out["any_t1"] = np.any(first <= t_end, axis=2)
    zc = np.full((len(times), len(p0)), np.nan)
    lo, hi = np.full_like(zc, np.nan), np.full_like(zc, np.nan)
    status = np.full(zc.shape, "", dtype=object)
    n_used = np.zeros(zc.shape, np.int64)
    for a, t in enumerate(times):
        known = np.where(np.isinf(first) & (stop < t), np.nan, first)
        for i in range(len(p0)):
            b = onset_bracket(zeta, known[i], t)
            zc[a, i], lo[a, i], hi[a, i] = b["zeta_c"], b["lo"], b["hi"]
            status[a, i], n_used[a, i] = b["status"], b["n"]
    out.update(zeta_c=zc, zeta_c_lo=lo, zeta_c_hi=hi, zeta_c_status=status, zeta_c_seeds=n_used)
    return out
