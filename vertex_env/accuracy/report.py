"""Tables (CSV and markdown) and figures of the accuracy-cost study."""
from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np

from .long import OBSERVABLE_LABELS, OBSERVABLES

MARKERS = {"euler": "o", "heun": "s", "rk4": "^", "adaptive": "D"}
COLOURS = {"euler": "tab:blue", "heun": "tab:orange", "rk4": "tab:green", "adaptive": "tab:red"}


# --------------------------------------------------------------------------- CSV
def _cell(v):
    if isinstance(v, float):
        return "" if math.isnan(v) else f"{v:.6g}"
    return str(v)


def write_csv(path, rows, columns):
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for r in rows:
        w.writerow([_cell(r.get(c, "")) for c in columns])
    path.write_text(buf.getvalue())
    return path


def read_csv(path):
    """Rows of a CSV written by ``write_csv``, numbers parsed back (empty cells are NaN)."""
    out = []
    with open(path, newline="") as f:
        for r in csv.DictReader(f):
            row = {}
            for k, v in r.items():
                if v in ("True", "False"):
                    row[k] = v == "True"
                    continue
                try:
                    row[k] = float(v) if v != "" else float("nan")
                    if k in ("steps", "seed", "members", "failed", "cells", "repeats", "points",
                             "seeds", "t1_count") and math.isfinite(row[k]):
                        row[k] = int(row[k])
                except ValueError:
                    row[k] = v
            out.append(row)
    return out


# --------------------------------------------------------------------------- markdown
def _g(v, digits=3):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return f"{v:.{digits}g}"


def _table(header, body, align=None):
    align = align or ["---"] * len(header)
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join(align) + "|"]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in body]
    return "\n".join(lines)


def _step_label(r):
    if r["scheme"] == "adaptive":
        return f"tol {_g(r['tolerance'], 2)} (dt<={_g(r['dt'])})"
    return f"{_g(r['dt'])}"


def short_table(rows):
    body = []
    for r in rows:
        body.append([r["window"], r["scheme"], _step_label(r), r["steps"],
                     _g(r["position_error"]), _g(r["tension_error"]), _g(r["cpu_s_per_t"]),
                     "" if r["status"] == "ok" else r["status"]])
    return _table(["window", "scheme", "dt", "steps", "max position error",
                   "max tension error", "CPU s / unit t", "note"], body,
                  ["---", "---", "---:", "---:", "---:", "---:", "---:", "---"])


def order_table(orders):
    body = [[o["window"], o["scheme"], int(o["nominal_order"]), _g(o["position_order"], 3),
             _g(o["tension_order"], 3), o["points"], o["fitted_against"]] for o in orders]
    return _table(["window", "scheme", "nominal order", "measured (positions)",
                   "measured (tensions)", "points fitted", "against"], body,
                  ["---", "---", "---:", "---:", "---:", "---:", "---"])


def window_table(metas):
    body = [[m["window"], m["description"], _g(m["duration"]), _g(m["reference_dt"]),
             _g(m["reference_self_error"], 2), _g(m["min_junction_length"], 3),
             _g(m["min_elongation"], 2),
             f"{int(m['director_jumps'])} ({int(m['cells_with_jumps'])} cells)"]
            for m in metas]
    return _table(["window", "start state", "length", "reference RK4 dt",
                   "reference self-error", "shortest junction", "least elongation",
                   "director jumps > 45 deg in 0.01"], body)


def long_table(summary):
    body = []
    for r in summary:
        cells = [("**" + r["setting"] + "** (reference)") if r["reference"] else r["setting"],
                 f"{r['members'] - r['failed']}/{r['members']}"]
        for o in OBSERVABLES:
            if not math.isfinite(r[f"{o}_mean"]):
                cells.append("-")
                continue
            text = f"{r[f'{o}_mean']:.4g} ± {_g(r[f'{o}_ci'], 2)}"
            if not r["reference"]:
                mark = "" if r[f"{o}_ok"] else " **!**"
                text += f" (Δ {r[f'{o}_diff']:+.2g} ± {_g(r[f'{o}_diff_ci'], 2)}{mark})"
            cells.append(text)
        cells += ["ref" if r["reference"] else ("yes" if r["consistent"] else "no"),
                  _g(r["cpu_s_per_t"]), _g(r["speedup_vs_reference"], 3)]
        body.append(cells)
    return _table(["setting", "ok runs"] + [OBSERVABLE_LABELS[o] for o in OBSERVABLES]
                  + ["within ensemble error", "CPU s / unit t", "speed-up vs reference"], body,
                  ["---", "---:"] + ["---:"] * len(OBSERVABLES) + ["---", "---:", "---:"])


