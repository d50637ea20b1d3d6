"""The statistics of the evaluation: means with Student-t 95% intervals, success rates with
Wilson intervals, and paired differences between policies seed by seed (the same start tissue
and task draws), all from ``vertex_env.stats``."""
from __future__ import annotations

from vertex_env.stats import mean_ci as stats_mean_ci
from vertex_env.stats import paired_difference_ci, student_t_quantile, wilson_interval


def t_quantile_975(df: int) -> float:
    """``t_{0.975, df}`` (``vertex_env.stats.student_t_quantile``)."""
    if df < 1:
        raise ValueError(f"df must be >= 1, got {df}")
    return student_t_quantile(0.975, df)


def mean_ci(values):
    """Mean and Student-t 95% confidence interval ``(mean, lo, hi)``; NaN if no finite value
    (``vertex_env.stats.mean_ci`` without its count)."""
    return tuple(stats_mean_ci(values)[:3])


def success_interval(result):
    """The success rate of a ``rollouts.Result`` with its Wilson 95% interval."""
    k = int(round(sum(e["success"] for e in result.episodes)))
    return wilson_interval(k, len(result.episodes))


def paired_differences(results, reference: str, measure="return") -> dict:
    """``{policy: Interval}``: mean over seeds of (policy - ``reference``) of ``measure`` with
    its Student-t 95% interval, pairing episodes by seed (every result must hold the seeds of
    the reference)."""
    by = {r.policy: {e["seed"]: e[measure] for e in r.episodes} for r in results}
    if reference not in by:
        raise ValueError(f"no result named {reference!r}; have {sorted(by)}")
    ref = by[reference]
    out = {}
    for name, eps in by.items():
        if name == reference:
            continue
        if set(eps) != set(ref):
            raise ValueError(f"{name} and {reference} were run on different seeds")
        seeds = sorted(ref)
        out[name] = paired_difference_ci([eps[s] for s in seeds], [ref[s] for s in seeds])
    return out


def paired_rows(results, references, measure="return") -> list:
    """``[(reference, [(policy, Interval), ...]), ...]``: every policy against each of
    ``references`` (``paired_differences``), a pair of two references once."""
    out = []
    for k, ref in enumerate(references):
        rows = [(name, iv) for name, iv in paired_differences(results, ref, measure).items()
                if name not in references[:k]]  # else that pair is a row already, reversed
        out.append((ref, rows))
    return out
