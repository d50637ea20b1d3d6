"""Long runs through the public API: invariants under many T1s, determinism (seed, chunking,
copies), passive gradient flow at zeta = 0, and effects that are off costing nothing."""
import time

import numpy as np
import pytest
from helpers import (
    ACTIVE,
    assert_same_state,
    compact_tiling,
    degrees,
    importable,
    n_events,
    n_holds,
    scene,
    step_until,
)

from vertex_env import Simulation, TopologyError


# ---------------------------------------------------------------------------- invariants
def test_invariants_hold_through_thousands_of_steps_with_many_t1():
    sim = Simulation(scene(12, 12, seed=0, **ACTIVE))
    sim.check()
    held_seen = 0
    t0 = time.perf_counter()
    for _ in range(30):
        sim.step(100)
        sim.check()
        held_seen += n_holds(sim) > 0
    n_t1 = len(sim.t1_events)
    print(f"12x12, 3000 steps: {n_t1} T1s, {held_seen}/30 checks with four-fold vertices held, "
          f"{time.perf_counter() - t0:.2f} s")
    assert sim.steps == 3000 and sim.t == pytest.approx(30.0, abs=1e-9)
    assert n_t1 > 100
    ev = sim.topology_events
    merges, resolves = np.sum(ev[:, 1] == 1), np.sum(ev[:, 1] == 2)
    assert merges == n_t1 and merges - resolves == n_holds(sim)
    assert held_seen > 0  # some checks ran while four-fold vertices were held
    # every cell took part in the rearrangements; side counts moved away from all-six
    sides = np.array([len(c) for c in sim.cells()])
    assert np.any(sides != 6) and sides.sum() == 6 * len(sides) - 2 * n_holds(sim)


@pytest.mark.slow
def test_invariants_hold_on_a_paper_sized_tissue():
    sim = Simulation(scene(32, 32, seed=5, **ACTIVE))
    for _ in range(20):
        sim.step(1000)
        sim.check()
    assert len(sim.t1_events) > 1000


def test_invariants_right_after_every_merge_and_every_resolution():
    sim = Simulation(scene(8, 8, seed=2, **ACTIVE))
    merges = resolves = both = 0
    for _ in range(3000):
        n0 = n_events(sim)
        sim.step(1)
        new = sim.topology_events[n0:]
        if len(new):
            sim.check()
            kinds = set(new[:, 1].astype(int))
            merges += 1 in kinds
            resolves += 2 in kinds
            both += kinds == {1, 2}
            # a merge leaves its vertex four-fold and its junction slot dead; a resolution
            # leaves its vertex three-fold and a live junction between the gained cells
            deg = degrees(sim)
            JC, J, alive = sim.junction_cells(), sim.junctions(), sim.junction_alive
            rings = sim.cells()
            for row in new:
                v, k = int(row[2]), int(row[7])
                lost, gained = set(row[3:5].astype(int)), set(row[5:7].astype(int))
                if row[1] == 1:
                    assert deg[v] == 4 and not alive[k]
                    assert all(v in rings[c] for c in lost | gained)
                else:
                    assert deg[v] == 3 and alive[k] and v in J[k]
                    assert set(JC[k]) == gained
        if merges >= 25 and resolves >= 25:
            break
    print(f"checked after {merges} merge steps, {resolves} resolution steps ({both} with both)")
    assert merges >= 25 and resolves >= 25


def test_check_detects_broken_invariants():
    """``check`` is what the invariant tests rely on: it must fail on broken states."""
    base = Simulation(scene(6, 6, seed=1, **ACTIVE))
    base.check()

    def broken(mutate):
        sim = base.copy()
        mutate(sim.tissue)
        with pytest.raises(TopologyError):
            sim.check()

    def swap_next(t):
        t.he_next[[0, 2]] = t.he_next[[2, 0]]

    def bad_twin_shift(t):
        t.he_shift[0, 0] += 1

    def orphan_vertex(t):
        t.vertex_he[3] = -1

    def inverted_cell(t):
        ring = np.unique(t.he_origin[t.he_cell == 0])
        centre = t.pos[ring].mean(axis=0)
        t.pos[ring, 0] = 2 * centre[0] - t.pos[ring, 0]  # mirror cell 0: now clockwise

    def dead_slot_in_use(t):
        t.junction_alive[4] = 0

    def same_cell_both_sides(t):
        t.he_cell[1] = t.he_cell[0]

    for m in (swap_next, bad_twin_shift, orphan_vertex, dead_slot_in_use, same_cell_both_sides,
              inverted_cell):
        broken(m)


