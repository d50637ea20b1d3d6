"""The paper's figures, drawn from the stored HDF5 data only (nothing is re-simulated).

``fig1b``  snapshots of one run of the first parameter set (``snapshots.h5``): directors, +1
           defect cores.
``fig1c``  e_VM + sum gamma l (and e_VM) against time.
``fig2``   S, MSD, <q>, +1 defects, the global orders, the T1 rate, the fraction of T1s undone
           and the MSD's local log-log slope against time, per parameter set, mean over its runs
           with a 95 % interval (``dynamics.h5``); the arrest test in the last panel's legend.
``fig3``   zoom on one +1 defect of the run and time of Fig. 1b: junctions by tension, cells by
           area, by q, five-sided cells.
``fig4``   profiles around +1 defects (``profiles.h5``): C_phi,gamma (first bin masked), area,
           q, f_5,6,7, and the number of defects in each bin; bands: jackknife standard errors
           over the defects.
``fig5b``  mean elongation kappa against r.
``phase``  heat maps over p0 x zeta (``zetac.h5``) with zeta_c(p0) and its interval, and
           zeta_c(p0) at several times (does the onset still move?).
``setc``   the set-C scan (``setc.h5``): S, MSD, +1 defects and global order for p0 = 3.4 ... 3.8
           at zeta = -0.1.

Every figure carries a footer with what it was measured on, its measured cost in core-hours
(the CPU seconds stored with its runs) and the command that reruns it; ``make_all`` also writes
them to ``captions.md``.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..scene import Scene
from . import analysis as A
from .draw import draw_snapshot
from .spec import SET_NOTES
from .store import by_label, file_meta, read_runs

COLOURS = ("black", "tab:blue", "tab:red", "tab:green", "tab:purple", "tab:orange")


def _figure(w, h):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(w, h))
    FigureCanvasAgg(fig)
    return fig


def _save(fig, path, dpi=100):
    """Write the figure; a PNG is reduced to a 256-colour palette (a third of the bytes)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    if path.suffix.lower() == ".png":
        from PIL import Image

        with Image.open(path) as img:
            small = img.convert("RGB").quantize(colors=256)
        small.save(path, optimize=True)
    return path


def provenance(path) -> dict:
    """What a figure from ``path`` rests on: part, preset, size, runs, end time, core-hours,
    and the command that reruns it."""
    meta = file_meta(path)
    part = meta.get("part") or meta.get("kind")
    preset = meta.get("preset") or "quick"
    folder = Path(path).parent
    out = "" if folder == Path(f"runs/reproduce-{preset}") else f" --out {folder}"
    lo, hi = meta["t_end_stored"]
    return dict(part=part, preset=preset, size=meta.get("size"), n_runs=meta["n_runs"],
                n_stopped=meta.get("n_stopped", 0), crossings=meta.get("crossings", {}),
                t_end=f"{lo:g}" if lo == hi else f"{lo:g}..{hi:g}",
                core_hours=meta["cpu_s"] / 3600.0,
                command=f"vertex-env reproduce --{preset} --only {part}{out}")


def caption_line(path) -> str:
    p = provenance(path)
    runs = f"{p['n_runs']} run{'s' if p['n_runs'] != 1 else ''}"
    notes = []
    if p["n_stopped"]:
        notes.append(f"{p['n_stopped']} stopped early on a crossing")
    default = Scene().crossings
    for policy, n in sorted(p.get("crossings", {}).items()):
        if policy != default:  # runs of an older spec, or of a scene set by hand
            notes.append(f"{n} under crossings='{policy}', not the default '{default}'")
    if notes:
        runs += f" ({'; '.join(notes)})"
    return (f"{p['size']}x{p['size']}, {runs} to t = {p['t_end']}; measured cost "
            f"{p['core_hours']:.3g} core-hours; rerun: {p['command']}")


def _footer(fig, path):
    fig.text(0.005, 0.005, caption_line(path), fontsize=6.5, color="0.35", ha="left",
             va="bottom")