def stability_table(limits):
    body = []
    for r in limits:
        body.append([r["scheme"] + ("" if not math.isfinite(r["tolerance"])
                                    else f" tol {_g(r['tolerance'], 2)}"),
                     _g(r["largest_stable_dt"], 3), _g(r["smallest_unstable_dt"], 3),
                     _g(r["mean_step_at_limit"], 3), _g(r["cpu_s_per_t_at_limit"], 3),
                     r["beyond"], r.get("failures", "")])
    return _table(["scheme", "largest stable dt", "smallest unstable dt", "mean step taken",
                   "CPU s / unit t there",
                   "beyond the limit (multiple of the limit: seeds failing, last good time)",
                   "how runs fail"],
                  body, ["---", "---:", "---:", "---:", "---:", "---", "---"])


# --------------------------------------------------------------------------- figures
def _figure(w, h):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(w, h))
    FigureCanvasAgg(fig)
    return fig


def pareto_front(points):
    """Indices of the points (cost, error) not beaten on both by another point, by cost."""
    idx = sorted(range(len(points)), key=lambda i: (points[i][0], points[i][1]))
    front, best = [], math.inf
    for i in idx:
        if points[i][1] < best:
            front.append(i)
            best = points[i][1]
    return front


def short_figures(rows, metas, out_dir):
    """pareto.png (error against cost) and convergence.png (error against step)."""
    out_dir = Path(out_dir)
    paths = []
    windows = [m["window"] for m in metas]
    for kind in ("pareto", "convergence"):
        ncols = min(len(windows), 2)
        nrows = math.ceil(len(windows) / ncols)
        fig = _figure(5.2 * ncols, 4.4 * nrows)
        axes = fig.subplots(nrows, ncols, squeeze=False).ravel()
        for ax in axes[len(windows):]:
            ax.set_visible(False)
        for ax, meta in zip(axes, metas):
            mine = [r for r in rows if r["window"] == meta["window"] and r["status"] == "ok"
                    and r["position_error"] > 0]
            for scheme in MARKERS:
                rs = [r for r in mine if r["scheme"] == scheme]
                if not rs:
                    continue
                if kind == "pareto":
                    x = [r["cpu_s_per_t"] for r in rs]
                else:
                    x = [r["mean_step"] if scheme == "adaptive" else r["dt"] for r in rs]
                order = np.argsort(x)
                x = np.asarray(x)[order]
                y = np.asarray([r["position_error"] for r in rs])[order]
                ax.plot(x, y, "-", marker=MARKERS[scheme], color=COLOURS[scheme], ms=6,
                        label=scheme + (" (x: mean step)" if scheme == "adaptive"
                                        and kind == "convergence" else ""))
                if kind == "convergence":
                    yt = np.asarray([r["tension_error"] for r in rs])[order]
                    ax.plot(x, yt, ":", marker=MARKERS[scheme], color=COLOURS[scheme], ms=4,
                            mfc="none", alpha=0.7)
                if kind == "pareto":
                    for xi, r in zip(x, np.asarray(rs)[order]):
                        label = (f"{r['tolerance']:.0e}" if scheme == "adaptive"
                                 else f"{r['dt']:g}")
                        ax.annotate(label, (xi, r["position_error"]), fontsize=6,
                                    xytext=(3, 3), textcoords="offset points",
                                    color=COLOURS[scheme])
            if kind == "pareto" and mine:
                pts = [(r["cpu_s_per_t"], r["position_error"]) for r in mine]
                front = pareto_front(pts)
                fx = [pts[i][0] for i in front]
                fy = [pts[i][1] for i in front]
                ax.step(fx, fy, where="post", color="k", lw=1.0, alpha=0.6, label="Pareto front")
                ax.set_xlabel("CPU seconds per unit of simulated time")
            if kind == "convergence":
                xs = np.array([min(r["dt"] for r in mine), max(r["dt"] for r in mine)])
                ymax = max(r["position_error"] for r in mine)
                for p, ls in ((1, "--"), (2, "-."), (4, ":")):
                    ax.plot(xs, ymax * (xs / xs[-1]) ** p, ls, color="0.6", lw=0.8)
                    ax.annotate(f"order {p}", (xs[0], ymax * (xs[0] / xs[-1]) ** p), fontsize=7,
                                color="0.4")
                ax.set_xlabel("time step dt (solid: positions, dotted: tensions)")
            floor = meta["reference_self_error"]
            if floor > 0:
                ax.axhline(floor, color="0.5", lw=0.8, ls="--")
                ax.annotate("reference self-error", (ax.get_xlim()[0], floor), fontsize=7,
                            color="0.4", xytext=(2, 2), textcoords="offset points")
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_ylabel("max vertex position error at window end")
            ax.set_title(f"{meta['window']} window: {meta['cells']} cells, "
                         f"t in [{meta['t_start']:g}, {meta['t_start'] + meta['duration']:g}]",
                         fontsize=10)
            ax.grid(alpha=0.3, which="both")
            ax.legend(fontsize=8, frameon=False)
        fig.tight_layout()
        path = out_dir / f"{kind}.png"
        fig.savefig(path, dpi=100)
        paths.append(path)
    return paths


