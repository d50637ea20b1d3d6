"""Time integrators. They move positions and tensions with rates from ``effects.compose``;
they know nothing of the model, and reach geometry and rates through ``passes`` (serial or
threaded, as ``chunks`` says). Topology events (wrap, T1) happen between steps, never inside.

- ``euler``: the paper's first-order scheme, r += dt F(r, gamma), gamma += dt rate, keeping
  the state it overwrites (for roll-back): ``motion.euler_update``, run by the step loop;
  with ``Scene.threads`` > 1 the same loops in chunks.
- ``heun`` (2nd order), ``rk4`` (classical 4th order): explicit Runge-Kutta from a Butcher
  table; the tension ODE goes through the same stages as the positions.
- ``adaptive``: Bogacki-Shampine 3(2) with error control; a step is accepted when the max-norm
  of the embedded error estimate (positions and tensions, absolute) is below ``tolerance``;
  the step never exceeds the scene's dt, and the next step size is kept in ``clock[1]``.
"""
import numpy as np

from vertex_env._jit import kernel

from .mesh.halfedge import COUNTER_STEP
from .motion import NEEDS_WRAP, copy_state
from .parameters import DT, OK, STEP_UNDERFLOW, TOLERANCE
from .passes import evaluate_rates, geometry

INTEGRATORS = ("euler", "heun", "rk4", "adaptive")
EULER, HEUN, RK4, ADAPTIVE = range(4)
ORDER = {"euler": 1, "heun": 2, "rk4": 4, "adaptive": 3}
MAX_STAGES = 4

# Butcher tables, padded to 4 columns: row i < s gives stage i from the rates of stages m < i,
# row s holds the weights b of the update. For Bogacki-Shampine row 3 is both b and the stage
# at the new state (first-same-as-last), and E = b - b_embedded weighs the error estimate.
HEUN_A = np.array([[0, 0, 0, 0], [1.0, 0, 0, 0], [0.5, 0.5, 0, 0]])
RK4_A = np.array([[0, 0, 0, 0], [0.5, 0, 0, 0], [0, 0.5, 0, 0], [0, 0, 1.0, 0],
                  [1 / 6, 1 / 3, 1 / 3, 1 / 6]])
BS3_A = np.array([[0, 0, 0, 0], [0.5, 0, 0, 0], [0, 0.75, 0, 0], [2 / 9, 1 / 3, 4 / 9, 0]])
BS3_E = np.array([2 / 9 - 7 / 24, 1 / 3 - 1 / 4, 4 / 9 - 1 / 3, -1 / 8])


@kernel
def combine(pos, tension, k_pos, k_tension, a, stage, dt, out_pos, out_tension):
    """out = state + dt * sum_m a[stage, m] k_m over the stages m < stage."""
    copy_state(pos, tension, out_pos, out_tension)
    for m in range(stage):
        w = dt * a[stage, m]
        if w == 0.0:
            continue
        for v in range(out_pos.shape[0]):
            out_pos[v, 0] += w * k_pos[m, v, 0]
            out_pos[v, 1] += w * k_pos[m, v, 1]
        for j in range(out_tension.shape[0]):
            out_tension[j] += w * k_tension[m, j]


@kernel
def runge_kutta_stages(tissue, geom, work, params, flags, a, n_stages, dt, chunks):
    """Rates of stages 1..n_stages-1 (stage 0 is already in k[0]); a stage that breaks the
    tissue stops with its status."""
    for i in range(1, n_stages):
        combine(tissue.pos, tissue.tension, work.k_pos, work.k_tension, a, i, dt,
                work.stage_pos, work.stage_tension)
        status = geometry(tissue, work.stage_pos, geom, work, params, flags, chunks)
        if status != OK:
            return status
        evaluate_rates(tissue, geom, work, params, flags, work.stage_tension, work.k_pos[i],
                       work.k_tension[i], chunks)
    return OK


