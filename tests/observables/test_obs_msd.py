"""MSD with centres unwrapped across the periodic box."""
import numpy as np
import pytest

from vertex_env import Scene, Simulation
from vertex_env.mesh.halfedge import wrap_vertices
from vertex_env.observables import MSDRecorder


def test_rigid_translation_across_the_box_many_times():
    sim = Simulation(Scene(nx=8, ny=8, seed=1))
    rec = MSDRecorder(sim)
    step = np.array([0.41, -0.29])
    n = 400  # 164 and 116 length units: about 19 and 18 box lengths
    for _ in range(n):
        sim.tissue.pos[:] += step
        wrap_vertices(sim.tissue)  # the simulator keeps vertices in the box
        rec.record(sim)
    total = n * step
    assert np.allclose(rec.displacements, total, atol=1e-8)
    assert rec.msd[-1] == pytest.approx(total @ total, rel=1e-10)
    assert np.allclose(rec.msd, (np.arange(n + 1) * np.linalg.norm(step)) ** 2)
    drift_free = MSDRecorder(subtract_drift=True)
    sim2 = Simulation(Scene(nx=8, ny=8, seed=1))
    drift_free.record(sim2)
    sim2.tissue.pos[:] += step
    drift_free.record(sim2)
    assert drift_free.msd[-1] == pytest.approx(0.0, abs=1e-20)


def test_record_spacing_does_not_matter(ordered_run):
    sim = ordered_run.copy()
    fine, coarse = MSDRecorder(sim), MSDRecorder(sim)
    for k in range(10):
        sim.run(0.5)
        fine.record(sim)
        if k % 2 == 1:
            coarse.record(sim)
    assert np.allclose(fine.msd[::2], coarse.msd, rtol=1e-12, atol=1e-14)
    assert np.allclose(fine.times[::2], coarse.times)
    assert fine.msd[-1] > 0