def _set_label(runs):
    s = runs[0].scene
    note = SET_NOTES.get(runs[0].label)
    return (f"p0={s['p0']:g}, \u03b6={s['zeta']:g}" + (f" [{note}]" if note else "")
            + f" ({len(runs)} runs)")


def _band(ax, t, mean, half, colour, label=None, ls="-"):
    keep = (t > 0) & np.isfinite(mean)
    ax.plot(t[keep], mean[keep], ls, color=colour, lw=1.5, label=label)
    ok = keep & np.isfinite(half)
    if ok.any():
        ax.fill_between(t[ok], (mean - half)[ok], (mean + half)[ok], color=colour, alpha=0.2,
                        lw=0)


# --------------------------------------------------------------------------- Fig. 1
def _first_run(path, label=None):
    groups = by_label(read_runs(path))
    label = label or next(iter(groups))
    return groups[label][0]


def fig1b(path, out, label=None):
    """Snapshots (every stored time) of the first run of a set: directors in red, +1 defect
    cores in blue."""
    run = _first_run(path, label)
    steps = run.snapshot_steps
    fig = _figure(4.6 * len(steps), 5.0)
    for k, step in enumerate(steps):
        snap = run.snapshot(step)
        ax = fig.add_subplot(1, len(steps), k + 1)
        n1 = int(np.count_nonzero(snap["defects"]["charge"] == 1.0))
        draw_snapshot(ax, snap, title=f"t = {snap['time']:g}: {n1} +1 defects")
    s = run.scene
    fig.suptitle(f"Fig. 1b: {s['nx']}x{s['ny']}, p0 = {s['p0']:g}, \u03b6 = {s['zeta']:g}, "
                 f"run {run.name} (directors red, length ~ elongation; +1 cores blue)",
                 fontsize=10)
    fig.subplots_adjust(left=0.06, right=0.98, bottom=0.1, top=0.87, wspace=0.2)
    _footer(fig, path)
    return _save(fig, out)


def fig1c(path, out, label=None):
    """e_VM + sum gamma l against time for the runs of one parameter set (mean thick)."""
    groups = by_label(read_runs(path))
    label = label or next(iter(groups))
    runs = groups[label]
    fig = _figure(5.5, 4.0)
    ax = fig.add_subplot(1, 1, 1)
    for r in runs:
        t = r.records["time"]
        ax.plot(t[1:], r.records["e_total"][1:], color="0.7", lw=0.7)
    t, tot, half, _ = A.mean_series(runs, "e_total")
    _, vm, vhalf, _ = A.mean_series(runs, "e_vm")
    _band(ax, t, tot, half, "black", "e_VM + \u03a3\u03b3l (mean)")
    _band(ax, t, vm, vhalf, "tab:blue", "e_VM (mean)", ls="--")
    ax.set_xscale("log")
    ax.set_xlabel("time t (\u03b7/K_A A0)")
    ax.set_ylabel("energy (K_A A0\u00b2)")
    ax.legend(frameon=False, fontsize=8)
    ax.set_title(f"Fig. 1c: {_set_label(runs)}; grey: single runs", fontsize=9)
    ax.grid(alpha=0.3)
    fig.subplots_adjust(left=0.14, right=0.97, bottom=0.16, top=0.9)
    _footer(fig, path)
    return _save(fig, out)


# --------------------------------------------------------------------------- Fig. 2
def _local_slope(t, m):
    """d log MSD / d log t between consecutive records (at their geometric mean time)."""
    ok = (t > 0) & (m > 0) & np.isfinite(m)
    t, m = t[ok], m[ok]
    if len(t) < 2:
        return np.zeros(0), np.zeros(0)
    return np.sqrt(t[1:] * t[:-1]), np.diff(np.log(m)) / np.diff(np.log(t))


