"""Controllers of the vertex-model tasks and their evaluation.

* ``baselines``: ``ConstantZeta`` (the paper's unmodulated tissue), ``RandomZeta``,
  ``FeedbackController`` (a hand-written rule on the observation), ``SB3Policy`` (a trained
  model); one interface, ``act(observation) -> action``; ``make_policy(name, env)``.
* ``evaluation``: run policies on a task over N seeds; mean and 95% interval of the return, final
  S and defect distance; Markdown / CSV table and plot (``python -m agents.evaluation``).
"""
from .baselines import (BASELINES, ConstantZeta, EnvSpec, FeedbackController, Policy, RandomZeta,
                        SB3Policy, make_policy)
from .evaluation import Result, compare, evaluate, markdown_table, mean_ci, write_report

__all__ = ["BASELINES", "ConstantZeta", "RandomZeta", "FeedbackController", "SB3Policy", "Policy",
           "EnvSpec", "make_policy", "evaluate", "compare", "Result", "markdown_table", "mean_ci",
           "write_report"]