@kernel
def commit(tissue, work, dt):
    """Take the new state from the stage buffers, keeping the old one for roll-back."""
    copy_state(tissue.pos, tissue.tension, work.pos_prev, work.tension_prev)
    work.saved[0] = tissue.clock[0]
    work.saved[1] = tissue.counters[COUNTER_STEP]
    copy_state(work.stage_pos, work.stage_tension, tissue.pos, tissue.tension)
    lx = tissue.box[0]
    ly = tissue.box[1]
    outside = False
    for v in range(tissue.pos.shape[0]):
        x = tissue.pos[v, 0]
        y = tissue.pos[v, 1]
        if not (0.0 <= x < lx and 0.0 <= y < ly):
            outside = True
    tissue.clock[0] += dt
    tissue.counters[COUNTER_STEP] += 1
    work.status[NEEDS_WRAP] = 1 if outside else 0


@kernel
def error_norm(tissue, work, e, n_stages, dt, tolerance):
    """max |dt sum_i e_i k_i| / tolerance over live vertices and junctions."""
    worst = 0.0
    for v in range(tissue.pos.shape[0]):
        if tissue.vertex_he[v] < 0:
            continue
        for d in range(2):
            s = 0.0
            for i in range(n_stages):
                s += e[i] * work.k_pos[i][v, d]
            worst = max(worst, abs(dt * s))
    for j in range(tissue.tension.shape[0]):
        if tissue.junction_alive[j] == 0:
            continue
        s = 0.0
        for i in range(n_stages):
            s += e[i] * work.k_tension[i][j]
        worst = max(worst, abs(dt * s))
    return worst / tolerance


@kernel
def fixed_rk_update(tissue, geom, work, params, flags, scheme, chunks):
    """One Heun or RK4 step from the rates already in k[0]. The state changes only on success."""
    dt = params[DT]
    a = HEUN_A if scheme == HEUN else RK4_A
    n_stages = 2 if scheme == HEUN else 4
    status = runge_kutta_stages(tissue, geom, work, params, flags, a, n_stages, dt, chunks)
    if status == OK:
        combine(tissue.pos, tissue.tension, work.k_pos, work.k_tension, a, n_stages, dt,
                work.stage_pos, work.stage_tension)
        commit(tissue, work, dt)
    return status


@kernel
def adaptive_update(tissue, geom, work, params, flags, t_end, chunks):
    """One accepted Bogacki-Shampine step (retrying with smaller ones), not past ``t_end``.

    A stage that breaks the tissue counts as a rejected step. Returns STEP_UNDERFLOW when the
    step would have to shrink below 1e-12 of the scene's dt.
    """
    dt_max = params[DT]
    tolerance = params[TOLERANCE]
    dt = tissue.clock[1]
    if not 0.0 < dt <= dt_max:
        dt = dt_max
    for attempt in range(200):
        step = min(dt, t_end - tissue.clock[0])
        status = runge_kutta_stages(tissue, geom, work, params, flags, BS3_A, np.int64(4), step,
                                    chunks)
        err = np.inf
        if status == OK:
            err = error_norm(tissue, work, BS3_E, 4, step, tolerance)
        if err <= 1.0:
            # stage 3 was evaluated at the new state: the stage buffers hold it
            factor = 5.0 if err == 0.0 else min(5.0, max(0.2, 0.9 * err ** (-1.0 / 3.0)))
            commit(tissue, work, step)
            proposal = step * factor
            if step < dt:  # clipped at t_end: do not let the clipping shrink the next step
                proposal = max(proposal, dt)
            tissue.clock[1] = min(dt_max, proposal)
            return OK
        shrink = 0.2 if not np.isfinite(err) else max(0.2, 0.9 * err ** (-1.0 / 3.0))
        dt = step * shrink
        if dt < 1e-12 * dt_max:
            break
    return STEP_UNDERFLOW