def fig2(path, out, labels=None):
    """The Fig. 2 observables and their additions against time, mean over each set's runs."""
    groups = by_label(read_runs(path))
    missing = [lab for lab in (labels or ()) if lab not in groups]
    if missing:
        raise ValueError(f"{path}: no runs of the parameter sets {missing}; it holds "
                         f"{list(groups)}")
    labels = labels or list(groups)
    fig = _figure(15.0, 7.4)
    axes = fig.subplots(2, 4).ravel()
    cells = groups[labels[0]][0].scene["nx"] * groups[labels[0]][0].scene["ny"]
    for k, label in enumerate(labels):
        runs = groups[label]
        colour = COLOURS[k % len(COLOURS)]
        name = f"{label}: {_set_label(runs)}"
        for ax, key in zip(axes[:4], ("S", "msd", "mean_q", "n_plus1")):
            t, mean, half, _ = A.mean_series(runs, key)
            _band(ax, t, mean, half, colour, name if key == "S" else None)
        t, mean, half, _ = A.mean_series(runs, "order_kappa")
        _band(axes[4], t, mean, half, colour, f"{label}: |<\u03ba e^2i\u03c8>|")
        t, mean, half, _ = A.mean_series(runs, "order_director")
        _band(axes[4], t, mean, half, colour, f"{label}: |<e^2i\u03c8>|", ls="--")
        t, mean, half, _ = A.mean_series(runs, "t1_rate")
        _band(axes[5], t, mean / cells, half / cells, colour)
        t, mean, half, _ = A.mean_series(runs, "t1_undone_fraction")
        _band(axes[6], t, mean, half, colour)
        slopes, ended = [], A.reached(runs)  # the arrest test: runs that reached the end
        for r in ended:
            ts, sl = _local_slope(np.asarray(r.records["time"], float),
                                  np.asarray(r.records["msd"], float))
            slopes.append((ts, sl))
        if slopes and len(slopes[0][0]):
            common = min(len(s[0]) for s in slopes)
            ts = slopes[0][0][:common]
            mean_sl = np.nanmean([s[1][:common] for s in slopes], axis=0)
            arrest = A.arrest_test(ended)
            axes[7].plot(ts, mean_sl, color=colour, lw=1.3,
                         label=f"{label}: slope over t = {arrest['t_lo']:g}..{arrest['t_hi']:g}"
                               f": {arrest['mean']:.2f} \u00b1 {arrest['half']:.2f} "
                               f"({len(ended)} of {len(runs)} runs)")
    names = (("(a) nematic order S", "S"), ("(b) mean squared displacement", "MSD (A0)"),
             ("(c) mean shape index", "<q>"), ("(d) +1 defects", "number of +1 defects"),
             ("(e) global order (solid: \u03ba-weighted)", "|<\u03ba e^2i\u03c8>|, |<e^2i\u03c8>|"),
             ("(f) T1 rate", "T1s per cell per unit time"),
             ("(g) T1s undone within the window", "fraction of T1s undone"),
             ("(h) arrest test: local MSD slope", "d log MSD / d log t"))
    for ax, (title, ylabel) in zip(axes, names):
        ax.set_xscale("log")
        ax.set_xlabel("time t (\u03b7/K_A A0)")
        ax.set_ylabel(ylabel)
        ax.set_title(title, loc="left", fontsize=9)
        ax.grid(alpha=0.3)
    axes[1].set_yscale("log")
    axes[5].set_yscale("log")
    axes[2].axhline(3.81, color="0.4", ls=":", lw=1)
    axes[2].text(0.02, 0.04, "3.81", transform=axes[2].transAxes, fontsize=7, color="0.4")
    for y in (0.0, 1.0, 2.0):
        axes[7].axhline(y, color="0.6", lw=0.7, ls=":")
    axes[0].legend(frameon=False, fontsize=7, loc="lower right")
    axes[4].legend(frameon=False, fontsize=6, ncol=2, loc="upper left")
    axes[7].legend(frameon=False, fontsize=6, loc="upper right")
    s = groups[labels[0]][0].scene
    window = groups[labels[0]][0].attrs.get("undo_window", "?")
    fig.suptitle(f"Fig. 2: {s['nx']}x{s['ny']} cells, mean over runs (band: 95 % interval over "
                 f"runs; a run stopped on a crossing counts until its stop, and (h) is over the "
                 f"runs that reached the end); undo window {window} time units", fontsize=10)
    fig.subplots_adjust(left=0.05, right=0.99, bottom=0.1, top=0.92, wspace=0.3, hspace=0.38)
    _footer(fig, path)
    return _save(fig, out)