def long_figure(summary, out_dir, title=""):
    """long_horizon.png: each observable's ensemble mean (95% CI) against cost, with the
    reference band."""
    out_dir = Path(out_dir)
    fig = _figure(10.5, 7.5)
    axes = fig.subplots(2, 2).ravel()
    ref = next(r for r in summary if r["reference"])
    for ax, o in zip(axes, OBSERVABLES):
        m, ci = ref[f"{o}_mean"], ref[f"{o}_ci"]
        ax.axhspan(m - ci, m + ci, color="0.85", label=f"reference {ref['setting']}, 95% CI")
        ax.axhline(m, color="0.4", lw=0.8)
        for scheme in MARKERS:
            rs = [r for r in summary if r["scheme"] == scheme and not r["reference"]
                  and math.isfinite(r[f"{o}_mean"])]
            if not rs:
                continue
            x = [r["cpu_s_per_t"] for r in rs]
            y = [r[f"{o}_mean"] for r in rs]
            e = [r[f"{o}_ci"] for r in rs]
            ax.errorbar(x, y, yerr=e, fmt=MARKERS[scheme], color=COLOURS[scheme], ms=6,
                        capsize=2, label=scheme)
            for xi, yi, r in zip(x, y, rs):
                label = f"{r['tolerance']:.0e}" if scheme == "adaptive" else f"{r['dt']:g}"
                ax.annotate(label, (xi, yi), fontsize=6, xytext=(3, 3), textcoords="offset points",
                            color=COLOURS[scheme])
        ax.plot([ref["cpu_s_per_t"]], [m], "*", color="k", ms=10)
        ax.set_xscale("log")
        ax.set_ylabel(OBSERVABLE_LABELS[o])
        ax.set_xlabel("CPU seconds per unit of simulated time")
        ax.grid(alpha=0.3, which="both")
    axes[0].legend(fontsize=7, frameon=False)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.08, top=0.93, wspace=0.25, hspace=0.3)
    path = out_dir / "long_horizon.png"
    fig.savefig(path, dpi=100)
    return path


def worst_bias(row):
    """Largest |difference to the reference| / (its 95% CI half-width) over the observables:
    below 1, the setting is within the ensemble error on every observable."""
    out = 0.0
    for o in OBSERVABLES:
        d, ci = row[f"{o}_diff"], row[f"{o}_diff_ci"]
        if not math.isfinite(d):
            return float("nan")
        out = max(out, abs(d) / ci if ci > 0 else (0.0 if d == 0 else math.inf))
    return out


def long_pareto_figure(summary, out_dir, title=""):
    """pareto_long.png: the worst normalised bias of each setting against its cost."""
    out_dir = Path(out_dir)
    fig = _figure(6.4, 4.6)
    ax = fig.subplots()
    ref = next(r for r in summary if r["reference"])
    for scheme in MARKERS:
        rs = [r for r in summary if r["scheme"] == scheme and not r["reference"]
              and math.isfinite(worst_bias(r))]
        if not rs:
            continue
        rs.sort(key=lambda r: r["cpu_s_per_t"])
        x = [r["cpu_s_per_t"] for r in rs]
        y = [max(worst_bias(r), 1e-2) for r in rs]
        ax.plot(x, y, "-", marker=MARKERS[scheme], color=COLOURS[scheme], ms=6, label=scheme)
        for xi, yi, r in zip(x, y, rs):
            label = f"{r['tolerance']:.0e}" if scheme == "adaptive" else f"{r['dt']:g}"
            ax.annotate(label, (xi, yi), fontsize=7, xytext=(3, 3), textcoords="offset points",
                        color=COLOURS[scheme])
    ax.axhline(1.0, color="k", lw=1.0, ls="--")
    ax.text(0.02, 1.0, "below: within the ensemble error", fontsize=7, va="top",
            transform=ax.get_yaxis_transform())
    ax.axvline(ref["cpu_s_per_t"], color="0.5", lw=0.8, ls=":")
    ax.annotate(f"reference {ref['setting']}", (ref["cpu_s_per_t"], ax.get_ylim()[1]),
                fontsize=7, rotation=90, va="top", ha="right", color="0.4")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("CPU seconds per unit of simulated time")
    ax.set_ylabel("worst |Δ| / 95% CI of Δ  (S, <q>, defects, T1 rate)", fontsize=9)
    ax.set_title(title or "long horizon: bias against cost", fontsize=10)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8, frameon=False)
    fig.subplots_adjust(left=0.15, right=0.97, bottom=0.12, top=0.92)
    path = out_dir / "pareto_long.png"
    fig.savefig(path, dpi=100)
    return path
