"""Hard cases stay numerically sound: every run either keeps all invariants, or stops with a
``NumericalInstabilityError`` that names time, step, cells and a remedy and leaves the last
good state intact (checked with ``Simulation.check``)."""
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import vertex_env as ve
from vertex_env.mesh import TopologyError
from vertex_env.mesh.build import hexagonal_lattice
from vertex_env.mesh.simplicity import crossing_cells


def finite_state(sim):
    return (np.all(np.isfinite(sim.tissue.pos)) and np.all(np.isfinite(sim.tensions))
            and np.all(np.isfinite(sim.forces())))


def survive(sim, duration, chunk=5.0):
    """Run ``duration``; return None, or the clean error (after checking the kept state)."""
    end = sim.t + duration
    simple = sim.scene.crossings != "allow"
    try:
        while sim.t < end - 1e-9:
            sim.run(min(chunk, round(end - sim.t, 9)))
            sim.check(simple=simple)
            assert finite_state(sim)
    except ve.NumericalInstabilityError as err:
        if "its geometry fails too" in str(err):
            with pytest.raises(TopologyError, match="geometry"):
                sim.check(simple=False)
            return err
        sim.check(simple=False)  # the kept state is a consistent half-edge tiling
        crossed = crossing_cells(sim.geometry()).tolist()
        if err.reason.startswith("a cell's boundary crosses itself"):
            assert crossed and set(err.cells) == set(crossed)  # named: the crossing cells
        elif crossed:  # the failing call went through crossings: the message says which
            assert f"cells {crossed} cross themselves" in str(err)
        assert finite_state(sim)
        text = str(err)
        assert f"step {err.step}" in text and "Remedy" in text and "cells" in text
        assert err.cells or err.junctions or "T1" in text or "adaptive" in text
        return err
    return None


@pytest.mark.parametrize("changes", [
    dict(zeta=-0.5), dict(p0=3.9, zeta=-0.3), dict(p0=4.2, zeta=-0.3),
    dict(nx=4, ny=4, p0=4.2, zeta=-0.3),
])
def test_runs_that_must_not_blow_up(changes):
    """Strong, fluid scenes: no numerical failure. A cell folding over itself is the one clean
    stop allowed (the default policy; the paper's rules cannot undo every fold)."""
    sim = ve.Simulation(ve.Scene(**{**dict(nx=8, ny=8, p0=3.6), **changes}))
    err = survive(sim, 60.0)
    assert err is None or err.reason.startswith("a cell's boundary crosses itself")
    assert len(sim.t1_events) > 0


@pytest.mark.parametrize("zeta,size", [(-1.0, 8), (-2.0, 8), (0.5, 8), (1.0, 8), (-0.5, 4)])
def test_strong_activity_survives_or_fails_cleanly(zeta, size):
    """(The 4 x 4 box at zeta = -0.5 grows edges near half the box: a T1 there can fail.)"""
    sim = ve.Simulation(ve.Scene(nx=size, ny=size, p0=3.6, zeta=zeta))
    err = survive(sim, 60.0)
    if err is not None:
        assert err.time == sim.t and err.step == sim.steps


def test_strong_contraction_collapses_a_triangle_with_a_clear_message():
    # the policy meant for strongly active scenes (folds collapse) keeps the run in the
    # model's regime until the triangle goes: with 'raise'/'allow' seed 0 inverts another cell
    sim = ve.Simulation(ve.Scene(nx=12, ny=12, p0=3.6, zeta=-2.0, crossings="collapse"))
    err = survive(sim, 100.0)
    assert err is not None
    assert "three-sided cell" in str(err)
    assert sim.geometry().sides[err.cells[0]] == 3


def test_large_tissue_short_run():
    sim = ve.Simulation(ve.Scene(nx=48, ny=48, zeta=-0.3, p0=3.6))
    assert survive(sim, 2.0, chunk=1.0) is None


