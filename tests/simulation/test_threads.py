"""Threaded passes over one tissue (``Scene(threads=2)``) give the serial run's bits exactly."""
import numpy as np
import pytest

import vertex_env as ve
from vertex_env.batch import SimulationBatch
from vertex_env.geometry import build_cell_table


def _pair(**scene):
    serial = ve.Simulation(ve.Scene(**scene))
    threaded = ve.Simulation(ve.Scene(threads=2, **scene))
    return serial, threaded


def _same(a, b):
    assert np.array_equal(a.tissue.pos, b.tissue.pos)
    assert np.array_equal(a.tensions, b.tensions)
    assert np.array_equal(a.forces(), b.forces())
    assert a.t == b.t and a.steps == b.steps
    assert len(a.t1_events) == len(b.t1_events)


@pytest.mark.parametrize("scene", [
    dict(nx=12, ny=12, p0=3.6, zeta=-0.3, seed=3),                      # active, many T1s
    dict(nx=8, ny=8, p0=3.9, zeta=0.0, seed=1, effects=("area", "perimeter", "t1")),  # passive
    dict(nx=8, ny=8, zeta=-0.3, seed=2, effects=("area", "perimeter", "shape_tension"),
         crossings="allow"),  # no T1 (so nothing undoes a fold: crossings allowed)
    dict(nx=8, ny=8, p0=3.6, zeta=-0.3, seed=4, integrator="heun"),
    dict(nx=6, ny=6, p0=3.6, zeta=-0.3, seed=6, integrator="rk4"),
    dict(nx=6, ny=6, p0=3.6, zeta=-0.3, seed=7, integrator="adaptive", dt=0.05, tolerance=1e-5),
])
def test_threaded_run_is_bit_identical(scene):
    serial, threaded = _pair(**scene)
    for _ in range(3):  # several calls: threads are set and restored around each
        serial.run(5.0)
        threaded.run(5.0)
        _same(serial, threaded)
    threaded.check(simple=threaded.scene.crossings != "allow")
    assert np.any(threaded.kernel_state.work.half_force != 0)  # the threaded pushes ran
    assert serial.kernel_state.work.half_force.size == 0
    if "t1" in serial.scene.effects and scene.get("p0") == 3.6:
        assert len(serial.t1_events) > 20  # the comparison went through T1s and holds


def test_vertex_table_follows_every_t1():
    sim = ve.Simulation(ve.Scene(nx=10, ny=10, p0=3.6, zeta=-0.3, seed=5, threads=2))
    for _ in range(10):
        sim.run(2.0)
        k = sim.kernel_state
        live = k.tissue.vertex_he >= 0  # a merged-away vertex's row is never read
        kept = k.geometry.vertex_fans[live].copy()
        build_cell_table(k.tissue, k.geometry)
        assert np.array_equal(kept, k.geometry.vertex_fans[live])
    assert len(sim.t1_events) > 10
    k = sim.kernel_state
    degrees = (k.geometry.vertex_fans >= 0).sum(axis=1)[k.tissue.vertex_he >= 0]
    assert set(np.unique(degrees)) <= {3, 4}


def test_threaded_failure_names_the_same_offender():
    errors = []
    for threads in (1, 2):
        sim = ve.Simulation(ve.Scene(nx=6, ny=6, seed=2, threads=threads))
        sim.set_zeta(-40.0)  # tears the tissue within a few steps
        with pytest.raises(ve.NumericalInstabilityError) as info:
            sim.step(200)
        errors.append((str(info.value), sim.steps, sim.tissue.pos.copy()))
        sim.check(simple=False)  # the last good state: its cells may cross (the error says)
    assert errors[0][0] == errors[1][0] and errors[0][1] == errors[1][1]
    assert np.array_equal(errors[0][2], errors[1][2])


def test_batch_of_threaded_scenes_matches_serial_runs():
    """A batch gives its threads to the replicas (each runs the serial passes); the same
    threaded scenes then continue alone on their own threaded passes. Both legs must give the
    serial run's bits, and each leg must have run the path it claims."""
    scene = ve.Scene(nx=6, ny=6, p0=3.6, zeta=-0.3, threads=2)
    batch = SimulationBatch.from_scene(scene, 2)
    batch.run(1.5)
    pushes = [s.kernel_state.work.half_force for s in batch.simulations]
    assert all(p.size > 0 and not np.any(p) for p in pushes)  # the batch ran serial passes
    for b, sim in enumerate(batch.simulations):
        sim.run(1.5)
        assert np.any(pushes[b] != 0)  # alone, the threaded pushes ran
        alone = ve.Simulation(scene.replace(seed=scene.seed + b, threads=1)).run(3.0)
        assert alone.kernel_state.work.half_force.size == 0
        assert len(alone.t1_events) > 0
        _same(sim, alone)


def test_threads_is_validated_and_saved(tmp_path):
    with pytest.raises(ve.SceneError, match="threads"):
        ve.Scene(threads=0)
    sim = ve.Simulation(ve.Scene(nx=6, ny=6, threads=2)).run(1.0)
    sim.save(tmp_path / "run.npz")
    loaded = ve.Simulation.load(tmp_path / "run.npz")
    assert loaded.scene.threads == 2
    _same(loaded.run(1.0), sim.run(1.0))
