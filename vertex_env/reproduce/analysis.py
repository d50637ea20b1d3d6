"""Numbers from the stored runs: averages over runs, pooled profiles, the phase grid, zeta_c.

Everything here reads ``store.RunData`` (the HDF5 contents) and nothing else.
"""
from __future__ import annotations

import numpy as np

from ..observables.profiles import correlation_from_moments

from .store import read_runs


def mean_series(runs, key):
    """(t, (mean, standard error)) of a record over runs; a run that stopped early counts
    only where it has data."""
    n = max(len(r.records["time"]) for r in runs)
    longest = max(runs, key=lambda r: len(r.records["time"]))
    t = np.asarray(longest.records["time"], float)
    data = np.full((len(runs), n), np.nan)
    for i, r in enumerate(runs):
        v = np.asarray(r.records[key], float)
        data[i, :len(v)] = v
    with np.errstate(invalid="ignore"), _quiet():
        mean = np.nanmean(data, axis=0)
        count = np.sum(np.isfinite(data), axis=0)
        sem = np.nanstd(data, axis=0) / np.sqrt(np.maximum(count, 1))
    return t, (mean, np.where(count > 1, sem, 0.0))


class _quiet:
    def __enter__(self):
        import warnings

        self._w = warnings.catch_warnings()
        self._w.__enter__()
        warnings.simplefilter("ignore", RuntimeWarning)

    def __exit__(self, *exc):
        self._w.__exit__(*exc)


def value_at(run, key, time):
    """The record ``key`` of ``run`` at the record time nearest to ``time``."""
    t = run.records["time"]
    return run.records[key][int(np.argmin(np.abs(t - time)))]


def pick_defect(runs):
    """(run, snapshot, defect) for the +1 defect with the most vortex-like alignment in the
    earliest snapshot of the runs (vortices preferred over asters); None if there is none."""
    best = None
    for run in runs:
        if not run.snapshot_steps:
            continue
        snap = run.snapshot(run.snapshot_steps[0])
        table = snap["defects"]
        for row in table[table["charge"] == 1.0]:
            key = (0 if row["kind"] == 1 else 1, float(row["alignment"]))
            if best is None or key < best[0]:
                best = (key, run, snap, {n: row[n] for n in table.dtype.names})
    return None if best is None else best[1:]


def pool_profiles(runs) -> dict:
    """{step: pooled profile} over runs: cell means weighted by their pair counts, f_n by the
    number of defects, C_phi_gamma from the pooled junction moments (exact)."""
    out = {}
    steps = sorted({s for r in runs for s in r.profile_steps})
    for step in steps:
        parts = [r.profile(step) for r in runs if step in r.profile_steps]
        edges = parts[0]["r_edges"]
        counts = sum(np.asarray(p["cell_counts"], float) for p in parts)
        nd = sum(int(p["n_defects"]) for p in parts)
        pooled = dict(r_edges=edges, r=0.5 * (edges[1:] + edges[:-1]), cell_counts=counts,
                      n_defects=nd, time=float(parts[0]["time"]), n_runs=len(parts))
        with np.errstate(invalid="ignore", divide="ignore"):
            for key in ("area", "q", "kappa"):
                s = sum(np.nan_to_num(np.asarray(p[key], float)) * p["cell_counts"]
                        for p in parts)
                pooled[key] = np.where(counts > 0, s / counts, np.nan)
            f = sum(np.asarray(p["f"], float) * int(p["n_defects"]) for p in parts)
            f = f / nd if nd else np.full_like(f, np.nan)
            pooled["f"] = {n: f[n] for n in range(f.shape[0])}
            m = sum(np.asarray(p["junction_moments"], float) for p in parts)
            pooled["C_phi_gamma"] = correlation_from_moments(m)
            pooled["junction_counts"] = m[:, 0]
        out[step] = pooled
    return out


def tissue_means(runs, step) -> dict:
    """Tissue-wide references at a step: mean area (box area / cells = 1), <q>, side fractions."""
    q, f = [], []
    for r in runs:
        i = np.flatnonzero(r.records["step"] == step)
        if len(i):
            q.append(r.records["mean_q"][i[0]])
            f.append(r.records["side_fraction"][i[0]])
    return dict(area=1.0, mean_q=float(np.mean(q)) if q else np.nan,
                side_fraction=np.mean(f, axis=0) if f else None)


def phase_grid(path) -> dict:
    """Means over seeds at the end of every sweep run, on the (p0, zeta) grid, and zeta_c(p0).

    zeta_c(p0): scanning zeta from its largest value down, the midpoint between the last zeta
    at which no run had a T1 by the measuring time and the first at which one had. NaN if T1s
    occur already at the largest zeta or never.
    """
    runs = read_runs(path)
    p0 = np.array(sorted({round(r.scene["p0"], 6) for r in runs}))
    zeta = np.array(sorted({round(r.scene["zeta"], 6) for r in runs}, reverse=True))
    shape = (len(p0), len(zeta))
    acc = {k: [[[] for _ in zeta] for _ in p0] for k in ("non_hex", "S", "t1_count", "msd",
                                                          "n_plus1", "mean_q", "mean_kappa")}
    t_end = []
    for r in runs:
        i = int(np.searchsorted(p0, round(r.scene["p0"], 6)))
        j = int(np.flatnonzero(zeta == round(r.scene["zeta"], 6))[0])
        rec = r.records
        acc["non_hex"][i][j].append(1.0 - rec["side_fraction"][-1][6])
        for k in ("S", "t1_count", "msd", "n_plus1", "mean_q", "mean_kappa"):
            acc[k][i][j].append(float(rec[k][-1]) if k in rec else np.nan)
        t_end.append(float(rec["time"][-1]))
    out = dict(p0=p0, zeta=zeta, t=max(t_end), seeds=max(len(v) for row in acc["S"] for v in row))
    for k, table in acc.items():
        grid = np.full(shape, np.nan)
        for i in range(len(p0)):
            for j in range(len(zeta)):
                if table[i][j]:
                    grid[i, j] = np.mean(table[i][j])
        out[k] = grid
    out["any_t1"] = np.array([[bool(np.any(np.array(acc["t1_count"][i][j]) > 0))
                               for j in range(len(zeta))] for i in range(len(p0))])
    zc = np.full(len(p0), np.nan)
    for i in range(len(p0)):
        hit = np.flatnonzero(out["any_t1"][i])
        if len(hit) and hit[0] > 0:
            zc[i] = 0.5 * (zeta[hit[0] - 1] + zeta[hit[0]])
    out["zeta_c"] = zc
    return out
