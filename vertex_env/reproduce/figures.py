"""The paper's figures, drawn from the stored HDF5 data only (nothing is re-simulated).

``fig1b``  snapshots of one run of the first parameter set: directors, +1 defect cores.
``fig1c``  energy e_VM + sum gamma l (and e_VM) against time.
``fig2``   S, MSD, <q> and the number of +1 defects against time, per parameter set, averaged
           over its runs (mean, with the standard error shaded).
``fig3``   zoom on one +1 defect: junctions by tension, cells by area, by q, five-sided cells.
``fig4``   profiles around +1 defects: C_phi,gamma, area, q, f_5,6,7 against distance r.
``fig5b``  mean elongation kappa against r.
``phase``  heat maps of the fraction of non-hexagonal cells, S and the T1 count over p0 x zeta,
           with the estimated zeta_c(p0) line.

Each takes the HDF5 path(s) and an output path and returns the path written.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from . import analysis as A
from .draw import draw_snapshot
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


def _set_label(runs):
    s = runs[0].scene
    return f"p0={s['p0']:g}, \u03b6={s['zeta']:g} ({len(runs)} runs)"


# --------------------------------------------------------------------------- Fig. 1
def fig1b(path, out, label=None, run_index=0):
    """Snapshots (every stored time) of one run: directors in red, +1 defect cores in blue."""
    groups = by_label(read_runs(path))
    label = label or next(iter(groups))
    run = groups[label][run_index]
    steps = run.snapshot_steps
    fig = _figure(4.2 * len(steps), 4.6)
    for k, step in enumerate(steps):
        snap = run.snapshot(step)
        ax = fig.add_subplot(1, len(steps), k + 1)
        n1 = int(np.count_nonzero(snap["defects"]["charge"] == 1.0))
        draw_snapshot(ax, snap, title=f"t = {snap['time']:g}: {n1} +1 defects")
    s = run.scene
    fig.suptitle(f"Fig. 1b: {s['nx']}x{s['ny']}, p0 = {s['p0']:g}, \u03b6 = {s['zeta']:g}, "
                 f"seed {s['seed']} (directors red, +1 cores blue)", fontsize=10)
    fig.subplots_adjust(left=0.02, right=0.98, bottom=0.02, top=0.86, wspace=0.05)
    return _save(fig, out)


def fig1c(path, out, label=None):
    """e_VM + sum gamma l against time for the runs of one parameter set (mean thick)."""
    groups = by_label(read_runs(path))
    label = label or next(iter(groups))
    runs = groups[label]
    fig = _figure(5.5, 3.8)
    ax = fig.add_subplot(1, 1, 1)
    for r in runs:
        t = r.records["time"]
        ax.plot(t[1:], r.records["e_total"][1:], color="0.7", lw=0.7)
    t, tot = A.mean_series(runs, "e_total")
    _, vm = A.mean_series(runs, "e_vm")
    ax.plot(t[1:], tot[0][1:], "k-", lw=1.8, label="e_VM + \u03a3\u03b3l (mean)")
    ax.plot(t[1:], vm[0][1:], "--", color="tab:blue", lw=1.3, label="e_VM (mean)")
    ax.set_xscale("log")
    ax.set_xlabel("time t")
    ax.set_ylabel("energy")
    ax.legend(frameon=False, fontsize=8)
    ax.set_title(f"Fig. 1c: {_set_label(runs)}; grey: single runs", fontsize=9)
    ax.grid(alpha=0.3)
    fig.subplots_adjust(left=0.14, right=0.97, bottom=0.14, top=0.9)
    return _save(fig, out)


# --------------------------------------------------------------------------- Fig. 2
def fig2(path, out, labels=None):
    """S, MSD, <q>, number of +1 defects against time, averaged over each set's runs."""
    groups = by_label(read_runs(path))
    missing = [lab for lab in (labels or ()) if lab not in groups]
    if missing:
        raise ValueError(f"{path}: no runs of the parameter sets {missing}; it holds "
                         f"{list(groups)}")
    labels = labels or list(groups)
    fig = _figure(9.0, 6.4)
    axes = fig.subplots(2, 2).ravel()
    spec = (("S", "nematic order S", "(a)"), ("msd", "MSD", "(b)"),
            ("mean_q", "<q>", "(c)"), ("n_plus1", "number of +1 defects", "(d)"))
    for k, label in enumerate(labels):
        runs = groups[label]
        colour = COLOURS[k % len(COLOURS)]
        for ax, (key, name, tag) in zip(axes, spec):
            t, (mean, sem) = A.mean_series(runs, key)
            keep = t > 0
            ax.plot(t[keep], mean[keep], color=colour, lw=1.5,
                    label=f"{label}: {_set_label(runs)}")
            ax.fill_between(t[keep], (mean - sem)[keep], (mean + sem)[keep], color=colour,
                            alpha=0.2, lw=0)
    for ax, (key, name, tag) in zip(axes, spec):
        ax.set_xscale("log")
        ax.set_xlabel("time t")
        ax.set_ylabel(name)
        ax.set_title(tag, loc="left", fontsize=9)
        ax.grid(alpha=0.3)
    axes[1].set_yscale("log")
    axes[2].axhline(3.81, color="0.4", ls=":", lw=1)
    axes[2].text(0.02, 0.04, "3.81", transform=axes[2].transAxes, fontsize=7, color="0.4")
    axes[0].legend(frameon=False, fontsize=7, loc="upper left")
    s = groups[labels[0]][0].scene
    fig.suptitle(f"Fig. 2: {s['nx']}x{s['ny']} cells, mean over runs (band: standard error)",
                 fontsize=10)
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.08, top=0.92, wspace=0.25, hspace=0.32)
    return _save(fig, out)


