"""Controllers of the vertex-model tasks and their evaluation.

* ``baselines``: ``ConstantZeta`` (the paper's unmodulated tissue), ``RandomZeta``,
  ``FeedbackController`` (a hand-written rule on the observation), ``SB3Policy`` (a trained
  model); one interface, ``act(observation) -> action``; ``make_policy(name, env)``.
* ``evaluation``: run policies on a task over N seeds; mean and 95% interval of the return, final
  S and defect distance; Markdown / CSV table and plot (``python -m agents.evaluation``).
"""
from .baselines import (
    BASELINES,
    ConstantZeta,
    EnvSpec,
    FeedbackController,
    Policy,
    RandomZeta,
    SB3Policy,
    make_policy,
)

_EVALUATION = ("Result", "compare", "evaluate", "markdown_table", "mean_ci", "write_report")


def __getattr__(name):
    """The evaluation names load ``agents.evaluation`` on first use, so that
    ``python -m agents.evaluation`` does not find it imported already (runpy warns then)."""
    if name in _EVALUATION:
        from . import evaluation

        return getattr(evaluation, name)
    raise AttributeError(f"module 'agents' has no attribute {name!r}")


__all__ = ["BASELINES", "ConstantZeta", "RandomZeta", "FeedbackController", "SB3Policy", "Policy",
           "EnvSpec", "make_policy", "evaluate", "compare", "Result", "markdown_table", "mean_ci",
           "write_report"]
