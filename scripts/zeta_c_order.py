"""Measure zeta_c by order (issue 26, item 3): the activity at which the mean cell elongation
kappa leaves its elastic value, beside the first-T1 onset of the same runs, at 16x16, 32x32
and 64x64 with 5 seeds a point.

    python scripts/zeta_c_order.py all --out DIR [--workers 1] [--seeds A-B]  # runs, resumable
    python scripts/zeta_c_order.py --report --out DIR                 # markdown tables
    python scripts/zeta_c_order.py --figure PATH --out DIR            # |zeta_c| against p0

Jobs (``all`` runs them in turn; every run appends one JSON line to ``DIR/JOB.jsonl`` when it
ends, so the same command resumes): p0 in {3.0, 3.2, 3.4, 3.6, 3.8}, zeta in ``ZETA`` (steps of
0.01 from 0 to -0.1, then -0.12, -0.15, -0.2), seeds 0-4, dt = 0.01, the default
crossing repair, observables recorded at T/2 and T:

- ``n16``: 16x16 to T = 1000 (350 runs);
- ``n32``: 32x32 to T = 300 (350 runs);
- ``n64``: 64x64 to T = 150, p0 3.2 and 3.8 only, zeta 0 to -0.12 (120 runs).

Per run: the mean elongation kappa, S_kappa = |<kappa e^{2i psi}>| (``observables`` has no
S_kappa; this is ``observables.global_orders``, the ``order_kappa`` of the reproduction),
the pair order S, the mean shape index q, the non-hexagonal fraction, the T1 count (at T/2 and
T), the time of the first T1 (or none), T1 and repair counts, and the reason a run stopped if
``NumericalInstabilityError`` (or ``TopologyError`` from the final check) ended it.

Definitions (``onset``). The order onset of one (size, p0) at time t is the zeta closest to 0
on the grid at which the seed-mean of kappa passes a threshold, scanning only zetas more
contractile than the baseline's. Two thresholds:

1. ``order0``, the issue's: kappa above twice its zeta = 0 value. This is degenerate: a passive
   tissue relaxes to near-regular hexagons (kappa(0) ~ 1e-3), so any activity doubles kappa
   elastically and zeta_c lands at the first grid step, -0.01, for every p0 <= 3.6 (at 3.8 the
   passive tissue keeps kappa(0) ~ 0.09 at t = 100, 16x16).
2. ``elastic``: kappa above twice its value at zeta = -0.02 (the elastic baseline). Chosen
   (in an earlier attempt) after the first was found degenerate, fixed here before this grid
   was run, and not tuned to agree with the paper; both are reported. Note what it measures: a
   linear elastic response kappa ~ |zeta| would pass it at zeta = -0.04 for every p0, and the
   measured response is sublinear (16x16, p0 3.0, one seed, t = 100: kappa 0.024, 0.043,
   0.061, 0.087 at zeta -0.01, -0.02, -0.04, -0.08, one T1 by then at -0.08 only), so part of
   its p0 dependence can be the elastic response's curvature rather than order.

The first-T1 onset (``t1``) is the zeta closest to 0 at which at least one seed had a T1 by t
(so every run above it stayed six-sided: only T1s change neighbours). Each onset comes with a
95 % paired bootstrap interval over seeds (``scipy.stats.bootstrap``, percentile method, 9999
resamples, seeded): seeds are resampled jointly across the zeta grid (a seed is one initial
lattice) and the onset recomputed, baseline included; bounds are rounded outward to grid
points. The onset's true position lies between the grid zeta it names and the one above
(the bracket). Beside it, the project's own first-T1 zeta_c (``reproduce.analysis.
onset_bracket``: the mean over seeds of each seed's bracket midpoint, interval lowest to
highest bracket end). Every onset is also given at T/2: if it moves towards 0 between T/2 and
T, the value at T is an upper bound on |zeta_c|.

Cost (timed on this 2-core machine, one process, after compilation; cpu time depends on what
else runs): whole runs of the jobs (p0 3.4 / 3.2, zeta -0.06) took 6.2 s (n16), 6.0 s (n32)
and 13.5 s (n64) with the other core busy; on an idle machine stepping alone measured 0.0039,
0.0134 and 0.055 cpu-s per unit time (~4, ~4 and ~8 s a run, plus ~3 s at 64x64 to build the
tissue and check it twice). The cost barely depends on zeta (within ~20 %, T1s or not). So
n16 ~23-36, n32 ~25-35, n64 ~22-27 core-minutes: ~70-100 core-minutes for all 820 runs
(~100 on a shared machine), plus ~1.5 minutes of compilation per process on a cold numba
cache.
"""
from __future__ import annotations