# --------------------------------------------------------------------------- Fig. 3
def fig3(path, out, label=None, half_width=4.0):
    """Zoom on the most vortex-like +1 defect of the first-set snapshots at the earliest time."""
    groups = by_label(read_runs(path))
    label = label or next(iter(groups))
    pick = A.pick_defect(groups[label])
    if pick is None:
        fig = _figure(5, 2)
        fig.text(0.5, 0.5, "no +1 defect in the stored snapshots", ha="center")
        return _save(fig, out)
    run, snap, d = pick
    zoom = (d["x"] - half_width, d["x"] + half_width, d["y"] - half_width, d["y"] + half_width)
    fig = _figure(11.5, 3.1)
    titles = ("(a) junction tension \u03b3", "(b) cell area", "(c) shape index q",
              "(d) five-sided cells (cyan)")
    kw = [dict(show_tensions=True), dict(color_by="area"), dict(color_by="q", cmap="magma"),
          dict(color_by="five")]
    for k in range(4):
        ax = fig.add_subplot(1, 4, k + 1)
        draw_snapshot(ax, snap, zoom=zoom, defects=None, director_color="black",
                      title=titles[k], **kw[k])
        ax.scatter([d["x"]], [d["y"]], s=90, c="red", zorder=5, edgecolors="none")
    s = run.scene
    fig.suptitle(f"Fig. 3: +1 defect ({'vortex' if d['kind'] == 1 else 'aster'}, alignment "
                 f"{d['alignment']:.2f}) of {run.name}, t = {snap['time']:g} (core red, "
                 f"directors black)", fontsize=9)
    fig.subplots_adjust(left=0.01, right=0.96, bottom=0.02, top=0.82, wspace=0.3)
    return _save(fig, out)


# --------------------------------------------------------------------------- Figs. 4, 5b
def _profile_runs(path, label):
    groups = by_label(read_runs(path))
    if label is None:
        label = file_meta(path).get("profile_label") or next(iter(groups))
    return [r for r in groups[label] if r.profile_steps]


def fig4(path, out, label=None):
    """C_phi,gamma(r), area(r), q(r), f_n(r) (n = 5, 6, 7), pooled over runs, per stored time."""
    runs = _profile_runs(path, label)
    pooled = A.pool_profiles(runs)
    fig = _figure(9.0, 6.4)
    axes = fig.subplots(2, 2).ravel()
    styles = ("-", "--", ":", "-.")
    for k, (step, p) in enumerate(sorted(pooled.items())):
        ls = styles[k % len(styles)]
        tag = f"t = {p['time']:g} ({p['n_defects']} defects)"
        ok = p["cell_counts"] > 0
        axes[0].plot(p["r"], p["C_phi_gamma"], "k" + ls, lw=1.4, label=tag)
        axes[1].plot(p["r"][ok], p["area"][ok], "k" + ls, lw=1.4, label=tag)
        axes[2].plot(p["r"][ok], p["q"][ok], "k" + ls, lw=1.4, label=tag)
        for n, colour in ((5, "tab:cyan"), (6, "0.5"), (7, "tab:red")):
            axes[3].plot(p["r"], p["f"][n], ls, color=colour, lw=1.4,
                         label=f"n = {n}" if k == 0 else None)
        far = A.tissue_means(runs, step)
        axes[1].axhline(far["area"], color="0.6", lw=0.8, ls=ls)
        axes[2].axhline(far["mean_q"], color="0.6", lw=0.8, ls=ls)
    names = ("(a) C\u03c6,\u03b3(r)", "(b) mean cell area", "(c) mean shape index q",
             "(d) f_n(r)")
    for ax, name in zip(axes, names):
        ax.set_xlabel("distance r from the +1 core")
        ax.set_title(name, loc="left", fontsize=9)
        ax.grid(alpha=0.3)
    axes[0].axhline(0, color="0.6", lw=0.8)
    axes[0].legend(frameon=False, fontsize=7)
    axes[3].legend(frameon=False, fontsize=7)
    axes[1].text(0.98, 0.04, "grey: tissue mean", transform=axes[1].transAxes, ha="right",
                 fontsize=7, color="0.4")
    s = runs[0].scene
    fig.suptitle(f"Fig. 4: {s['nx']}x{s['ny']}, p0 = {s['p0']:g}, \u03b6 = {s['zeta']:g}, "
                 f"{len(runs)} runs, bins \u0394r = {runs[0].profile(runs[0].profile_steps[0])['dr']:g}",
                 fontsize=10)
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.08, top=0.92, wspace=0.25, hspace=0.35)
    return _save(fig, out)