# --------------------------------------------------------------------------- Fig. 3
def fig3(path, out, label=None, half_width=4.0):
    """Zoom on the most vortex-like +1 defect of Fig. 1b's run at its earliest snapshot."""
    run = _first_run(path, label)
    pick = A.pick_defect(run)
    if pick is None:
        fig = _figure(5, 2)
        fig.text(0.5, 0.5, f"no +1 defect in the first snapshot of {run.name}", ha="center")
        return _save(fig, out)
    snap, d = pick
    zoom = (d["x"] - half_width, d["x"] + half_width, d["y"] - half_width, d["y"] + half_width)
    fig = _figure(15.0, 3.9)
    titles = ("(a) junction tension \u03b3", "(b) cell area", "(c) shape index q",
              "(d) five-sided cells (cyan)")
    kw = [dict(show_tensions=True), dict(color_by="area"), dict(color_by="q", cmap="magma"),
          dict(color_by="five")]
    for k in range(4):
        ax = fig.add_subplot(1, 4, k + 1)
        draw_snapshot(ax, snap, zoom=zoom, defects=None, director_color="black",
                      title=titles[k], **kw[k])
        ax.scatter([d["x"]], [d["y"]], s=90, c="red", zorder=5, edgecolors="none")
    fig.suptitle(f"Fig. 3: +1 defect ({'vortex' if d['kind'] == 1 else 'aster'}, alignment "
                 f"{d['alignment']:.2f}) of {run.name} (the run of Fig. 1b), t = "
                 f"{snap['time']:g} (core red, directors black)", fontsize=9)
    fig.subplots_adjust(left=0.04, right=0.97, bottom=0.15, top=0.84, wspace=0.45)
    _footer(fig, path)
    return _save(fig, out)


# --------------------------------------------------------------------------- Figs. 4, 5b
def _profile_runs(path, label=None):
    groups = by_label(read_runs(path))
    label = label or next(iter(groups))
    return [r for r in groups[label] if r.profile_steps]


def _profile_band(ax, r, y, err, colour, ls, label=None, mask=None):
    ok = np.isfinite(y) if mask is None else (np.isfinite(y) & mask)
    ax.plot(r[ok], y[ok], ls, color=colour, lw=1.4, label=label)
    e = ok & np.isfinite(err)
    if e.any():
        ax.fill_between(r[e], (y - err)[e], (y + err)[e], color=colour, alpha=0.2, lw=0)


