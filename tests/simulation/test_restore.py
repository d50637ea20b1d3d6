"""``Simulation.restore`` gives what a fresh copy gives, whatever the simulation did before: the
step loop's work space (T1 stamps, the wrap flag) is part of what it resets."""
import numpy as np

from vertex_env import Scene, Simulation


def test_restore_after_another_history_steps_like_a_fresh_copy():
    src = Simulation(Scene(nx=8, ny=8, dt=0.05, seed=0))
    dst = Simulation(Scene(nx=8, ny=8, dt=0.05, seed=5))
    dst.step(400)  # T1 stamps at step numbers the restored state will step through
    assert dst.t1_count > 0
    stamps = dst.kernel_state.work.touched.copy()
    assert (stamps >= 0).any()
    dst.restore(src)
    assert (dst.kernel_state.work.touched == -1).all()
    copy = src.copy()
    for sim in (dst, copy):
        sim.step(400)
    assert np.array_equal(dst.vertices, copy.vertices)
    assert np.array_equal(dst.t1_events["time"], copy.t1_events["time"])
