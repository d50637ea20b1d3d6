"""Batched replicas give exactly what each simulation gives alone, and isolate a failure."""
import numpy as np

import vertex_env as ve
from vertex_env.batch import SimulationBatch
from vertex_env.mesh.simplicity import crossing_cells


def test_batch_matches_separate_simulations():
    scene = ve.Scene(nx=6, ny=6, p0=3.6, zeta=-0.3)
    batch = SimulationBatch.from_scene(scene, 3)
    batch.run(5.0)
    for b, sim in enumerate(batch.simulations):
        alone = ve.Simulation(scene.replace(seed=scene.seed + b)).run(5.0)
        assert np.array_equal(sim.tissue.pos, alone.tissue.pos)
        assert np.array_equal(sim.tensions, alone.tensions)
        assert len(sim.t1_events) == len(alone.t1_events)
        sim.check()


def test_failing_replica_is_isolated():
    good = ve.Simulation(ve.Scene(nx=6, ny=6, seed=1))
    bad = ve.Simulation(ve.Scene(nx=6, ny=6, seed=2))
    bad.set_zeta(-40.0)  # tears the tissue within a few steps
    batch = SimulationBatch([good, bad])
    status = batch.step(200)
    assert status[0] == 0 and status[1] != 0
    assert 1 in batch.errors and isinstance(batch.errors[1], ve.NumericalInstabilityError)
    assert good.steps == 200 and bad.steps < 200
    bad.check(simple=False)  # the failed replica holds its last good state; if its cells
    # cross (the failing call went through such states), the error says so
    assert "cross themselves" in str(batch.errors[1]) or not len(crossing_cells(bad.geometry()))
    assert list(batch.active) == [True, False]


def test_replicas_whose_t1_log_fills_at_different_steps_each_take_their_own_count(monkeypatch):
    """A replica whose T1 log fills stops early and catches up in the next round; the others
    must not be stepped past their count meanwhile (they were: a start bank's 24x24 states
    ended 187-686 steps past their warm-up)."""
    from vertex_env import Scene, Simulation
    from vertex_env.batch import SimulationBatch

    busy = Scene(nx=8, ny=8, p0=3.2, zeta=-0.3, dt=0.05)  # about 1,000 T1s in 30,000 steps
    calm = busy.replace(zeta=-0.05)  # few: its log never fills
    monkeypatch.setattr(Simulation, "chunk_steps", 10**6)  # one call: the logs fill in it
    n = 30000
    scenes = [busy, busy.replace(seed=1), calm]
    batch = SimulationBatch([Simulation(s) for s in scenes])
    batch.step(n)
    assert not batch.errors
    for scene, sim in zip(scenes, batch.simulations):
        alone = Simulation(scene).step(n)
        assert sim.steps == n
        assert sim.t1_count == alone.t1_count
        np.testing.assert_array_equal(sim.vertices, alone.vertices)
    assert min(s.t1_count for s in batch.simulations[:2]) > 700  # their logs (1,280) filled
