"""The explicit Euler update as block kernels: state += dt * rate over a block of elements,
keeping the state it overwrites (for roll-back). Serial, and knows nothing of threads: the
serial step runs them on whole arrays, ``parallel.euler_update`` on slices."""
from vertex_env._jit import inline_kernel, kernel

from .mesh.halfedge import COUNTER_STEP
from .parameters import DT

NEEDS_WRAP = 0  # index into Work.status: a vertex left the box in the last update


@kernel
def copy_state(pos, tension, out_pos, out_tension):
    """out_pos, out_tension = pos, tension, element by element (a slice assignment would
    compile numba's shape-mismatch error path, several seconds of compile time)."""
    for v in range(pos.shape[0]):
        out_pos[v, 0] = pos[v, 0]
        out_pos[v, 1] = pos[v, 1]
    for j in range(tension.shape[0]):
        out_tension[j] = tension[j]


@kernel
def move_vertices(pos, prev, force, dt, lx, ly):
    """pos += dt force over a block of vertices, keeping the old positions; returns how many
    left the box."""
    outside = 0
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
            outside += 1
    return outside


@kernel
def move_tensions(tension, tension_prev, rate, dt):
    """gamma += dt rate over a block of junctions, keeping the old tensions."""
    for j in range(tension.shape[0]):
        g = tension[j]
        tension_prev[j] = g
        tension[j] = g + dt * rate[j]


@inline_kernel
def finish_euler(tissue, work, dt, outside):
    """Clock, step counter and wrap flag after an Euler update (serial or threaded)."""
    work.saved[0] = tissue.clock[0]
    work.saved[1] = tissue.counters[COUNTER_STEP]
    tissue.clock[0] += dt
    tissue.counters[COUNTER_STEP] += 1
    work.status[NEEDS_WRAP] = 1 if outside > 0 else 0


@inline_kernel
def euler_update(tissue, work, params):
    """r += dt F, gamma += dt rate, keeping the old state for roll-back."""
    dt = params[DT]
    outside = move_vertices(tissue.pos, work.pos_prev, work.force, dt, tissue.box[0],
                            tissue.box[1])
    move_tensions(tissue.tension, work.tension_prev, work.tension_rate, dt)
    finish_euler(tissue, work, dt, outside)
