"""Layout of the float parameter vector and the effect bit-mask the compiled kernels read.

A scene is turned into one ``params`` float64 array and one ``flags`` integer; kernels index
them with these constants (numba freezes module-level integers at compile time).
"""
# indices into params
# (the effects declare which slots their parameters use, ``effects.Parameter.slot``; ZETA holds
# the scene's zeta, which the kernels read per cell from ``tissue.zeta`` instead)
DT, K_P, P0, TAU, L0, HOLD, L_NEW, MAX_EDGE, TOLERANCE, CROSSINGS, ZETA = range(11)
N_PARAMS = 11  # a new effect's parameters take slots from N_PARAMS up

# params[CROSSINGS]: the scene's crossing policy (Scene.crossings)
ALLOW, RAISE, COLLAPSE, REPAIR = 0.0, 1.0, 2.0, 3.0
CROSSING_POLICIES = {"allow": ALLOW, "raise": RAISE, "collapse": COLLAPSE, "repair": REPAIR}

# status codes returned by the step loop
OK = 0
BAD_EDGE = 1       # an edge length is NaN/inf or longer than half the box
BAD_CELL = 2       # a cell area is NaN/inf or not positive (inverted cell)
BAD_TENSION = 3    # a junction tension is NaN/inf
LOG_FULL = 4       # the T1 log is nearly full; the caller drains it and goes on
BAD_TOPOLOGY = 5   # a T1 operation found a configuration it cannot handle
STEP_UNDERFLOW = 6  # the adaptive scheme could not meet its tolerance with any step size
TOO_MANY_SIDES = 7  # a cell grew more sides than the cell table holds (geometry.MAX_SIDES)
CROSSING = 8       # a cell's boundary crosses itself (mesh.simplicity), which no T1 undoes

# the integrator's code sits in bits 12..15 of the flags
INTEGRATOR_SHIFT = 12

STATUS_TEXT = {
    OK: "ok",
    BAD_EDGE: "an edge length became non-finite or longer than half the box",
    BAD_CELL: "a cell area became non-finite or non-positive (the cell inverted)",
    BAD_TENSION: "a junction tension became non-finite",
    LOG_FULL: "the T1 event log is full",
    BAD_TOPOLOGY: "a T1 transition met a configuration it cannot resolve",
    STEP_UNDERFLOW: "the adaptive step size fell below 1e-12 dt without meeting the tolerance",
    TOO_MANY_SIDES: "a cell has more sides than the cell table holds (32)",
    CROSSING: "a cell's boundary crosses itself (an edge folded over its neighbour, or a "
              "vertex passed through an edge of its own cell) and the scene's T1 rule did not "
              "undo it",
}
