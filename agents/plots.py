"""The evaluation's pictures (PNG, matplotlib on the Agg backend): the forest plot of the
measures of each policy, and the forest plot of the paired differences."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .rollouts import shown_measures
from .stats import paired_rows


def _pyplot():
    """``matplotlib.pyplot`` on the Agg backend unless one was chosen (files, no display)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path, title=None):
    """Title, lay out, write (PNG) and close ``fig``; returns the path."""
    import matplotlib.pyplot as plt

    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return Path(path)


def plot(results, path, title=None):
    """Means with 95% intervals, one policy a row and one panel per measure, the policies named
    once on the left (PNG): a forest plot, readable with long policy names."""
    plt = _pyplot()
    cols = [c for c in shown_measures(results) if c != "failed"]
    names = [r.policy for r in results]
    rows = np.arange(len(results))[::-1]  # the first policy on top
    fig, axes = plt.subplots(1, len(cols), figsize=(2.0 + 2.6 * len(cols),
                                                    0.9 + 0.32 * len(results)),
                             squeeze=False, sharey=True)
    for ax, c in zip(axes[0], cols):
        m = np.array([r.summary[c][0] for r in results])
        lo = np.array([r.summary[c][1] for r in results])
        hi = np.array([r.summary[c][2] for r in results])
        err = np.nan_to_num(np.stack([m - lo, hi - m]), nan=0.0)
        ax.errorbar(m, rows, xerr=err, fmt="o", color="k", ecolor="#4a78b0", capsize=3, ms=4)
        ax.set_title(c.replace("_", " "), fontsize=9)
        ax.grid(axis="x", alpha=0.3)
        ax.tick_params(labelsize=8)
    axes[0][0].set_yticks(rows, names)
    axes[0][0].set_ylim(-0.6, len(results) - 0.4)
    return _save(fig, path, title)


def plot_paired(results, references, path, measure="return", title=None):
    """The rows of ``reports.paired_table`` (``stats.paired_rows``) as a forest plot (PNG): per
    reference one panel, every other policy's mean paired difference with its 95% interval, a
    line at 0; intervals above 0 dark, the others grey. The picture of the claims of
    ``docs/control.md``."""
    plt = _pyplot()
    panels = paired_rows(results, references, measure)
    n = max(len(rows) for _, rows in panels)
    fig, axes = plt.subplots(1, len(panels), figsize=(2.4 + 3.0 * len(panels), 0.9 + 0.32 * n),
                             squeeze=False)
    for ax, (ref, rows) in zip(axes[0], panels):
        y = np.arange(len(rows))[::-1]
        for yy, (name, iv) in zip(y, rows):
            c = "k" if iv.low > 0 else "#999999"
            err = [[iv.estimate - iv.low], [iv.high - iv.estimate]]
            ax.errorbar([iv.estimate], [yy], xerr=err, fmt="o", color=c, ecolor=c, capsize=3,
                        ms=4)
        ax.axvline(0.0, color="#c0392b", lw=1)
        ax.set_yticks(y, [name for name, _ in rows], fontsize=8)
        ax.set_ylim(-0.6, n - 0.4)
        ax.set_title(f"minus {ref}", fontsize=8)
        ax.set_xlabel(f"paired difference of {measure}", fontsize=8)
        ax.tick_params(axis="x", labelsize=8)
        ax.grid(axis="x", alpha=0.3)
    return _save(fig, path, title)
