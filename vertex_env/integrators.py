"""Time integrators. They move positions and tensions with rates from ``effects.compose``;
they know nothing of the model. Topology events happen between steps, never inside one.

``euler_update`` is the paper's first-order scheme: r += dt * F(r, gamma), gamma += dt * rate,
both rates taken from the state at the start of the step. The same loop keeps the state it
overwrites (for roll-back) and notes whether a vertex left the box (so the next step wraps).
"""
from vertex_env._jit import kernel

from .mesh.halfedge import COUNTER_STEP
from .parameters import DT

INTEGRATORS = ("euler",)
NEEDS_WRAP = 0  # index into Work.status


@kernel
def euler_update(tissue, work, params):
    dt = params[DT]
    lx = tissue.box[0]
    ly = tissue.box[1]
    pos = tissue.pos
    prev = work.pos_prev
    force = work.force
    outside = False
    for v in range(pos.shape[0]):
        x = pos[v, 0]
        y = pos[v, 1]
        prev[v, 0] = x
        prev[v, 1] = y
        x += dt * force[v, 0]
        y += dt * force[v, 1]
        pos[v, 0] = x
        pos[v, 1] = y
        if not (0.0 <= x < lx and 0.0 <= y < ly):
            outside = True
    tension = tissue.tension
    tension_prev = work.tension_prev
    rate = work.tension_rate
    for j in range(tension.shape[0]):
        g = tension[j]
        tension_prev[j] = g
        tension[j] = g + dt * rate[j]
    work.saved[0] = tissue.clock[0]
    work.saved[1] = tissue.counters[COUNTER_STEP]
    tissue.clock[0] += dt
    tissue.counters[COUNTER_STEP] += 1
    work.status[NEEDS_WRAP] = 1 if outside else 0