import argparse
import json
import math
import time
import warnings
from pathlib import Path

import numpy as np

P0 = (3.0, 3.2, 3.4, 3.6, 3.8)
ZETA = tuple(round(z, 3) for z in [-0.01 * k for k in range(11)] + [-0.12, -0.15, -0.2])
SEEDS = range(5)
JOBS = {
    "n16": dict(nx=16, dt=0.01, t_end=1000.0, p0=P0, zeta=ZETA, seeds=SEEDS),
    "n32": dict(nx=32, dt=0.01, t_end=300.0, p0=P0, zeta=ZETA, seeds=SEEDS),
    "n64": dict(nx=64, dt=0.01, t_end=150.0, p0=(3.2, 3.8), zeta=ZETA[:12], seeds=SEEDS),
}
#: the thresholds: name -> (baseline zeta, factor, label)
THRESHOLDS = {
    "order0": (0.0, 2.0, "\u03ba > 2 \u03ba(\u03b6=0)"),
    "elastic": (-0.02, 2.0, "\u03ba > 2 \u03ba(\u03b6=-0.02)"),
}
DEFINITIONS = ("order0", "elastic", "t1")
LABELS = {**{k: v[2] for k, v in THRESHOLDS.items()}, "t1": "first T1 (any seed)"}
CONFIDENCE = 0.95
N_RESAMPLES = 9999
KEYS = ("kappa", "S_kappa", "S", "q", "non_hex", "t1_count")


# --------------------------------------------------------------------------- runs
def observe(sim):
    from vertex_env.observables import (
        elongation,
        global_orders,
        mean_shape_index,
        nematic_order,
        side_fractions,
    )

    return dict(t=round(sim.t, 6), kappa=float(np.mean(elongation(sim))),
                S_kappa=global_orders(sim)[0], S=float(nematic_order(sim)),
                q=mean_shape_index(sim), non_hex=float(1.0 - side_fractions(sim)[6]),
                t1_count=sim.t1_count)


def one_run(job, p0, zeta, seed):
    from vertex_env import NumericalInstabilityError, Scene, Simulation, TopologyError

    spec = JOBS[job]
    start = time.process_time()
    scene = Scene(nx=spec["nx"], ny=spec["nx"], dt=spec["dt"], p0=p0, zeta=zeta, seed=seed)
    sim = Simulation(scene)
    records, reason = [], "ok"
    for t_rec in (0.5 * spec["t_end"], spec["t_end"]):
        try:
            sim.run(t_rec - sim.t)
            sim.check()
        except (NumericalInstabilityError, TopologyError) as err:
            reason = (getattr(err, "reason", None) or str(err)).splitlines()[0][:200]
            break
        records.append(observe(sim))
    events = sim.t1_events
    return dict(job=job, nx=spec["nx"], dt=spec["dt"], t_end=spec["t_end"], p0=p0, zeta=zeta,
                seed=seed, reached=round(sim.t, 6), reason=reason,
                first_t1=float(events["time"][0]) if len(events) else None, t1=len(events),
                repairs=sim.repair_count, records=records,
                cpu_s=round(time.process_time() - start, 2))


def _key(p0, zeta, seed):
    return round(float(p0), 6), round(float(zeta), 6), int(seed)


def run_job(job, out, workers=1, seeds=None):
    from vertex_env.jobs import done_keys, run_rows

    spec = JOBS[job]
    path = Path(out) / f"{job}.jsonl"
    done = done_keys(path, lambda r: _key(r["p0"], r["zeta"], r["seed"]))
    todo = [(job, p0, z, s) for p0 in spec["p0"] for z in spec["zeta"] for s in spec["seeds"]
            if (seeds is None or s in seeds) and _key(p0, z, s) not in done]
    return run_rows(one_run, todo, lambda row: path,
                    ("job", "p0", "zeta", "seed", "reached", "reason", "t1", "cpu_s"), workers)