# ---------------------------------------------------------------------------- determinism
def test_same_seed_gives_bit_identical_runs():
    a = Simulation(scene(8, 8, seed=4, **ACTIVE))
    b = Simulation(scene(8, 8, seed=4, **ACTIVE))
    a.step(2000)
    b.step(2000)
    assert len(a.t1_events) > 10
    assert np.array_equal(a.tissue.pos, b.tissue.pos)
    assert np.array_equal(a.tissue.tension, b.tissue.tension)
    assert_same_state(a, b)
    c = Simulation(scene(8, 8, seed=5, **ACTIVE))
    c.step(2000)
    assert not np.array_equal(a.tissue.pos, c.tissue.pos)


@pytest.mark.parametrize("chunk", [1, 7, 333])
def test_chunking_does_not_change_the_trajectory(chunk):
    ref = Simulation(scene(8, 8, seed=6, **ACTIVE))
    ref.step(1500)
    sim = Simulation(scene(8, 8, seed=6, **ACTIVE))
    sim.chunk_steps = chunk
    sim.step(1500)
    assert len(ref.t1_events) > 10
    assert_same_state(ref, sim)


def test_run_in_pieces_equals_one_run():
    one = Simulation(scene(8, 8, seed=7, **ACTIVE)).run(15.0)
    two = Simulation(scene(8, 8, seed=7, **ACTIVE))
    two.run(7.5)
    two.run(7.5)
    many = Simulation(scene(8, 8, seed=7, **ACTIVE))
    for n in (1, 2, 3, 494, 500, 500):
        many.step(n)
    assert one.steps == 1500 and len(one.t1_events) > 10
    assert_same_state(one, two)
    assert_same_state(one, many)


def test_a_copy_continues_identically():
    sim = Simulation(scene(8, 8, seed=8, **ACTIVE))
    step_until(sim, lambda s: n_holds(s) > 0 and len(s.t1_events) > 5, 5000)
    twin = sim.copy()
    assert_same_state(sim, twin)
    sim.step(1000)
    twin.step(1000)
    assert_same_state(sim, twin)


def test_run_rejects_fractional_durations():
    sim = Simulation(scene(4, 4))
    with pytest.raises(ValueError):
        sim.run(0.015)
    with pytest.raises(ValueError):
        sim.step(-1)
    assert sim.steps == 0


# ---------------------------------------------------------------------------- zeta = 0
def _assert_monotone(sim, steps):
    energies, events = [sim.energy().total], [n_events(sim)]
    assert sim.energy().line_tension == 0.0
    for _ in range(steps):
        sim.step(1)
        energies.append(sim.energy().total)
        events.append(n_events(sim))
    E, ev = np.array(energies), np.array(events)
    quiet = ev[1:] == ev[:-1]  # no merge or resolution in that step
    rise = E[1:] - E[:-1]
    tol = 1e-12 * np.abs(E[:-1])
    assert np.all(rise[quiet] <= tol[quiet]), f"energy rose by {rise[quiet].max():.3e}"
    assert np.all(sim.tensions == 0.0)
    return E, ev


@pytest.mark.parametrize("p0", [3.2, 3.8])
def test_zeta_zero_is_gradient_flow_from_the_lattice(p0):
    sim = Simulation(scene(8, 8, seed=9, p0=p0, zeta=0.0, perturbation=0.2))
    E, _ = _assert_monotone(sim, 1500)
    assert E[-1] < E[0]