def fig4(path, out, label=None):
    """C_phi,gamma(r), area(r), q(r), f_n(r) (n = 5, 6, 7), pooled over runs, per stored time,
    with jackknife bands over defects, and the number of defects in each bin."""
    runs = _profile_runs(path, label)
    pooled = A.pool_profiles(runs)
    fig = _figure(13.5, 7.4)
    axes = fig.subplots(2, 3).ravel()
    styles = ("-", "--", ":", "-.")
    for k, (step, p) in enumerate(sorted(pooled.items())):
        ls = styles[k % len(styles)]
        tag = f"t = {p['time']:g} ({p['n_defects']} defects)"
        r = p["r"]
        first_bin = r > p["dr"]  # the first bin holds a handful of junctions: noise
        _profile_band(axes[0], r, p["C_phi_gamma"], p["C_phi_gamma_err"], "black", ls, tag,
                      mask=first_bin)
        _profile_band(axes[1], r, p["area"], p["area_err"], "black", ls, tag)
        _profile_band(axes[2], r, p["q"], p["q_err"], "black", ls, tag)
        for n, colour in ((5, "tab:cyan"), (6, "0.5"), (7, "tab:red")):
            _profile_band(axes[3], r, p["f"][n], p["f_err"][n], colour, ls,
                          f"n = {n}" if k == 0 else None)
        axes[4].step(r, p["defects_in_bin"], where="mid", color="black", ls=ls, lw=1.2,
                     label=tag)
        axes[5].step(r, p["junction_counts"], where="mid", color="black", ls=ls, lw=1.2,
                     label=f"{tag}: (defect, junction) pairs")
        far = A.tissue_means(runs, step)
        axes[1].axhline(far["area"], color="0.6", lw=0.8, ls=ls)
        axes[2].axhline(far["mean_q"], color="0.6", lw=0.8, ls=ls)
    names = (("(a) C\u03c6,\u03b3(r) (first bin masked)", "C\u03c6,\u03b3"),
             ("(b) mean cell area", "area (A0)"), ("(c) mean shape index", "q"),
             ("(d) f_n(r)", "f_n (per A0 per defect)"),
             ("(e) defects with a cell in the bin", "defects"),
             ("(f) (defect, junction) pairs in the bin", "pairs"))
    for ax, (title, ylabel) in zip(axes, names):
        ax.set_xlabel("distance r from the +1 core (\u221aA0)")
        ax.set_ylabel(ylabel)
        ax.set_title(title, loc="left", fontsize=9)
        ax.grid(alpha=0.3)
    axes[5].set_yscale("log")
    axes[0].axhline(0, color="0.6", lw=0.8)
    for ax in (axes[0], axes[3], axes[4]):
        ax.legend(frameon=False, fontsize=7)
    axes[1].text(0.98, 0.04, "grey: tissue mean", transform=axes[1].transAxes, ha="right",
                 fontsize=7, color="0.4")
    s = runs[0].scene
    fig.suptitle(f"Fig. 4: {s['nx']}x{s['ny']}, p0 = {s['p0']:g}, \u03b6 = {s['zeta']:g}, "
                 f"{len(runs)} runs, bins \u0394r = {next(iter(pooled.values()))['dr']:g}; "
                 "bands: jackknife standard error over the defects", fontsize=10)
    fig.subplots_adjust(left=0.06, right=0.99, bottom=0.1, top=0.92, wspace=0.28, hspace=0.38)
    _footer(fig, path)
    return _save(fig, out)


def fig5b(path, out, label=None):
    """Mean elongation kappa against the distance from +1 defects, pooled over runs."""
    runs = _profile_runs(path, label)
    pooled = A.pool_profiles(runs)
    fig = _figure(5.5, 4.0)
    ax = fig.add_subplot(1, 1, 1)
    for k, (step, p) in enumerate(sorted(pooled.items())):
        _profile_band(ax, p["r"], p["kappa"], p["kappa_err"], "black", ("-", "--", ":")[k % 3],
                      f"t = {p['time']:g} ({p['n_defects']} defects)")
        ax.axhline(A.tissue_means(runs, step)["mean_kappa"], color="0.6", lw=0.8,
                   ls=("-", "--", ":")[k % 3])
    ax.set_xlabel("distance r from the +1 core (\u221aA0)")
    ax.set_ylabel("<\u03ba>")
    ax.grid(alpha=0.3)
    ax.legend(frameon=False, fontsize=8)
    s = runs[0].scene
    ax.set_title(f"Fig. 5b: {s['nx']}x{s['ny']}, p0 = {s['p0']:g}, \u03b6 = {s['zeta']:g}, "
                 f"{len(runs)} runs (grey: tissue mean)", fontsize=9)
    fig.subplots_adjust(left=0.15, right=0.97, bottom=0.17, top=0.9)
    _footer(fig, path)
    return _save(fig, out)