# --------------------------------------------------------------------------- analysis
def read_rows(out) -> dict:
    """{job: [run rows]} of every ``JOB.jsonl`` in ``out``."""
    rows = {}
    for path in sorted(Path(out).glob("*.jsonl")):
        rows[path.stem] = [json.loads(x) for x in path.read_text().splitlines() if x.strip()]
    return {k: v for k, v in rows.items() if v}


def _value(row, key, t):
    """The observable ``key`` of one run at time ``t`` (NaN if the run stopped before it);
    ``key = "t1"``: 1 if the run had a T1 by t, 0 if not, NaN if it stopped before t
    without one."""
    if key == "t1":
        if row["first_t1"] is not None and row["first_t1"] <= t + 1e-9:
            return 1.0
        return 0.0 if row["reached"] >= t - 1e-9 else float("nan")
    for rec in row["records"]:
        if abs(rec["t"] - t) < 1e-6:
            return float(rec[key])
    return float("nan")


def grid(rows, p0, key, t):
    """(zetas from 0 down, seeds, values (zeta, seed)) of the runs at ``p0``; NaN where a run
    is missing or stopped before ``t``."""
    sel = [r for r in rows if abs(r["p0"] - p0) < 1e-9]
    zetas = np.array(sorted({round(r["zeta"], 6) for r in sel}, reverse=True))
    seeds = sorted({int(r["seed"]) for r in sel})
    values = np.full((len(zetas), len(seeds)), np.nan)
    for r in sel:
        j = int(np.flatnonzero(np.isclose(zetas, r["zeta"]))[0])
        values[j, seeds.index(int(r["seed"]))] = _value(r, key, t)
    return zetas, seeds, values


def first_pass(means, zetas, baseline=None, factor=2.0, level=None):
    """Index into ``zetas`` (sorted from 0 down) of the first zeta at which ``means`` (..., zeta)
    exceeds the threshold: ``level`` if given (all zetas scanned), else ``factor`` times the
    value at ``baseline`` (only zetas below the baseline scanned). ``len(zetas)``: never
    passes. NaN means never pass."""
    zetas = np.asarray(zetas, float)
    means = np.asarray(means, float)
    if level is None:
        b = int(np.flatnonzero(np.isclose(zetas, baseline))[0])
        thr = factor * means[..., b:b + 1]
        scan = zetas < baseline - 1e-12
    else:
        thr = np.full(means.shape[:-1] + (1,), float(level))
        scan = np.ones(len(zetas), bool)
    with np.errstate(invalid="ignore"):
        passed = (means > thr) & scan
    return np.where(passed.any(axis=-1), np.argmax(passed, axis=-1), len(zetas))


def _definition(name):
    if name == "t1":
        return "t1", dict(level=0.0)
    baseline, factor, _ = THRESHOLDS[name]
    return "kappa", dict(baseline=baseline, factor=factor)