def test_regular_hexagons_have_no_director_and_do_not_move():
    sim = ve.Simulation(ve.Scene(nx=8, ny=8, perturbation=0.0, zeta=-0.5))
    geom = sim.geometry()
    assert np.all(geom.director == 0.0) and np.all(geom.elongation == 0.0)
    assert np.abs(sim.forces()).max() < 1e-12
    start = sim.tissue.pos.copy()
    sim.run(10.0)
    assert np.abs(sim.tissue.pos - start).max() < 1e-10
    assert np.all(sim.tensions == 0.0) and finite_state(sim)


def test_neighbouring_four_fold_vertices_keep_invariants():
    """The half-edge invariants hold where four-fold vertices meet (a flickering, extensile
    scene: its cells fold, so crossings are allowed and simplicity is not asked here)."""
    sim = ve.Simulation(ve.Scene(nx=8, ny=8, p0=3.6, zeta=0.5, seed=2, crossings="allow"))
    sim.run(5.0)
    seen_neighbours = False
    for _ in range(300):
        try:
            sim.step(1)
        except ve.NumericalInstabilityError:
            sim.check(simple=False)
            break
        sim.check(simple=False)
        held = set(sim.tissue.holds[: sim.tissue.counters[4]].tolist())
        pairs = sim.junctions()[sim.junction_alive]
        if any(a in held and b in held for a, b in pairs):
            seen_neighbours = True
    assert seen_neighbours


def test_t1_across_the_periodic_boundary():
    vertices, cells, box = hexagonal_lattice(6, 6)
    scene = ve.Scene(nx=6, ny=6, zeta=0.0, perturbation=0.0)
    probe = ve.Simulation.from_cells(vertices, cells, box, scene)
    shifts = probe.tissue.he_shift[0::2]
    j = int(np.flatnonzero(np.abs(shifts).sum(axis=1) > 0)[0])  # crosses the boundary
    a, b = probe.junctions()[j]
    edge = vertices[b] + shifts[j] * box - vertices[a]
    vertices = vertices.copy()
    vertices[a] += 0.45 * edge
    vertices[b] -= 0.45 * edge
    sim = ve.Simulation.from_cells(np.mod(vertices, box), cells, box, scene)
    sim.tissue.tension[j] = 2.0  # pulls the short junction shut
    for _ in range(50):
        sim.step(1)
        sim.check()
        if len(sim.topology_events) >= 2:
            break
    events = sim.topology_events
    assert events[0, 1] == 1 and events[0, 7] == j  # merged the boundary-crossing junction
    assert events[1, 1] == 2  # and resolved it
    lost = set(events[0, 3:5].astype(int))
    gained = set(events[0, 5:7].astype(int))
    pairs = {frozenset(p) for p in sim.junction_cells()[sim.junction_alive].tolist()}
    assert frozenset(gained) in pairs and frozenset(lost) not in pairs


@pytest.mark.parametrize("integrator", ["euler", "heun", "rk4"])
def test_too_large_a_step_fails_cleanly(integrator):
    sim = ve.Simulation(ve.Scene(nx=8, ny=8, p0=3.6, zeta=-0.3, dt=2.0, integrator=integrator))
    err = survive(sim, 400.0, chunk=20.0)
    assert err is not None and "dt" in str(err)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000), p0=st.floats(3.0, 4.2), zeta=st.floats(-1.0, 0.5),
       dt=st.sampled_from([0.005, 0.01, 0.02, 0.05]),
       integrator=st.sampled_from(["euler", "heun", "rk4", "adaptive"]),
       size=st.sampled_from([(4, 4), (6, 6), (8, 6)]))
def test_property_any_scene_keeps_invariants_or_fails_cleanly(seed, p0, zeta, dt, integrator, size):
    scene = ve.Scene(nx=size[0], ny=size[1], p0=p0, zeta=zeta, dt=dt, seed=seed,
                     integrator=integrator, tolerance=1e-5)
    survive(ve.Simulation(scene), 10.0, chunk=2.5)


@pytest.mark.slow
def test_long_run_ten_thousand():
    sim = ve.Simulation(ve.Scene(nx=16, ny=16))
    for _ in range(10):
        sim.run(1000.0)
        sim.check()
        assert finite_state(sim)