def fig5b(path, out, label=None):
    """Mean elongation kappa against the distance from +1 defects, pooled over runs."""
    runs = _profile_runs(path, label)
    pooled = A.pool_profiles(runs)
    fig = _figure(5.0, 3.6)
    ax = fig.add_subplot(1, 1, 1)
    for k, (step, p) in enumerate(sorted(pooled.items())):
        ok = p["cell_counts"] > 0
        ax.plot(p["r"][ok], p["kappa"][ok], "k" + ("-", "--", ":")[k % 3], lw=1.4,
                label=f"t = {p['time']:g} ({p['n_defects']} defects)")
    ax.set_xlabel("distance r from the +1 core")
    ax.set_ylabel("<\u03ba>")
    ax.grid(alpha=0.3)
    ax.legend(frameon=False, fontsize=8)
    s = runs[0].scene
    ax.set_title(f"Fig. 5b: {s['nx']}x{s['ny']}, p0 = {s['p0']:g}, \u03b6 = {s['zeta']:g}, "
                 f"{len(runs)} runs", fontsize=9)
    fig.subplots_adjust(left=0.15, right=0.97, bottom=0.14, top=0.9)
    return _save(fig, out)


# --------------------------------------------------------------------------- phase diagram
def _edges(values):
    v = np.sort(np.asarray(values, float))
    if len(v) == 1:
        return np.array([v[0] - 0.05, v[0] + 0.05])
    mid = 0.5 * (v[1:] + v[:-1])
    return np.concatenate([[v[0] - (mid[0] - v[0])], mid, [v[-1] + (v[-1] - mid[-1])]])


def phase(path, out):
    """Heat maps over p0 x zeta at the measuring time, with the estimated zeta_c(p0)."""
    grid = A.phase_grid(path)
    p0, zeta = grid["p0"], grid["zeta"]
    fig = _figure(15.0, 3.9)
    panels = (("non_hex", "fraction of non-hexagonal cells", "viridis", (0, None)),
              ("S", "nematic order S", "magma", (0, 1)),
              ("mean_kappa", "mean elongation \u03ba", "magma", (0, None)),
              ("log_t1", "log10(1 + T1 count)", "cividis", (0, None)))
    grid = dict(grid, log_t1=np.log10(1.0 + grid["t1_count"]))
    edges_p, edges_z = _edges(p0), _edges(zeta)
    order = np.argsort(zeta)
    for k, (key, name, cmap, (lo, hi)) in enumerate(panels):
        ax = fig.add_subplot(1, 4, k + 1)
        values = grid[key][:, order].T  # rows zeta ascending, columns p0
        m = ax.pcolormesh(edges_p, edges_z, values, cmap=cmap, vmin=lo, vmax=hi)
        fig.colorbar(m, ax=ax, fraction=0.05, pad=0.03)
        zc = grid["zeta_c"]
        okc = np.isfinite(zc)
        ax.plot(p0[okc], zc[okc], "o-", color="white", mec="black", lw=1.8, ms=4,
                label="\u03b6_c(p0): onset of T1s")
        ax.set_xlabel("p0")
        ax.set_ylabel("\u03b6")
        ax.set_title(name, fontsize=9)
    fig.axes[0].legend(frameon=True, fontsize=7, loc="lower right")
    s = read_runs(path)[0].scene
    fig.suptitle(f"Phase diagram at t = {grid['t']:g}: {s['nx']}x{s['ny']} cells, "
                 f"{grid['seeds']} run(s) a point (means); \u03b6_c = midpoint between the "
                 f"last \u03b6 without and the first with a T1", fontsize=9)
    fig.subplots_adjust(left=0.04, right=0.97, bottom=0.13, top=0.87, wspace=0.6)
    return _save(fig, out)


def make_all(files: dict, out_dir, labels=None, progress=True) -> dict:
    """Every figure the stored files allow. ``files``: {"dynamics": path, "profiles": path,
    "phase": path} (any may be missing; profiles fall back on the dynamics file)."""
    out_dir = Path(out_dir)
    made = {}
    dyn = files.get("dynamics")
    jobs = []
    if dyn:
        jobs += [("fig1b", fig1b, dyn), ("fig1c", fig1c, dyn), ("fig2", fig2, dyn),
                 ("fig3", fig3, dyn)]
    prof = files.get("profiles") or (dyn if dyn and file_meta(dyn).get("profile_label")
                                     else None)
    if prof:
        jobs += [("fig4", fig4, prof), ("fig5b", fig5b, prof)]
    if files.get("phase"):
        jobs += [("phase", phase, files["phase"])]
    for name, fn, src in jobs:
        kwargs = {"labels": labels} if name == "fig2" and labels else {}
        made[name] = fn(src, out_dir / f"{name}.png", **kwargs)
    return made