# --------------------------------------------------------------------------- phase diagram
def _edges(values):
    v = np.sort(np.asarray(values, float))
    if len(v) == 1:
        return np.array([v[0] - 0.05, v[0] + 0.05])
    mid = 0.5 * (v[1:] + v[:-1])
    return np.concatenate([[v[0] - (mid[0] - v[0])], mid, [v[-1] + (v[-1] - mid[-1])]])


def phase(path, out):
    """Heat maps over p0 x zeta at the common end time with zeta_c(p0) and its interval, and
    zeta_c(p0) at every reporting time."""
    g = A.zetac_scan(path)
    p0, zeta = g["p0"], g["zeta"]
    fig = _figure(21.0, 4.4)
    panels = (("non_hex", "fraction of non-hexagonal cells", "viridis", (0, None)),
              ("S", "nematic order S", "magma", (-1, 1)),
              ("mean_kappa", "mean elongation \u03ba", "magma", (0, None)),
              ("log_t1", "log10(1 + T1 count)", "cividis", (0, None)))
    grid = dict(g, log_t1=np.log10(1.0 + g["t1_count"]))
    edges_p, edges_z = _edges(p0), _edges(zeta)
    order = np.argsort(zeta)
    last = len(g["times"]) - 1
    zc, lo, hi = g["zeta_c"][last], g["zeta_c_lo"][last], g["zeta_c_hi"][last]
    okc = np.isfinite(zc)
    for k, (key, name, cmap, (vlo, vhi)) in enumerate(panels):
        ax = fig.add_subplot(1, 5, k + 1)
        values = grid[key][:, order].T  # rows zeta ascending, columns p0
        m = ax.pcolormesh(edges_p, edges_z, values, cmap=cmap, vmin=vlo, vmax=vhi)
        fig.colorbar(m, ax=ax, fraction=0.05, pad=0.03).set_label(name, fontsize=8)
        ax.errorbar(p0[okc], zc[okc], yerr=[zc[okc] - lo[okc], hi[okc] - zc[okc]], fmt="o-",
                    color="white", mec="black", ecolor="white", lw=1.5, ms=4, capsize=3,
                    label="\u03b6_c(p0): onset of T1s")
        ax.set_xlabel("target shape index p0")
        ax.set_ylabel("activity \u03b6")
        ax.set_title(f"{name} at t = {g['t']:g}", fontsize=9)
    fig.axes[0].legend(frameon=True, fontsize=7, loc="lower right")
    ax = fig.add_subplot(1, 5, 5)
    for a, t in enumerate(g["times"]):
        z = g["zeta_c"][a]
        ok = np.isfinite(z)
        colour = COLOURS[a % len(COLOURS)]
        ax.errorbar(p0[ok] + 0.01 * (a - last / 2), z[ok],
                    yerr=[z[ok] - g["zeta_c_lo"][a][ok], g["zeta_c_hi"][a][ok] - z[ok]],
                    fmt="o-", color=colour, ms=3, capsize=2, lw=1, label=f"t = {t:g}")
    ax.set_xlabel("target shape index p0")
    ax.set_ylabel("\u03b6_c")
    ax.set_title("\u03b6_c(p0) by time t (does the onset still move?)", fontsize=9)
    ax.legend(frameon=False, fontsize=7)
    ax.grid(alpha=0.3)
    s = read_runs(path)[0].scene
    fig.suptitle(f"Phase diagram: {s['nx']}x{s['ny']} cells, {len(g['seeds'])} runs a point "
                 "(means); \u03b6_c = mean over runs of the midpoint between the last \u03b6 "
                 "without and the first with a T1; bars: lowest to highest bracket end",
                 fontsize=9)
    fig.subplots_adjust(left=0.045, right=0.99, bottom=0.16, top=0.86, wspace=0.75)
    _footer(fig, path)
    return _save(fig, out)


