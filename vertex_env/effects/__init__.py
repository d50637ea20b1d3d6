"""The physical effects a scene can switch on, one module each, registered here.

An elastic cell term provides ``cell_coefficients(tissue, geom, params, c) -> (de/da_c,
de/dp_c)`` and ``energy(tissue, geom, params, tension)``; the coupling provides per-junction
tension dynamics. Every term of this model acts through junctions (a line tension along, a
pressure difference across), so one scatter pass turns them all into vertex forces.
``compose.py`` calls exactly the ones whose bit is set in a scene's flags. Adding an effect:
write its module, give it a bit and a row below, and one line in ``compose.py``.
"""
from dataclasses import dataclass

AREA = 1
PERIMETER = 2
SHAPE_TENSION = 4
T1 = 8
NEED_SHAPE = 1 << 8  # derived: some effect needs directors in the geometry pass


@dataclass(frozen=True)
class EffectSpec:
    name: str
    bit: int
    needs_shape: bool
    description: str


REGISTRY = {
    spec.name: spec
    for spec in (
        EffectSpec("area", AREA, False, "area elasticity (a - 1)^2"),
        EffectSpec("perimeter", PERIMETER, False, "perimeter elasticity k_p (p - p0)^2"),
        EffectSpec("shape_tension", SHAPE_TENSION, True,
                   "junction tensions relaxing to the shape-coupled target (active)"),
        EffectSpec("t1", T1, False, "the paper's T1 rule with a four-fold vertex hold"),
    )
}
PAPER_EFFECTS = ("area", "perimeter", "shape_tension", "t1")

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