def onset(zetas, values, baseline=None, factor=2.0, level=None, confidence=CONFIDENCE,
          n_resamples=N_RESAMPLES, seed=0) -> dict:
    """The onset of one (size, p0) from ``values`` (zeta from 0 down, seed): ``zeta_c`` (the
    first grid zeta at which the seed-mean passes, ``first_pass``; None if none does),
    ``bracket`` (zeta_c and the grid zeta above it, between which the onset lies), ``ci`` (the
    paired bootstrap interval over seeds, rounded outward to grid points; a None bound: beyond
    the grid), ``status`` ("in"; "below": no zeta of the grid passes, so |zeta_c| exceeds
    its largest |zeta|; "above": the first zeta scanned passes already (a T1 at zeta = 0);
    "no baseline"), ``n`` (seeds) and the seed-means."""
    from scipy import stats

    zetas = np.asarray(zetas, float)
    values = np.asarray(values, float).reshape(len(zetas), -1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a zeta with no finished run
        means = np.nanmean(values, axis=1)
    n = values.shape[1]
    out = dict(zeta_c=None, bracket=(None, None), ci=(None, None), status="in", n=n,
               means=means.tolist())
    if level is None and (not np.isclose(zetas, baseline).any()
                          or not np.isfinite(means[np.isclose(zetas, baseline)][0])):
        out["status"] = "no baseline"
        return out
    kw = dict(baseline=baseline, factor=factor, level=level)
    first = int(first_pass(means, zetas, **kw))
    scanned = np.flatnonzero(zetas < baseline - 1e-12) if level is None else \
        np.arange(len(zetas))
    if first == len(zetas):
        out["status"] = "below"
    else:
        out["zeta_c"] = float(zetas[first])
        above = zetas[first - 1] if first > 0 else None
        out["bracket"] = (float(zetas[first]), None if above is None else float(above))
        if len(scanned) and first == scanned[0] and level is not None:
            out["status"] = "above"
    if n >= 2:
        def stat(*cols, axis=-1):
            x = np.stack(cols, axis=-2)  # (resamples, zeta, seed)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                return first_pass(np.nanmean(x, axis=-1), zetas, **kw).astype(float)

        res = stats.bootstrap(tuple(values), stat, paired=True, vectorized=True, axis=-1,
                              method="percentile", confidence_level=confidence,
                              n_resamples=n_resamples, rng=np.random.default_rng(seed))
        i_near, i_far = res.confidence_interval  # indices: low = nearer 0
        i_near, i_far = int(math.floor(i_near + 1e-9)), int(math.ceil(i_far - 1e-9))
        out["ci"] = (None if i_far >= len(zetas) else float(zetas[i_far]),
                     None if i_near >= len(zetas) else float(zetas[i_near]))
    return out


def project_onset(rows, p0, t) -> dict:
    """The project's first-T1 zeta_c (``reproduce.analysis.onset_bracket``) of these runs."""
    from vertex_env.reproduce.analysis import onset_bracket

    zetas, seeds, _ = grid(rows, p0, "t1", t)
    first = np.full((len(zetas), len(seeds)), np.nan)
    for r in rows:
        if abs(r["p0"] - p0) < 1e-9:
            j = int(np.flatnonzero(np.isclose(zetas, r["zeta"]))[0])
            stopped = r["reached"] < t - 1e-9
            ft = r["first_t1"]
            first[j, seeds.index(int(r["seed"]))] = (
                ft if ft is not None else (np.nan if stopped else np.inf))
    return onset_bracket(zetas, first, t)


def onsets(out, key_of_order="kappa") -> list:
    """Every onset of the runs in ``out``: one dict per (job, p0, definition, time) with
    ``onset``'s fields, ``t`` and ``when`` ("T/2" or "T"); the first-T1 rows also carry
    ``project`` (``project_onset``). ``key_of_order``: the observable of the order
    definitions (kappa or S_kappa)."""
    res = []
    for job, rows in read_rows(out).items():
        t_end = rows[0]["t_end"]
        for p0 in sorted({r["p0"] for r in rows}):
            for when, t in (("T/2", 0.5 * t_end), ("T", t_end)):
                for name in DEFINITIONS:
                    key, kw = _definition(name)
                    key = key_of_order if key == "kappa" else key
                    zetas, seeds, values = grid(rows, p0, key, t)
                    o = onset(zetas, values, **kw)
                    stopped = sum(1 for r in rows if abs(r["p0"] - p0) < 1e-9
                                  and r["reached"] < t - 1e-9)
                    o.update(job=job, nx=rows[0]["nx"], p0=p0, definition=name, key=key,
                             t=t, when=when, zetas=zetas.tolist(), seeds=seeds, stopped=stopped)
                    if name == "t1":
                        o["project"] = project_onset(rows, p0, t)
                    res.append(o)
    return res


# --------------------------------------------------------------------------- report
def _z(x):
    return "n/a" if x is None or not np.isfinite(x) else f"{x:.3g}" if x != 0 else "0"


def _cell(o):
    if o["status"] == "no baseline":
        return "n/a (no baseline run)"
    if o["zeta_c"] is None:
        text = f"< {_z(min(o['zetas']))} (never passes)"
    else:
        text = _z(o["zeta_c"])
    lo, hi = o["ci"]
    if o["n"] >= 2:
        text += f" [{'< ' + _z(min(o['zetas'])) if lo is None else _z(lo)}, " \
                f"{'< ' + _z(min(o['zetas'])) if hi is None else _z(hi)}]"
    return text


def _index(found):
    return {(o["job"], o["p0"], o["definition"], o["when"]): o for o in found}


def onset_table(out, key="kappa", with_t1=True) -> str:
    """Markdown: zeta_c per size and p0 under every definition, at T (T/2 in brackets), with
    the baselines and (``with_t1``) the first-T1 onsets, the project's beside."""
    found = onsets(out, key)
    idx = _index(found)
    sym = "\u03ba" if key == "kappa" else key
    head = ["size, T", "p0", f"{sym}(0), {sym}(-0.02)"]
    defs = DEFINITIONS if with_t1 else tuple(d for d in DEFINITIONS if d != "t1")
    head += [LABELS[d].replace("\u03ba", sym) for d in defs]
    head += ["first T1 (project: mean of seed midpoints)"] if with_t1 else []
    head += ["runs stopped before T"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for (job, p0, d, when), o in sorted(idx.items()):
        if d != DEFINITIONS[0] or when != "T":
            continue
        m = dict(zip(np.round(o["zetas"], 6), o["means"]))
        base = f"{m.get(0.0, float('nan')):.2g}, {m.get(-0.02, float('nan')):.2g}"
        cells = [f"{o['nx']}x{o['nx']}, {o['t']:g}", f"{p0:g}", base]
        for d2 in defs:
            a, h = idx[(job, p0, d2, "T")], idx[(job, p0, d2, "T/2")]
            half = "never" if h["status"] == "below" else _z(h["zeta_c"])
            cells.append(f"{_cell(a)} (T/2: {half})")
        if with_t1:
            pr = idx[(job, p0, "t1", "T")]["project"]
            ph = idx[(job, p0, "t1", "T/2")]["project"]
            cells.append(f"{_z(pr['zeta_c'])} [{_z(pr['lo'])}, {_z(pr['hi'])}] "
                         f"({pr['status']}; T/2: {_z(ph['zeta_c'])})")
        cells.append(str(o["stopped"]))
        lines.append("| " + " | ".join(cells) + " |")
    note = (f"\n\nzeta_c: the grid zeta closest to 0 at which the seed-mean passes (the onset lies "
            f"between it and the grid zeta above); [..]: {CONFIDENCE:.0%} paired bootstrap "
            f"interval over seeds (percentile, {N_RESAMPLES} resamples), rounded outward to "
            f"grid points. The threshold {LABELS['order0']} is the issue's and is degenerate "
            "for p0 <= 3.6 (passive tissues relax to near-regular hexagons, \u03ba(0) ~ 1e-3, so "
            "any activity doubles it elastically); "
            f"{LABELS['elastic']} was chosen after it was found so, not tuned to agree with the "
            "paper" + ("" if key == "kappa" else f"; this table applies both to {key}")
            + ". First T1 (any seed): the zeta closest to 0 at which at least one seed had a T1 "
            "by T. If zeta_c at T lies nearer 0 than at T/2, the onset still moves and |zeta_c| "
            "at T is an upper bound.\n")
    return "\n".join(lines) + note


def claims(out, definitions=DEFINITIONS) -> list:
    """[(claim, kind, measured at, measured here, agrees?, criterion)] of the paper's zeta_c
    claims, re-measured under each definition at each size (rows as
    ``vertex_env.reproduce.claims``)."""
    from vertex_env.reproduce.claims import MEASURE, REPRO, SANITY

    found = onsets(out)
    idx = _index(found)
    all_rows = read_rows(out)
    res = []
    for job, rows in all_rows.items():
        p0s = sorted({r["p0"] for r in rows})
        t_end = rows[0]["t_end"]
        nx = rows[0]["nx"]
        seeds = sorted({r["seed"] for r in rows})
        at = f"{nx}x{nx}, {len(seeds)} runs a point, {len(rows)} runs, t = {t_end:g}"
        for d in definitions:
            lab = LABELS[d]
            os_ = [idx[(job, p, d, "T")] for p in p0s]
            # 1. six-sided above zeta_c
            hits, total, nonhex = 0, 0, 0.0
            for p, o in zip(p0s, os_):
                if o["zeta_c"] is None and o["status"] != "below":
                    continue
                zc = o["zeta_c"] if o["zeta_c"] is not None else -np.inf
                for r in rows:
                    if abs(r["p0"] - p) < 1e-9 and r["zeta"] > zc + 1e-12:
                        total += 1
                        hits += _value(r, "t1", t_end) == 1.0
                        nonhex = max(nonhex, _value(r, "non_hex", t_end))
            res.append((f"Above \u03b6_c < 0 cells stay six-sided [\u03b6_c: {lab}]",
                        SANITY if d == "t1" else REPRO, at,
                        f"runs at a \u03b6 above \u03b6_c with a T1 by t = {t_end:g}: {hits} of "
                        f"{total}; largest non-hexagonal fraction there: {nonhex:.3g}",
                        "n/a" if not total else "yes" if hits == 0 else "**no**",
                        "no run at a \u03b6 nearer 0 than \u03b6_c had a T1 (only T1s change "
                        "neighbours)" + (" (holds by construction)" if d == "t1" else "")))
            # 2. order below zeta_c
            pairs = []
            for p, o in zip(p0s, os_):
                if o["zeta_c"] is None or o["bracket"][1] is None:
                    continue
                zs, _, S = grid(rows, p, "S", t_end)
                _, _, K = grid(rows, p, "kappa", t_end)
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", RuntimeWarning)
                    S, K = np.nanmean(S, axis=1), np.nanmean(K, axis=1)
                ja = int(np.flatnonzero(np.isclose(zs, o["bracket"][1]))[0])
                jb = int(np.flatnonzero(np.isclose(zs, o["zeta_c"]))[0])
                pairs.append((p, S[ja], S[jb], K[ja], K[jb]))
            res.append((f"Below \u03b6_c local nematic order develops [\u03b6_c: {lab}]", REPRO,
                        at, "S (mean \u03ba) at the grid \u03b6 just above -> at \u03b6_c: "
                        + (", ".join(f"p0={p:g}: {a:.2g} ({ka:.2g}) -> {b:.2g} ({kb:.2g})"
                                     for p, a, b, ka, kb in pairs) or "no onset in the grid"),
                        "n/a" if not pairs else "yes" if all(b > a for _, a, b, _, _ in pairs)
                        else "**no**",
                        "S at \u03b6_c > S at the grid \u03b6 above it, at every p0"))
            # 3. |zeta_c| decreases with p0
            fin = [(p, o) for p, o in zip(p0s, os_) if o["zeta_c"] is not None]
            mags = [-o["zeta_c"] for _, o in fin]

            def bound(x):
                return -np.inf if x is None else x
            dec = bool(len(fin) >= 2 and len(fin) == len(p0s)
                       and np.all(np.diff(mags) <= 1e-12)
                       and bound(fin[-1][1]["ci"][0]) > bound(fin[0][1]["ci"][1]))
            res.append((f"|\u03b6_c| decreases as p0 grows [\u03b6_c: {lab}]", REPRO, at,
                        "\u03b6_c = " + ", ".join(f"{_cell(o)} (p0={p:g})"
                                                  for p, o in zip(p0s, os_)),
                        "n/a" if len(p0s) < 2 else "yes" if dec else "**no**",
                        "an onset in the grid at every p0, |\u03b6_c| non-increasing in p0, and "
                        "the interval at the largest p0 entirely nearer 0 than the one at the "
                        "smallest"))
            # 4. does the onset still move?
            half = [idx[(job, p, d, "T/2")] for p in p0s]
            same = [h["zeta_c"] == o["zeta_c"] for h, o in zip(half, os_)
                    if "no baseline" not in (h["status"], o["status"])]
            res.append((f"(the onset no longer moves) [\u03b6_c: {lab}]", MEASURE, at,
                        f"\u03b6_c at t = {0.5 * t_end:g} -> {t_end:g}: "
                        + ", ".join(f"p0={p:g}: {_z(h['zeta_c'])} -> {_z(o['zeta_c'])}"
                                    for p, h, o in zip(p0s, half, os_)),
                        "n/a" if not same else "yes" if all(same) else "**no**",
                        "the same grid \u03b6_c at T/2 and T at every p0 (if it moved towards "
                        "0, |\u03b6_c| at T is an upper bound)"))
    return res


def claims_rows(out, definitions=DEFINITIONS) -> str:
    """``claims`` as a markdown table (the columns of docs' claims table)."""
    from vertex_env.reproduce.claims import claims_markdown

    return claims_markdown(claims(out, definitions))


def cost_summary(out) -> str:
    lines = []
    for job, rows in read_rows(out).items():
        bad = [r for r in rows if r["reason"] != "ok"]
        lines.append(f"- `{job}`: {len(rows)} runs, {len(bad)} stopped early, "
                     f"{sum(r['cpu_s'] for r in rows) / 60:.1f} core-minutes")
        for r in bad:
            lines.append(f"  - p0 {r['p0']:g}, zeta {r['zeta']:g}, seed {r['seed']} stopped at "
                         f"t = {r['reached']:g}: {r['reason']}")
    return "\n".join(lines) + "\n"


def report(out) -> str:
    return ("## zeta_c by order: onsets (mean elongation \u03ba)\n\n" + onset_table(out)
            + "\n## The same with S_kappa = |<\u03ba e^{2i\u03c8}>|\n\n"
            + onset_table(out, "S_kappa", with_t1=False)
            + "\n## The paper's zeta_c claims under each definition\n\n" + claims_rows(out)
            + "\n## Runs\n\n" + cost_summary(out))


def figure(out, dest):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    found = onsets(out)
    jobs = sorted({o["job"] for o in found}, key=lambda j: next(o["nx"] for o in found
                                                                 if o["job"] == j))
    colours = dict(zip(jobs, ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple")))
    fig, axes = plt.subplots(1, len(DEFINITIONS), figsize=(4 * len(DEFINITIONS), 3.6),
                             sharey=True)
    for ax, d in zip(np.atleast_1d(axes), DEFINITIONS):
        for k, job in enumerate(jobs):
            shift = 0.015 * (k - 0.5 * (len(jobs) - 1))
            for when, mfc in (("T", None), ("T/2", "none")):
                sel = [o for o in found if o["job"] == job and o["definition"] == d
                       and o["when"] == when]
                if not sel:
                    continue
                floor = -min(sel[0]["zetas"])
                label = f"{sel[0]['nx']}x{sel[0]['nx']}, t = {sel[0]['t']:g}"
                fin = [o for o in sel if o["zeta_c"] is not None]
                x = np.array([o["p0"] for o in fin]) + shift + (0.005 if mfc else 0.0)
                y = np.array([-o["zeta_c"] for o in fin])
                lo = np.array([floor if o["ci"][0] is None else -o["ci"][0] for o in fin])
                hi = np.array([np.nan if o["ci"][1] is None else -o["ci"][1] for o in fin])
                err = np.vstack([np.nan_to_num(y - hi), np.nan_to_num(lo - y)])
                ax.errorbar(x, y, yerr=err, fmt="o" + ("" if mfc else "-"), ms=4, capsize=2,
                            lw=1, color=colours[job], mfc=mfc or colours[job], label=label)
                if d == "t1" and not mfc:  # the project's first-T1 zeta_c beside
                    pr = [(o["p0"] + shift, -o["project"]["zeta_c"]) for o in sel
                          if np.isfinite(o["project"]["zeta_c"])]
                    if pr:
                        ax.plot(*zip(*pr), "x", color=colours[job], ms=5)
                never = [o["p0"] + shift for o in sel if o["status"] == "below"]
                ax.plot(never, [floor] * len(never), "^", color=colours[job],
                        mfc=mfc or colours[job])
        ax.set_title(LABELS[d] + ("; x: the project's (mean of seed midpoints)"
                                  if d == "t1" else ""), fontsize=9)
        ax.set_xlabel("p0")
    ax0 = np.atleast_1d(axes)[0]
    ax0.set_ylabel("|\u03b6_c| (95 % bootstrap over seeds)")
    ax0.legend(fontsize=6, title="filled: T, open: T/2; ^: beyond the grid", title_fontsize=6)
    fig.tight_layout()
    fig.savefig(dest, dpi=130)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("job", nargs="?", choices=sorted(JOBS) + ["all"])
    ap.add_argument("--out", required=True)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--seeds", help="A-B, a sub-range of the jobs' seeds")
    ap.add_argument("--report", action="store_true", help="print the markdown tables")
    ap.add_argument("--figure", help="write |zeta_c| against p0 to this PNG")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.figure:
        figure(out, args.figure)
    if args.report or (args.job is None and not args.figure):
        print(report(out))
    if args.job is None:
        return
    seeds = None
    if args.seeds:
        lo, hi = map(int, args.seeds.split("-"))
        seeds = range(lo, hi + 1)
    for job in (sorted(JOBS) if args.job == "all" else [args.job]):
        run_job(job, out, args.workers, seeds)


if __name__ == "__main__":
    main()
