"""The paper's T1 rule as an effect of the registry: its flag and parameters. The rule itself
is ``vertex_env.t1`` (it runs between steps, not in the rate function: no force, no energy)."""
from ..parameters import HOLD, L0, L_NEW
from . import Parameter

NAME = "t1"
FLAG = 8
NEEDS_SHAPE = False
DESCRIPTION = "the paper's T1 rule with a four-fold vertex hold"
PARAMETERS = (
    Parameter("l0", 0.01, L0, low=0.0, low_open=True, doc="T1 length threshold"),
    Parameter("hold", 0.03, HOLD, low=0.0, doc="lifetime of a four-fold vertex"),
    Parameter("l_new", 0.001, L_NEW, low=0.0, low_open=True,
              doc="length of the junction a T1 creates"),
)
ENERGY = None  # no energy term