@pytest.mark.parametrize("p0", [3.2, 3.8])
def test_zeta_zero_is_gradient_flow_between_t1s(p0):
    """From a rearranged tissue (taken from an active run) the passive relaxation goes through
    T1s; energy still never rises in any step without a topology event."""
    src = Simulation(scene(8, 8, seed=2, **ACTIVE))
    step_until(src, lambda s: len(s.t1_events) >= 60 and importable(s), 20000)
    sim = Simulation.from_cells(*compact_tiling(src), scene(8, 8, p0=p0, zeta=0.0))
    E, ev = _assert_monotone(sim, 2000)
    print(f"p0={p0}: {ev[-1]} topology events during the passive relaxation")
    assert ev[-1] >= 2  # at least one T1 happened on the way
    assert E[-1] < 0.5 * E[0]


# ---------------------------------------------------------------------------- effects
def test_scene_without_shape_tension_never_computes_directors():
    sim = Simulation(scene(6, 6, effects=("area", "perimeter", "t1"), **ACTIVE))
    sim.step(500)
    sim.forces()
    calls = sim.effect_calls
    assert calls["directors"] == 0 and calls["shape_tension"] == 0
    assert calls["area"] >= 500 and calls["perimeter"] >= 500 and calls["t1"] == 500
    assert np.all(sim.tensions == 0.0)


def test_scene_without_t1_never_scans_junctions():
    sim = Simulation(scene(6, 6, effects=("area", "perimeter", "shape_tension"), **ACTIVE))
    sim.step(500)
    calls = sim.effect_calls
    assert calls["t1"] == 0 and len(sim.topology_events) == 0
    assert calls["shape_tension"] == 500 and calls["directors"] >= 500


def test_full_scene_counts_every_effect_each_step():
    sim = Simulation(scene(6, 6, **ACTIVE))
    sim.step(200)
    calls = sim.effect_calls
    assert calls["t1"] == 200
    assert all(calls[k] >= 200 for k in ("area", "perimeter", "shape_tension", "directors"))


def test_area_only_scene_skips_perimeter():
    sim = Simulation(scene(6, 6, effects=("area",), **ACTIVE))
    sim.step(100)
    calls = sim.effect_calls
    assert calls["area"] >= 100
    assert calls["perimeter"] == calls["shape_tension"] == calls["directors"] == calls["t1"] == 0


# ---------------------------------------------------------------------------- activity
def test_per_cell_zeta_enters_target_tensions():
    sim = Simulation(scene(6, 6, seed=3, **ACTIVE))
    sim.set_zeta(0.0)
    assert np.all(sim.tension_rates() == 0.0)  # tensions 0 and no activity: nothing moves them
    zeta = np.zeros(36)
    zeta[7] = -0.3
    sim.set_zeta(zeta)
    rate = sim.tension_rates()
    JC = sim.junction_cells()
    touches = np.any(JC == 7, axis=1) & sim.junction_alive
    assert np.all(rate[~touches] == 0.0) and np.all(rate[touches] != 0.0)
    with pytest.raises(ValueError):
        sim.set_zeta(np.zeros(5))
    with pytest.raises(ValueError):
        sim.set_zeta(np.nan)


# ---------------------------------------------------------------------------- instability
def test_instability_raises_and_keeps_the_last_good_state():
    from vertex_env import NumericalInstabilityError

    sc = scene(6, 6, seed=1, dt=0.5, **ACTIVE)  # far too large a step: a cell inverts
    sim = Simulation(sc)
    with pytest.raises(NumericalInstabilityError) as info:
        sim.step(2000)
    e = info.value
    assert e.step == sim.steps and e.time == pytest.approx(sim.t) and 0 < e.step < 2000
    assert len(e.cells) > 0 and "dt" in str(e)
    sim.check(simple=False)  # a valid tiling, not the broken one (its cells may cross: the
    # call went through such states; the message then names them). The reference run may
    # stop on such a crossing at the end of its one call: it keeps that state, which is the one
    ref = Simulation(sc)
    try:
        ref.step(e.step)
    except NumericalInstabilityError as end:
        assert "crosses itself" in str(end) and ref.steps == e.step
    assert np.allclose(sim.vertices, ref.vertices, rtol=0, atol=1e-12)
    assert np.allclose(sim.tensions, ref.tensions, rtol=0, atol=1e-15)
