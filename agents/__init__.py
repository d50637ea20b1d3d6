"""Controllers of the vertex-model tasks and their evaluation.

* ``baselines``: ``ConstantZeta`` (the paper's unmodulated tissue), ``RandomZeta``,
  ``FeedbackController`` (a hand-written rule on the observation), ``SB3Policy`` (a trained
  model); one interface, ``act(observation) -> action``; ``make_policy(name, env)``.
* ``rollouts``: run policies on a task over N seeds (``evaluate``, ``compare``); ``stats``: the
  mean and 95% interval of the return, final S and defect distance, paired differences;
  ``loading``: saved models; ``reports`` and ``plots``: Markdown / CSV tables and plots;
  ``evaluation``: the command (``python -m agents.evaluation``).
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

# names of the evaluation modules, loaded on first use (they import gymnasium and the envs):
# name -> module
_LAZY = {"Result": "rollouts", "compare": "rollouts", "evaluate": "rollouts",
         "mean_ci": "stats", "markdown_table": "reports", "write_report": "reports"}


def __getattr__(name):
    """The evaluation names load their module (``agents.rollouts`` ...) on first use."""
    if name in _LAZY:
        from . import reports, rollouts, stats

        modules = {"rollouts": rollouts, "stats": stats, "reports": reports}
        return getattr(modules[_LAZY[name]], name)
    raise AttributeError(f"module 'agents' has no attribute {name!r}")


__all__ = ["BASELINES", "ConstantZeta", "RandomZeta", "FeedbackController", "SB3Policy", "Policy",
           "EnvSpec", "make_policy", "evaluate", "compare", "Result", "markdown_table", "mean_ci",
           "write_report"]
