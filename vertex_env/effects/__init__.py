"""The physical effects a scene can switch on: one module each, one line in ``REGISTERED``.

An effect module declares (see ``area.py`` for the smallest one):

- ``NAME``, ``FLAG`` (its bit in the kernels' flags), ``NEEDS_SHAPE`` (it needs directors),
  ``DESCRIPTION``;
- ``PARAMETERS``: a tuple of ``Parameter`` (name, default, allowed range, slot in the kernels'
  parameter vector); ``Scene`` has one field per parameter and validates it from here;
- ``ENERGY``: ``"passive"`` (part of e_VM), ``"line"`` (the line-tension sum) or None, and
  ``energy(tissue, geom, params, tension)``;
- a cell term's ``cell_coefficients(tissue, geom, params, c) -> (de/da_c, de/dp_c)`` (an inline
  kernel); every term of this model acts through junctions (a line tension along, a pressure
  difference across), so ``compose`` turns the sum of them into vertex forces in one pass;
- optionally ``on_merge(tissue, params, j)`` and ``on_resolve(tissue, params, k)``: what a T1
  merge of junction ``j`` or the resolution that creates junction ``k`` does to its state.

``compose`` iterates the registry (unrolled at compile time: an effect whose bit is off costs
nothing). The shape-tension coupling's per-junction tension dynamics are the one part
``compose`` still names explicitly (its junction pass).
"""
import importlib
import math
from dataclasses import dataclass

# the registry: one line per effect module (in this order: the order its terms are summed)
REGISTERED = ("area", "perimeter", "shape_tension", "t1_rule")


@dataclass(frozen=True)
class Parameter:
    """A parameter an effect declares: its ``Scene`` field name, default, slot in the kernels'
    ``params`` vector, and allowed range (``low``/``high`` bounds, None for none; ``low_open``:
    the bound itself is excluded)."""
    name: str
    default: float
    slot: int
    low: float = None
    high: float = None
    low_open: bool = False
    doc: str = ""

    def problem(self, value):
        """None if ``value`` is allowed, else the reason (``Scene`` raises it)."""
        if isinstance(value, bool) or not isinstance(value, (int, float)) and not hasattr(
                value, "__float__"):
            return f"{self.name} must be a number, got {value!r}"
        value = float(value)
        if not math.isfinite(value):
            return f"{self.name} must be finite, got {value}"
        if self.low is not None:
            bad = value <= self.low if self.low_open else value < self.low
            if bad:
                rule = ">" if self.low_open else ">="
                return f"{self.name} must be {rule} {self.low:g}, got {value}"
        if self.high is not None and value > self.high:
            return f"{self.name} must be <= {self.high:g}, got {value}"
        return None


@dataclass(frozen=True)
class EffectSpec:
    name: str
    bit: int
    needs_shape: bool
    description: str
    module: object


EFFECTS = tuple(importlib.import_module(f"{__name__}.{m}") for m in REGISTERED)
REGISTRY = {e.NAME: EffectSpec(e.NAME, e.FLAG, e.NEEDS_SHAPE, e.DESCRIPTION, e) for e in EFFECTS}
PARAMETERS = tuple(p for e in EFFECTS for p in e.PARAMETERS)
PAPER_EFFECTS = ("area", "perimeter", "shape_tension", "t1")

AREA = REGISTRY["area"].bit
PERIMETER = REGISTRY["perimeter"].bit
SHAPE_TENSION = REGISTRY["shape_tension"].bit
T1 = REGISTRY["t1"].bit
NEED_SHAPE = 1 << 8  # derived: some effect needs directors in the geometry pass


def _check_registry():
    bits = [e.FLAG for e in EFFECTS]
    if len(set(bits)) != len(bits) or any(b & (b - 1) or b >= NEED_SHAPE for b in bits):
        raise ImportError(f"effect bits must be distinct powers of two below 256, got {bits}")
    names = [p.name for p in PARAMETERS]
    slots = [p.slot for p in PARAMETERS]
    if len(set(names)) != len(names) or len(set(slots)) != len(slots):
        raise ImportError("two effect parameters share a name or a slot")
    for e in EFFECTS:
        if e.ENERGY not in ("passive", "line", None):
            raise ImportError(f"effect {e.NAME}: ENERGY must be 'passive', 'line' or None")


_check_registry()

# indices of the per-effect evaluation counters in Work.calls
CALL_AREA, CALL_PERIMETER, CALL_SHAPE_TENSION, CALL_T1_SCAN, CALL_DIRECTORS = range(5)
N_CALL_COUNTERS = 5


def flags_for(effects) -> int:
    """The kernel bit-mask of a tuple of effect names."""
    flags = 0
    for name in effects:
        spec = REGISTRY[name]
        flags |= spec.bit
        if spec.needs_shape:
            flags |= NEED_SHAPE
    return flags
