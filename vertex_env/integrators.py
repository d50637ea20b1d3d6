"""Time integrators. They move positions and tensions with rates from ``effects.compose``;
they know nothing of the model. Topology events happen between steps, never inside one.

``euler_update`` is the paper's first-order scheme: r += dt * F(r, gamma), gamma += dt * rate,
both rates taken from the state at the start of the step.
"""
from numba import njit

from .mesh.halfedge import COUNTER_STEP
from .parameters import DT

INTEGRATORS = ("euler",)


@njit(cache=True)
def euler_update(tissue, work, params):
    dt = params[DT]
    pos = tissue.pos
    force = work.force
    for v in range(pos.shape[0]):
        pos[v, 0] += dt * force[v, 0]
        pos[v, 1] += dt * force[v, 1]
    tension = tissue.tension
    rate = work.tension_rate
    for j in range(tension.shape[0]):
        tension[j] += dt * rate[j]
    tissue.clock[0] += dt
    tissue.counters[COUNTER_STEP] += 1
