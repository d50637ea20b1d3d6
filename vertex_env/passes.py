"""The passes a step is made of, serial or threaded: the one place that chooses.

``chunks`` is None for the serial kernels (geometry, ``effects.compose``, ``t1``, ``motion``)
or the number of pieces the threaded ones (``parallel``) cut each loop into
(``Scene.threads`` > 1). Numba compiles a None-typed argument's branch away: serial scenes never
compile the threaded passes. Only the step loop (``stepper``) and the time schemes
(``integrators``) call these; nothing below them knows of threads.
"""
import numpy as np

from vertex_env._jit import inline_kernel, kernel

from . import contact as contact_pass
from . import motion, parallel, t1
from .effects import NEED_SHAPE, compose
from .parameters import MAX_EDGE


@inline_kernel
def geometry(tissue, pos, geom, work, params, flags, chunks):
    """``compose.geometry``: the geometry pass, with directors when an effect needs them."""
    if chunks is not None:
        with_shape = compose.count_geometry(work.calls, flags)
        return parallel.compute_geometry(tissue, pos, geom, params[MAX_EDGE], with_shape, chunks)
    return compose.geometry(tissue, pos, geom, work, params, flags)


@inline_kernel
def evaluate_rates(tissue, geom, work, params, flags, tension, force, tension_rate, chunks):
    """``compose.evaluate_rates``: vertex velocities and d gamma/dt."""
    if chunks is not None:
        compose.count_rates(work.calls, flags)
        parallel.evaluate_rates(tissue, geom, work, params, flags, tension, force, tension_rate,
                                chunks)
        return
    compose.evaluate_rates(tissue, geom, work, params, flags, tension, force, tension_rate)


@inline_kernel
def euler_update(tissue, work, params, chunks):
    """``motion.euler_update``: r += dt F, gamma += dt rate."""
    if chunks is not None:
        parallel.euler_update(tissue, work, params, chunks)
    else:
        motion.euler_update(tissue, work, params)


@inline_kernel
def t1_apply(tissue, geom, work, params, flags, pos, chunks):
    """``t1.apply``: one T1 phase."""
    if chunks is not None:
        return parallel.t1_apply(tissue, geom, work, params, flags, pos, chunks)
    return t1.apply(tissue, geom, work, params, flags, pos)


@kernel
def contact(tissue, geom, work, params, flags, first_event):
    """``contact.apply``: the crossing repair's contact (serial under threads too: it reads
    every cell's corners, and acts on a few). Returns the contacts made, or -1."""
    return contact_pass.apply(tissue, geom, work, params, (flags & NEED_SHAPE) != 0,
                              tissue.pos, first_event)


@inline_kernel
def first_non_finite_tension(tension, chunks):
    """Index of the first NaN or inf tension, or -1 (threaded: counted on threads first)."""
    if chunks is not None and parallel.count_non_finite(tension) == 0:
        return -1
    return first_non_finite(tension)


@kernel
def first_non_finite(values):
    """Index of the first NaN or inf in ``values``, or -1 (a plain array: the loop reads no
    tuple field, which made this scan cost 8 us of a 107 us step at 32x32)."""
    for j in range(values.shape[0]):
        if not np.isfinite(values[j]):
            return j
    return -1