# --------------------------------------------------------------------------- set C
def setc(path, out):
    """The set-C scan: S, MSD, +1 defects and |<kappa e^2ipsi>| for every p0 at zeta = -0.1."""
    groups = by_label(read_runs(path))
    fig = _figure(13.5, 3.9)
    axes = fig.subplots(1, 4)
    for k, (label, runs) in enumerate(groups.items()):
        colour = COLOURS[k % len(COLOURS)]
        s = runs[0].scene
        name = f"p0 = {s['p0']:g}" + (" (the README's C, a guess)" if abs(s["p0"] - 3.5) < 1e-9
                                      else "") + f", {len(runs)} runs"
        for ax, key in zip(axes, ("S", "msd", "n_plus1", "order_kappa")):
            t, mean, half, _ = A.mean_series(runs, key)
            _band(ax, t, mean, half, colour, name if key == "S" else None)
    names = (("(a) nematic order S", "S"), ("(b) MSD", "MSD (A0)"),
             ("(c) +1 defects", "number of +1 defects"),
             ("(d) global order", "|<\u03ba e^2i\u03c8>|"))
    for ax, (title, ylabel) in zip(axes, names):
        ax.set_xscale("log")
        ax.set_xlabel("time t (\u03b7/K_A A0)")
        ax.set_ylabel(ylabel)
        ax.set_title(title, loc="left", fontsize=9)
        ax.grid(alpha=0.3)
    axes[1].set_yscale("log")
    axes[0].legend(frameon=False, fontsize=7)
    s = next(iter(groups.values()))[0].scene
    fig.suptitle(f"Set-C scan: {s['nx']}x{s['ny']}, \u03b6 = {s['zeta']:g}; the paper does not "
                 "give set C's p0 (band: 95 % interval over runs)", fontsize=10)
    fig.subplots_adjust(left=0.05, right=0.99, bottom=0.17, top=0.88, wspace=0.3)
    _footer(fig, path)
    return _save(fig, out)


#: figure -> (part whose file it reads, drawing function, what it shows)
FIGURES = {
    "fig1b": ("snapshots", fig1b, "Fig. 1b, snapshots of one run of set A"),
    "fig1c": ("dynamics", fig1c, "Fig. 1c, e_VM + sum gamma l against time (set A)"),
    "fig2": ("dynamics", fig2, "Fig. 2 and its additions, the three sets"),
    "fig3": ("snapshots", fig3, "Fig. 3, zoom on a +1 defect of Fig. 1b's run"),
    "fig4": ("profiles", fig4, "Fig. 4, profiles around +1 defects"),
    "fig5b": ("profiles", fig5b, "Fig. 5b, elongation around +1 defects"),
    "phase": ("zetac", phase, "phase diagram and zeta_c(p0)"),
    "setc": ("setc", setc, "the set-C scan"),
}


def make_all(files: dict, out_dir, labels=None, parts=None) -> dict:
    """Every figure the stored files allow (``files``: {part: path}, any may be missing; Fig. 1c
    falls back on the snapshots file), or only those read from ``parts``; ``captions.md``
    beside them lists every figure present with its provenance and cost."""
    out_dir = Path(out_dir)
    made = {}
    sources = {}
    for name, (part, fn, what) in FIGURES.items():
        src = files.get(part)
        if src is None and name == "fig1c":
            src, part = files.get("snapshots"), "snapshots"
        if src is None or file_meta(src)["n_runs"] == 0:
            continue
        sources[name] = src
        if parts is not None and part not in parts:
            continue
        kwargs = {"labels": labels} if name == "fig2" and labels else {}
        made[name] = fn(src, out_dir / f"{name}.png", **kwargs)
    lines = ["# Figures", ""]
    for name, src in sources.items():
        if (out_dir / f"{name}.png").exists():
            lines.append(f"- `{name}.png`: {FIGURES[name][2]}, from `{Path(src).name}`: "
                         f"{caption_line(src)}")
    if len(lines) > 2:
        (out_dir / "captions.md").write_text("\n".join(lines) + "\n")
    return made
