"""The paper's qualitative claims (docs/model.md, "What the paper reports"), measured on the
stored runs.

Each claim is checked by a criterion fixed here, in code; the criterion is printed beside the
numbers so a reader can judge it, with the size, number of runs and time it was measured at.
Rows are of three kinds:

* ``reproduction``: the claim could fail in this model, and the runs test it;
* ``sanity check``: the claim holds by construction (the tension alignment follows from the
  gamma0 formula; "six-sided above zeta_c" follows when zeta_c is defined by the first T1,
  since only T1s change neighbours); the row checks the code, not the paper;
* ``measurement check``: a check of the measurement itself (does the onset still move?).

Nothing here changes a threshold to make a claim pass.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from . import analysis as A
from .spec import SET_NOTES
from .store import by_label, file_meta, read_runs

REPRO, SANITY, MEASURE = "reproduction", "sanity check", "measurement check"
#: The arrest criterion: the MSD log-log slope over the last decade of time, upper end of its
#: 95 % interval over runs, below this (diffusion is 1, a ballistic flow 2, an arrested tissue 0).
ARREST_SLOPE = 0.5
#: A run is globally ordered when |<e^{2i psi}>| exceeds this and it has at most one +1 defect.
GLOBAL_ORDER = 0.5
#: Vortices and asters are counted from this time on (before, the finder reports the noise of
#: the barely deformed initial lattice: 15-17 +1 defects in every set at t < 10).
VORTEX_FROM_T = 300.0


def _fmt(x, nd=3):
    if x is None or (isinstance(x, (float, np.floating)) and not np.isfinite(x)):
        return "n/a"
    return f"{x:.{nd}g}"


def _pm(mean, half, nd=3):
    return _fmt(mean, nd) + ("" if not np.isfinite(half) else f" \u00b1 {_fmt(half, 2)}")


def where(runs, t=None, per=None) -> str:
    """'32x32, 10 runs, t = 4e4' for a list of runs (``per``: 'a set', 'a point', ...)."""
    s = runs[0].scene
    t = min(float(r.records["time"][-1]) for r in runs) if t is None else t
    return (f"{s['nx']}x{s['ny']}, {len(runs)} run{'s' if len(runs) != 1 else ''}"
            + (f" {per}" if per else "") + f", t = {t:g}")


def tension_alignment(snap) -> dict:
    """Mean tension of junctions aligned with / perpendicular to their cells' directors.

    alignment c_j = mean over the junction's two cells (with a director) of cos 2 theta,
    theta the angle between the junction and the cell's director.
    """
    alive = np.asarray(snap["junction_alive"]) == 1
    cells = np.asarray(snap["junction_cells"])[alive]
    edge = np.asarray(snap["junction_edge"], float)[alive]
    gamma = np.asarray(snap["tension"], float)[alive]
    psi = np.asarray(snap["director_angle"], float)
    ang = np.arctan2(edge[:, 1], edge[:, 0])
    c = np.cos(2 * (ang[:, None] - psi[cells]))  # NaN for director-less cells
    with A.quiet():
        c = np.nanmean(c, axis=1)
    ok = np.isfinite(c)
    c, gamma = c[ok], gamma[ok]
    return dict(aligned=float(np.mean(gamma[c > 0.5])) if np.any(c > 0.5) else np.nan,
                perpendicular=float(np.mean(gamma[c < -0.5])) if np.any(c < -0.5) else np.nan,
                corr=float(np.corrcoef(c, gamma)[0, 1]) if len(c) > 2 else np.nan)


def _region_mean(p, key, r_lo, r_hi):
    sel = (p["r"] >= r_lo) & (p["r"] < r_hi) & (p["cell_counts"] > 0)
    w = p["cell_counts"][sel]
    v = p[key][sel]
    return float(np.sum(v * w) / np.sum(w)) if np.sum(w) > 0 else np.nan


def _profile_numbers(p, ref) -> dict:
    """The numbers behind the profile claims for one pooled profile (``analysis.pool_profiles``)."""
    out = dict(a_core=_region_mean(p, "area", 0, 0.6), a_far=_region_mean(p, "area", 3, 1e9),
               k_core=_region_mean(p, "kappa", 0, 0.6), k_far=_region_mean(p, "kappa", 3, 1e9),
               q_far=_region_mean(p, "q", 4, 1e9))
    ok = p["cell_counts"] > 0
    r, q = p["r"][ok], p["q"][ok]
    inner = r < 3.0
    i_min = int(np.argmin(np.where(inner, q, np.inf)))
    after = inner & (r > r[i_min])
    i_max = int(np.flatnonzero(after)[np.argmax(q[after])]) if after.any() else i_min
    out.update(q_min=q[i_min], r_min=r[i_min], q_max=q[i_max], r_max=r[i_max])
    f5 = p["f"][5]
    core = (p["r"] < 0.8) & np.isfinite(f5)
    ann = np.pi * (p["r_edges"][1:] ** 2 - p["r_edges"][:-1] ** 2)
    out["f5_core"] = float(np.sum(f5[core] * ann[core]) / (np.pi * 0.8 ** 2))
    out["f5_tissue"] = (float(ref["side_fraction"][5]) if ref["side_fraction"] is not None
                        else np.nan)  # cells have unit mean area: density = fraction
    c = p["C_phi_gamma"]
    near = (p["r"] >= 0.4) & (p["r"] < 2.0) & np.isfinite(c)
    out["c_near"] = float(np.mean(c[near])) if near.any() else np.nan
    return out


def profile_claims(path) -> list:
    """The claims about the surroundings of +1 defects, at every stored profile time."""
    groups = by_label(read_runs(path))
    runs = [r for r in next(iter(groups.values())) if r.profile_steps]
    pooled = A.pool_profiles(runs)
    s = runs[0].scene
    per = [(p, _profile_numbers(p, A.tissue_means(runs, step)))
           for step, p in sorted(pooled.items())]
    at = (f"{s['nx']}x{s['ny']}, {len(runs)} runs, p0 = {s['p0']:g}, \u03b6 = {s['zeta']:g}; "
          + "; ".join(f"t = {p['time']:g}: {p['n_defects']} defects" for p, _ in per))

    def row(claim, text, test, criterion):
        measured = "; ".join(f"t = {p['time']:g}: {text(n)}" for p, n in per)
        verdicts = [bool(test(n)) for _, n in per]
        verdict = (("yes" if verdicts[0] else "**no**") if len(verdicts) == 1 else
                   "; ".join(f"t = {p['time']:g}: {'yes' if v else '**no**'}"
                             for (p, _), v in zip(per, verdicts)))
        return (claim, REPRO, at, measured, verdict, criterion)

    return [
        row("Cells near a +1 core are smaller",
            lambda n: f"area r < 0.6 {_fmt(n['a_core'])}, r >= 3 {_fmt(n['a_far'])}",
            lambda n: n["a_core"] < n["a_far"], "area(r < 0.6) < area(r >= 3)"),
        row("... and more isotropic",
            lambda n: f"\u03ba r < 0.6 {_fmt(n['k_core'])}, r >= 3 {_fmt(n['k_far'])}",
            lambda n: n["k_core"] < n["k_far"], "\u03ba(r < 0.6) < \u03ba(r >= 3)"),
        row("q is minimal at the core, maximal just outside",
            lambda n: (f"min {_fmt(n['q_min'])} at r = {n['r_min']:.1f}, then max "
                       f"{_fmt(n['q_max'])} at r = {n['r_max']:.1f}; q(r >= 4) "
                       f"{_fmt(n['q_far'])}"),
            lambda n: n["r_min"] < 0.8 and n["q_max"] > n["q_far"],
            "minimum of q(r < 3) in the first bins (r < 0.8), then a maximum above q(r >= 4)"),
        row("Five-sided cells are over-represented at the core",
            lambda n: (f"5-sided cells per unit area within r < 0.8 {_fmt(n['f5_core'])} vs "
                       f"{_fmt(n['f5_tissue'])} tissue-wide"),
            lambda n: n["f5_core"] > n["f5_tissue"],
            "f_5 averaged over r < 0.8 > tissue-wide density of 5-sided cells"),
        row("Concentric rings of high tension surround the core",
            lambda n: f"mean C\u03c6,\u03b3(0.4 <= r < 2) {_fmt(n['c_near'])}",
            lambda n: n["c_near"] > 0,
            "mean C\u03c6,\u03b3 over 0.4 <= r < 2 > 0 (tension highest on junctions "
            "tangential to the core, \u03c6 = \u03c0/2)"),
    ]


def _name(lab, runs):
    s = runs[0].scene
    note = SET_NOTES.get(lab)
    return f"{lab} (p0={s['p0']:g}, \u03b6={s['zeta']:g}" + (f"; {note})" if note else ")")


def zetac_claims(path) -> list:
    g = A.zetac_scan(path)
    runs = read_runs(path)
    at = where(runs, g["t"], None).replace(f"{len(runs)} runs",
                                           f"{len(g['seeds'])} runs a point, {len(runs)} runs")
    last = len(g["times"]) - 1
    zc, lo, hi = g["zeta_c"][last], g["zeta_c_lo"][last], g["zeta_c_hi"][last]
    finite = np.isfinite(zc)
    rows = []
    above, pairs = [], []
    for i in range(len(g["p0"])):
        if not np.isfinite(zc[i]):
            continue
        sel_above = g["zeta"] > hi[i] - 1e-12  # every seed's last zeta without a T1, and above
        above.append(np.nanmax(g["non_hex"][i][sel_above]))
        ja = int(np.flatnonzero(g["zeta"] > zc[i])[-1])  # zeta sorted from the largest down
        pairs.append((g["p0"][i], g["S"][i][ja], g["S"][i][ja + 1], g["mean_kappa"][i][ja],
                      g["mean_kappa"][i][ja + 1]))
    text = ", ".join(f"p0={p:g}: {_fmt(z, 3)} [{_fmt(a, 3)}, {_fmt(b, 3)}]" if np.isfinite(z)
                     else f"p0={p:g}: none in range ({st})"
                     for p, z, a, b, st in zip(g["p0"], zc, lo, hi, g["zeta_c_status"][last]))
    rows.append(("Above a threshold \u03b6_c < 0 cells stay six-sided", SANITY, at,
                 f"\u03b6_c (T1 onset by t = {g['t']:g}; interval: lowest to highest bracket end "
                 f"over runs): {text}; largest non-hexagonal fraction at or above every run's "
                 f"last \u03b6 without a T1: {_fmt(max(above) if above else np.nan)}",
                 "yes" if bool(finite.any() and np.all(zc[finite] < 0) and above
                               and max(above) == 0) else "**no**",
                 "\u03b6_c < 0 where found, and no non-hexagonal cell above it (holds by "
                 "construction: \u03b6_c is the first T1, and only T1s change neighbours)"))
    rows.append(("Below \u03b6_c local nematic order develops", REPRO, at,
                 "S (mean \u03ba) at the grid \u03b6 just above -> just below \u03b6_c: "
                 + ", ".join(f"p0={p:g}: {_fmt(a, 2)} ({_fmt(ka, 2)}) -> {_fmt(b, 2)} "
                             f"({_fmt(kb, 2)})" for p, a, b, ka, kb in pairs),
                 "yes" if pairs and all(b > a for _, a, b, _, _ in pairs) else "**no**",
                 "S just below \u03b6_c > S just above, at every p0"))
    pz, mag = g["p0"][finite], -zc[finite]
    lo_f, hi_f = lo[finite], hi[finite]
    dec = bool(len(mag) >= 2 and np.all(np.diff(mag) <= 1e-12) and lo_f[-1] > hi_f[0])
    rows.append(("|\u03b6_c| decreases as p0 grows", REPRO, at,
                 "|\u03b6_c| = " + ", ".join(f"{m:.3g} (p0={p:g})" for p, m in zip(pz, mag)),
                 "yes" if dec else "**no**",
                 "|\u03b6_c| non-increasing in p0, and the interval at the largest p0 lies "
                 "entirely above (nearer 0 than) the one at the smallest"))
    if len(g["times"]) >= 2:
        prev = last - 1
        moved = []
        for i in range(len(g["p0"])):
            if np.isfinite(zc[i]) and np.isfinite(g["zeta_c"][prev][i]):
                moved.append(bool(g["zeta_c_lo"][prev][i] - 1e-12 <= zc[i]
                                  <= g["zeta_c_hi"][prev][i] + 1e-12))
            elif np.isfinite(zc[i]) != np.isfinite(g["zeta_c"][prev][i]):
                moved.append(False)
        rows.append(("(the onset no longer moves)", MEASURE, at,
                     f"\u03b6_c at t = {g['times'][prev]:g} -> {g['t']:g}: "
                     + ", ".join(f"p0={p:g}: {_fmt(a, 3)} -> {_fmt(b, 3)}"
                                 for p, a, b in zip(g["p0"], g["zeta_c"][prev], zc)),
                     "yes" if moved and all(moved) else "**no**",
                     "at every p0, \u03b6_c at the end lies inside the interval measured at the "
                     "previous reporting time"))
    return rows


def _times(xs) -> str:
    return ", ".join(f"{x:.0f}" for x in xs)


def dynamics_claims(path) -> list:
    """The dynamics rows, over the runs of each set that reached their end time: a run stopped
    on a crossing ends early, so its last record is of another time (and its last-decade MSD
    slope of another decade); it is left out and counted in the 'measured at' column."""
    every = by_label(read_runs(path))
    groups = {lab: A.reached(runs) for lab, runs in every.items()}
    labels = list(every)
    if not all(groups.values()):  # a set none of whose runs reached the end says nothing
        return [(f"{lab}: dynamics to the end time", REPRO, where(every[lab], per="a set"),
                 f"every run stopped on a crossing (t = {_times(A.stop_times(every[lab]))})",
                 "n/a",
                 "at least one run reaching the end time") for lab in labels if not groups[lab]]
    rows = []

    def notes_on(labs) -> str:
        parts = []
        for lab in labs:
            stops = A.stop_times(every[lab])
            if stops:
                parts.append(f"{lab}: {len(stops)} of {len(every[lab])} stopped on a crossing "
                             f"at t = {_times(stops)}")
        return "" if not parts else " (left out: " + "; ".join(parts) + ")"

    def final(lab, key):
        return np.array([float(r.records[key][-1]) for r in groups[lab]])

    lab = labels[0]
    runs = groups[lab]
    at = where(runs, per="a set") + notes_on([lab])
    t = runs[0].records["time"]
    end = float(t[-1])  # a record time: 1e4 may read 10000.0000002
    marks = [x for x in (100.0, 1000.0, 1e4) if x <= end * (1 + 1e-9)]
    marks += [end] if end > 1e4 * (1 + 1e-6) else []
    n1 = {m: np.mean([A.value_at(r, "n_plus1", m) for r in runs]) for m in marks}
    nv = int(np.sum([np.sum(r.records["n_vortex"][r.records["time"] >= VORTEX_FROM_T])
                     for r in runs]))
    na = int(np.sum([np.sum(r.records["n_aster"][r.records["time"] >= VORTEX_FROM_T])
                     for r in runs]))
    s_end, s_half, _ = A.mean_interval(final(lab, "S"))
    rows.append((f"{_name(lab, runs)}: nematic order with long-lived +1 vortex defects", REPRO,
                 at, f"S at t = {t[-1]:g}: {_pm(s_end, s_half)}; mean number of +1 defects "
                 + ", ".join(f"{_fmt(v, 2)} at t = {m:g}" for m, v in n1.items())
                 + f"; vortices among +1 (records t >= {VORTEX_FROM_T:g}): {nv} of {nv + na}",
                 "yes" if (s_end > 0.5 and nv > na and n1[marks[min(1, len(marks) - 1)]] > 0)
                 else "**no**",
                 f"S > 0.5 at the end, vortices outnumber asters (t >= {VORTEX_FROM_T:g}), +1 "
                 "defects still present at t = 1000 (or the second mark)"))
    if len(labels) < 3:
        return rows
    a, b, c = labels[:3]
    arrest = {lab: A.arrest_test(groups[lab]) for lab in (a, b, c)}
    msd = {lab: A.mean_interval(final(lab, "msd")) for lab in (a, b, c)}
    n1e = {lab: A.mean_interval(final(lab, "n_plus1")) for lab in (a, b, c)}

    def slope_text(lab):
        x = arrest[lab]
        return (f"{lab}: {_pm(x['mean'], x['half'], 2)} (t = {x['t_lo']:g}..{x['t_hi']:g}, "
                f"{x['n']} runs)")

    def arrested(lab):
        x = arrest[lab]
        return bool(np.isfinite(x["half"]) and x["mean"] + x["half"] < ARREST_SLOPE)

    t_end = min(float(r.records["time"][-1]) for lab in (a, b, c) for r in groups[lab])
    s0 = groups[a][0].scene
    at3 = (f"{s0['nx']}x{s0['ny']}, runs that reached the end: "
           + ", ".join(f"{lab} {len(groups[lab])} of {len(every[lab])}" for lab in (a, b, c))
           + f"; t = {t_end:g}" + notes_on((a, b, c)))
    rows.append((f"{_name(b, groups[b])}: cells barely move and defects persist", REPRO, at3,
                 f"MSD log-log slope over the last decade {slope_text(b)}; MSD at the end "
                 f"{_pm(*msd[b][:2])} (A: {_pm(*msd[a][:2])}, C: {_pm(*msd[c][:2])}); +1 defects "
                 f"{_pm(*n1e[b][:2], 2)} a run",
                 "yes" if arrested(b) and n1e[b][0] >= 1 else "**no**",
                 f"upper end of the 95 % interval of {b}'s last-decade MSD slope < "
                 f"{ARREST_SLOPE:g}, and >= 1 +1 defect a run at the end"))
    ordered = {}
    for lab in (a, c):
        od = final(lab, "order_director")
        n1 = final(lab, "n_plus1")
        ordered[lab] = (int(np.count_nonzero((od > GLOBAL_ORDER) & (n1 <= 1))), len(od))
    od_m = {lab: A.mean_interval(final(lab, "order_director")) for lab in (a, c)}
    rows.append((f"{_name(a, groups[a])} and {_name(c, groups[c])} move a lot and eventually "
                 "reach global order with few or no defects in most runs", REPRO, at3,
                 "runs globally ordered at the end: "
                 + ", ".join(f"{lab}: {k} of {n}" for lab, (k, n) in ordered.items())
                 + f"; |<e^2i\u03c8>| {_pm(*od_m[a][:2], 2)} / {_pm(*od_m[c][:2], 2)}; +1 defects "
                 f"{_pm(*n1e[a][:2], 2)} / {_pm(*n1e[c][:2], 2)}; MSD {_pm(*msd[a][:2])} / "
                 f"{_pm(*msd[c][:2])}",
                 "yes" if all(2 * k > n for k, n in ordered.values())
                 and min(msd[a][0], msd[c][0]) > 1.0 else "**no**",
                 f"more than half the runs of {a} and of {c} end with |<e^2i\u03c8>| > "
                 f"{GLOBAL_ORDER:g} and <= 1 +1 defect, and their mean MSD > 1 (a cell area)"))
    rows.append(("... and their motion is then for the most part arrested", REPRO, at3,
                 "MSD log-log slope over the last decade " + "; ".join(slope_text(x)
                                                                       for x in (a, c)),
                 "yes" if arrested(a) and arrested(c) else "**no**",
                 f"upper end of the 95 % interval of the last-decade MSD slope < {ARREST_SLOPE:g}"
                 f" for {a} and {c}"))
    qmins = {}
    for lab in labels:
        tq, mq, _, _ = A.mean_series(groups[lab], "mean_q")
        qmins[lab] = (float(np.nanmin(mq[tq >= 100])) if np.any(tq >= 100) else np.nan,
                      float(mq[-1]))
    rows.append(("<q> stays well above 3.81 in all the nematic cases, even after motion stops",
                 REPRO, at3,
                 "; ".join(f"{lab}: min over t >= 100 {_fmt(v[0], 4)}, final {_fmt(v[1], 4)}"
                           for lab, v in qmins.items()),
                 "yes" if all(v[0] > 3.81 for v in qmins.values()) else "**no**",
                 "mean <q> over runs > 3.81 at every record t >= 100, every set"))
    return rows


def alignment_claim(path) -> list:
    groups = by_label(read_runs(path))
    lab = next(iter(groups))
    runs = [r for r in groups[lab] if r.snapshot_steps]
    if not runs:
        return []
    snaps = [r.snapshot(r.snapshot_steps[0]) for r in runs]
    vals = [tension_alignment(s) for s in snaps]
    al = np.nanmean([v["aligned"] for v in vals])
    pe = np.nanmean([v["perpendicular"] for v in vals])
    co = np.nanmean([v["corr"] for v in vals])
    return [("\u03b6 < 0 favours high tension on junctions aligned with the director", SANITY,
             where(runs, float(snaps[0]["time"])),
             f"set {_name(lab, runs)}: mean \u03b3 = {_fmt(al)} on aligned junctions "
             f"(cos 2\u03b8 > 0.5) vs {_fmt(pe)} on perpendicular ones (cos 2\u03b8 < -0.5); "
             f"corr(\u03b3, cos 2\u03b8) = {_fmt(co)}",
             "yes" if al > pe else "**no**",
             "mean \u03b3 aligned > mean \u03b3 perpendicular (holds by construction: \u03b3 "
             "relaxes to \u03b30 = -\u03b6 cos 2\u03b8 averaged over the two cells)")]


def measure_claims(files: dict) -> list:
    """[(claim, kind, measured at, measured text, verdict, criterion)] for every claim the
    files ({part: path}) can test."""
    files = {k: v for k, v in files.items() if file_meta(v)["n_runs"] > 0}
    rows = []
    if files.get("snapshots") or files.get("dynamics"):
        rows += alignment_claim(files.get("snapshots") or files["dynamics"])
    if files.get("zetac"):
        rows += zetac_claims(files["zetac"])
    if files.get("dynamics"):
        rows += dynamics_claims(files["dynamics"])
    if files.get("profiles"):
        rows += profile_claims(files["profiles"])
    return rows


def claims_markdown(rows) -> str:
    out = ["| claim (paper) | kind | measured at (size, runs, time) | measured here | agrees? "
           "| criterion |", "| --- | --- | --- | --- | --- | --- |"]
    for row in rows:
        cells = [str(c).replace("|", "\\|") for c in row]  # |zeta_c|, |<e^2ipsi>|
        out.append("| " + " | ".join(cells) + " |")
    return "\n".join(out) + "\n"


def write_claims(files: dict, out) -> Path:
    out = Path(out)
    rows = measure_claims(files)
    cost = "; ".join(f"`{Path(v).name}` {file_meta(v)['cpu_s'] / 3600:.3g} core-hours"
                     for v in files.values())
    text = ("# The paper's claims, measured\n\nFrom: " + cost + ". Kinds: *reproduction* (the "
            "runs test the claim), *sanity check* (holds by construction), *measurement check* "
            "(of the measurement itself). Set C's p0 = 3.5 is a guess (the paper does not "
            "give it); `setc.h5` scans it.\n\n" + claims_markdown(rows))
    out.write_text(text)
    return out
