"""The evaluation's tables and files: Markdown and CSV tables of ``rollouts.Result``s, the
paired-difference table, and ``write_report`` (Markdown, CSV, PNG and JSON in one folder)."""
from __future__ import annotations

import csv
import json
import math
from pathlib import Path

from .plots import plot
from .rollouts import MEASURES, shown_measures
from .stats import paired_rows, success_interval


def fmt_ci(ci, digits):
    """``mean [lo, hi]`` of a ``mean_ci`` triple (``-`` when undefined)."""
    m, lo, hi = ci
    if not math.isfinite(m):
        return "-"
    if not math.isfinite(lo):
        return f"{m:.{digits}f}"
    return f"{m:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def markdown_table(results) -> str:
    """One row per policy: mean [95% CI] of each measure, the success rate [Wilson 95% CI],
    the number of episodes."""
    cols = shown_measures(results)
    head = ("| policy | episodes | " + " | ".join(f"{c} (mean [95% CI])" for c in cols)
            + " | success [Wilson 95% CI] |")
    lines = [head, "|" + "---|" * (len(cols) + 3)]
    for r in results:
        cells = [fmt_ci(r.summary[c], 2 if c == "return" else 3) for c in cols]
        w = success_interval(r)
        cells.append(f"{w.estimate:.2f} [{w.low:.2f}, {w.high:.2f}]")
        lines.append(f"| {r.policy} | {len(r.episodes)} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def paired_table(results, references, measure="return", digits=2) -> str:
    """Markdown rows ``policy - reference | mean difference [95% CI] | n | above 0`` for every
    policy against each of ``references``."""
    lines = [f"| difference of {measure} (paired by seed) | mean [95% CI] | seeds | CI above 0 |",
             "|---|---|---|---|"]
    for ref, rows in paired_rows(results, references, measure):
        for name, iv in rows:
            lines.append(f"| {name} - {ref} | {iv.estimate:.{digits}f} [{iv.low:.{digits}f}, "
                         f"{iv.high:.{digits}f}] | {iv.n} | {'yes' if iv.low > 0 else 'no'} |")
    return "\n".join(lines) + "\n"


def write_csv(results, path):
    """``policy, measure, mean, ci_low, ci_high, n`` rows; and the episodes next to it."""
    path = Path(path)
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["policy", "measure", "mean", "ci_low", "ci_high", "n"])
        for r in results:
            for m in MEASURES:
                w.writerow([r.policy, m, *r.summary[m], len(r.episodes)])
    episodes = path.with_name(path.stem + "_episodes.csv")
    with open(episodes, "w", newline="") as f:
        keys = ["policy", "seed", *MEASURES, "steps"]
        w = csv.DictWriter(f, keys)
        w.writeheader()
        for r in results:
            for e in r.episodes:
                w.writerow({"policy": r.policy, **{k: e[k] for k in keys[1:]}})
    return path


def write_report(results, out_dir, title=None, meta=None) -> dict:
    """``evaluation.md``, ``evaluation.csv`` (+ episodes), ``evaluation.png``, ``evaluation.json``
    in ``out_dir``; returns their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    md = out / "evaluation.md"
    md.write_text((f"{title}\n\n" if title else "") + markdown_table(results))
    paths = {"markdown": md, "csv": write_csv(results, out / "evaluation.csv"),
             "plot": plot(results, out / "evaluation.png", title)}
    record = {"meta": meta or {}, "results": [{"policy": r.policy, "summary": r.summary,
                                               "episodes": r.episodes} for r in results]}
    paths["json"] = out / "evaluation.json"
    paths["json"].write_text(json.dumps(record, indent=1, default=float))
    return paths
