"""The paper's qualitative claims (MODEL.md, "What the paper reports"), measured on stored runs.

Each claim is checked by a criterion fixed here, in code, before any data is looked at; the
criterion is printed beside the numbers so a reader can judge it. Nothing here changes a
threshold to make a claim pass.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from . import analysis as A
from .store import by_label, file_meta, read_runs


def _fmt(x, nd=3):
    if x is None or (isinstance(x, float) and not np.isfinite(x)):
        return "n/a"
    return f"{x:.{nd}g}"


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
    with np.errstate(invalid="ignore"), A._quiet():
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
    meta = file_meta(path)
    runs = [r for r in by_label(read_runs(path))[meta.get("profile_label")] if r.profile_steps]
    pooled = A.pool_profiles(runs)
    s = runs[0].scene
    per = []
    for step, p in sorted(pooled.items()):
        per.append((p, _profile_numbers(p, A.tissue_means(runs, step))))
    head = (f"{s['nx']}x{s['ny']}, p0={s['p0']:g}, \u03b6={s['zeta']:g}, "
            + "; ".join(f"t = {p['time']:g}: {p['n_defects']} defects in {p['n_runs']} runs"
                        for p, _ in per))

    def row(claim, text, test, criterion):
        measured = "; ".join(f"t = {p['time']:g}: {text(n)}" for p, n in per)
        verdict = [bool(test(n)) for _, n in per]
        return (claim, measured, verdict if len(verdict) > 1 else verdict[0], criterion,
                [p["time"] for p, _ in per])

    rows = [
        row(f"Cells near a +1 core are smaller ({head})",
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
    return [r[:4] for r in _label_verdicts(rows)]


def _label_verdicts(rows):
    out = []
    for claim, measured, verdict, criterion, times in rows:
        if isinstance(verdict, list):
            verdict = "; ".join(f"t = {t:g}: {'yes' if v else '**no**'}"
                                for t, v in zip(times, verdict))
        out.append((claim, measured, verdict, criterion, times))
    return out


def measure_claims(files: dict) -> list:
    """[(claim, measured text, verdict, criterion)] for every claim the files can test."""
    rows = []
    dyn = files.get("dynamics")
    groups = by_label(read_runs(dyn)) if dyn else {}
    labels = list(groups)
    sets = {lab: groups[lab][0].scene for lab in labels}

    def final(lab, key):
        return float(np.nanmean([r.records[key][-1] for r in groups[lab]]))

    def name(lab):
        s = sets[lab]
        return f"{lab} (p0={s['p0']:g}, \u03b6={s['zeta']:g})"

    # 1. tension along the director
    if labels and groups[labels[0]][0].snapshot_steps:
        vals = [tension_alignment(r.snapshot(r.snapshot_steps[0])) for r in groups[labels[0]]]
        al = np.nanmean([v["aligned"] for v in vals])
        pe = np.nanmean([v["perpendicular"] for v in vals])
        co = np.nanmean([v["corr"] for v in vals])
        t0 = groups[labels[0]][0].snapshot(groups[labels[0]][0].snapshot_steps[0])["time"]
        rows.append(("\u03b6 < 0 favours high tension on junctions aligned with the director",
                     f"set {name(labels[0])}, t = {t0:g}: mean \u03b3 = {_fmt(al)} on aligned "
                     f"junctions (cos 2\u03b8 > 0.5) vs {_fmt(pe)} on perpendicular ones "
                     f"(cos 2\u03b8 < -0.5); corr(\u03b3, cos 2\u03b8) = {_fmt(co)}",
                     al > pe, "mean \u03b3 aligned > mean \u03b3 perpendicular"))

    # 2. the threshold zeta_c
    if files.get("phase"):
        g = A.phase_grid(files["phase"])
        zc = g["zeta_c"]
        above = []
        pairs = []  # (p0, S and kappa just above zeta_c, just below)
        for i in range(len(g["p0"])):
            if not np.isfinite(zc[i]):
                continue
            sel_above = g["zeta"] > zc[i]
            above.append(np.nanmax(g["non_hex"][i][sel_above]))
            j = int(np.flatnonzero(sel_above)[-1])  # zeta sorted from the largest down
            pairs.append((g["p0"][i], g["S"][i][j], g["S"][i][j + 1], g["mean_kappa"][i][j],
                          g["mean_kappa"][i][j + 1]))
        text = ", ".join(f"p0={p:g}: {_fmt(z, 3) if np.isfinite(z) else 'none in range'}"
                         for p, z in zip(g["p0"], zc))
        finite = np.isfinite(zc)
        rows.append(("Above a threshold \u03b6_c < 0 cells stay six-sided",
                     f"\u03b6_c (T1 onset by t = {g['t']:g}): {text}; largest non-hexagonal "
                     f"fraction above \u03b6_c: {_fmt(max(above) if above else np.nan)}",
                     bool(finite.any() and np.all(zc[finite] < 0) and max(above) == 0),
                     "\u03b6_c < 0 where found, and no non-hexagonal cell above it"))
        rows.append(("Below \u03b6_c local nematic order develops",
                     "S (mean \u03ba) at the grid \u03b6 just above -> just below \u03b6_c: "
                     + ", ".join(f"p0={p:g}: {_fmt(a, 2)} ({_fmt(ka, 2)}) -> {_fmt(b, 2)} "
                                 f"({_fmt(kb, 2)})" for p, a, b, ka, kb in pairs),
                     bool(pairs) and all(b > a for _, a, b, _, _ in pairs),
                     "S just below \u03b6_c > S just above, at every p0"))
        pz = g["p0"][finite]
        mag = -zc[finite]
        dec = bool(len(mag) >= 2 and np.all(np.diff(mag) <= 1e-12) and mag[0] > mag[-1])
        rows.append(("|\u03b6_c| decreases as p0 grows",
                     "|\u03b6_c| = " + ", ".join(f"{m:.3g} (p0={p:g})" for p, m in zip(pz, mag)),
                     dec, "|\u03b6_c| non-increasing in p0 and smaller at the largest p0 "
                          "than at the smallest (p0 with \u03b6_c in range)"))

    # 3. p0 = 3.2, zeta = -0.18: defects and their surroundings
    if labels:
        lab = labels[0]
        runs = groups[lab]
        t = runs[0].records["time"]
        marks = [x for x in (100.0, 1000.0, 1e4, t[-1]) if x <= t[-1]]
        n1 = {m: np.mean([A.value_at(r, "n_plus1", m) for r in runs]) for m in marks}
        nv = np.sum([np.sum(r.records["n_vortex"][t >= 10]) for r in runs])
        na = np.sum([np.sum(r.records["n_aster"][t >= 10]) for r in runs])
        s_end = final(lab, "S")
        rows.append((f"{name(lab)}: nematic order with long-lived +1 vortex defects",
                     f"S at t = {t[-1]:g}: {_fmt(s_end)}; mean number of +1 defects "
                     + ", ".join(f"{_fmt(v, 2)} at t = {m:g}" for m, v in n1.items())
                     + f"; vortices among +1 (records t >= 10): {nv} of {nv + na}",
                     bool(s_end > 0.5 and nv > na and n1[marks[min(1, len(marks) - 1)]] > 0),
                     "S > 0.5 at the end, vortices outnumber asters, +1 defects still present "
                     "at t = 1000 (or the second mark)"))

    prof_path = files.get("profiles") or (dyn if dyn and file_meta(dyn).get("profile_label")
                                          else None)
    if prof_path:
        rows += profile_claims(prof_path)

    # 4-6. the three sets of Fig. 2
    if len(labels) >= 3:
        a, b, cc = labels[:3]
        msd = {lab: final(lab, "msd") for lab in labels}
        n1 = {lab: final(lab, "n_plus1") for lab in labels}
        S = {lab: final(lab, "S") for lab in labels}
        t_end = groups[a][0].records["time"][-1]
        rows.append((f"{name(b)}: cells barely move and defects persist",
                     f"at t = {t_end:g}: MSD {_fmt(msd[b])} (vs {_fmt(msd[a])} for {a}, "
                     f"{_fmt(msd[cc])} for {cc}); +1 defects {_fmt(n1[b], 2)}",
                     bool(msd[b] < 0.1 * min(msd[a], msd[cc]) and n1[b] >= 1),
                     f"MSD of {b} < 1/10 of {a}'s and {cc}'s, and >= 1 +1 defect a run at "
                     "the end"))
        rows.append((f"{name(a)} and {name(cc)} move a lot and reach global order with few or "
                     "no defects",
                     f"at t = {t_end:g}: S {_fmt(S[a])} / {_fmt(S[cc])} (vs {_fmt(S[b])} for "
                     f"{b}); +1 defects {_fmt(n1[a], 2)} / {_fmt(n1[cc], 2)}; MSD "
                     f"{_fmt(msd[a])} / {_fmt(msd[cc])}",
                     bool(min(S[a], S[cc]) > S[b] and max(n1[a], n1[cc]) <= 1
                          and min(msd[a], msd[cc]) > 1.0),
                     f"S of {a} and {cc} above {b}'s, <= 1 +1 defect a run, MSD > 1 "
                     "(a cell area)"))
    if labels:
        qmins = {}
        for lab in labels:
            t, (mq, _) = A.mean_series(groups[lab], "mean_q")
            qmins[lab] = (float(np.nanmin(mq[t >= 100])) if np.any(t >= 100) else np.nan,
                          float(mq[-1]))
        rows.append(("<q> stays well above 3.81 in all the nematic cases, even after motion "
                     "stops",
                     "; ".join(f"{lab}: min over t >= 100 {_fmt(v[0], 4)}, final {_fmt(v[1], 4)}"
                               for lab, v in qmins.items()),
                     all(v[0] > 3.81 for v in qmins.values()),
                     "mean <q> over runs > 3.81 at every record t >= 100, every set"))
    return rows


def claims_markdown(rows) -> str:
    out = ["| claim (paper) | measured here | agrees? | criterion |",
           "| --- | --- | --- | --- |"]
    for claim, measured, ok, crit in rows:
        verdict = ok if isinstance(ok, str) else ("yes" if ok else "**no**")
        out.append(f"| {claim} | {measured} | {verdict} | {crit} |")
    return "\n".join(out) + "\n"


def write_claims(files: dict, out) -> Path:
    out = Path(out)
    rows = measure_claims(files)
    text = ("# The paper's claims, measured\n\nFrom: "
            + ", ".join(f"`{Path(v).name}`" for v in files.values()) + "\n\n"
            + claims_markdown(rows))
    out.write_text(text)
    return out
