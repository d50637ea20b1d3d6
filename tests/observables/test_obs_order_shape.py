"""Nematic order, shape index, elongation, side fractions, T1 counts."""
import numpy as np
import pytest
from helpers import ACTIVE, degrees

from vertex_env import Scene, Simulation
from vertex_env.mesh import hexagonal_lattice
from vertex_env.mesh.build import HEX_SIDE
from vertex_env.observables import (
    elongation,
    mean_shape_index,
    nematic_order,
    shape_index,
    side_fractions,
    t1_count,
    t1_rate,
)


def _stretched(nx, ny, factor):
    vertices, cells, box = hexagonal_lattice(nx, ny)
    scale = np.array([factor, 1.0 / factor])
    return Simulation.from_cells(vertices * scale, cells, box * scale)


@pytest.mark.parametrize("factor", [1.3, 0.8])
def test_aligned_cells_have_order_one(factor):
    sim = _stretched(8, 8, factor)
    assert nematic_order(sim) == pytest.approx(1.0, abs=1e-12)
    kappa = elongation(sim)
    assert np.all(kappa > 0.05) and np.allclose(kappa, kappa[0])


def test_explicit_fields(lattice16):
    nc = len(lattice16.tissue.cell_he)
    assert nematic_order(lattice16, directors=np.full(nc, 0.4)) == pytest.approx(1.0)
    alternating = np.where(np.arange(nc) % 2 == 0, 0.0, np.pi / 2)  # rows of the lattice
    assert -1.0 <= nematic_order(lattice16, directors=alternating) < 0.0
    random = np.random.default_rng(0).uniform(0, np.pi, nc)
    assert abs(nematic_order(lattice16, directors=random)) < 0.15
    no_directors = np.full(nc, np.nan)
    assert np.isnan(nematic_order(lattice16, directors=no_directors))


def test_regular_hexagons():
    sim = Simulation(Scene(nx=8, ny=8, perturbation=0.0))
    assert np.isnan(nematic_order(sim))  # every regular hexagon is director-less
    assert np.allclose(shape_index(sim), 6 * HEX_SIDE)
    assert mean_shape_index(sim) == pytest.approx(6 * HEX_SIDE)
    assert np.allclose(elongation(sim), 0.0)
    f = side_fractions(sim)
    assert f[6] == 1.0 and f.sum() == pytest.approx(1.0)


def test_run_observables(ordered_run):
    sim = ordered_run
    assert nematic_order(sim) > 0.3  # the paper's nematic regime
    assert mean_shape_index(sim) > 3.81
    f = side_fractions(sim)
    assert f.sum() == pytest.approx(1.0) and f[6] < 1.0
    with pytest.raises(ValueError):
        t1_rate(sim, 0.0)


def _merge_times_by_degree(sim, steps):
    """Times of the T1 merges seen from outside the log: a merge leaves a vertex slot
    four-fold that was not four-fold before the step (a vertex changed in a step cannot merge
    again in it), and the T1 phase ends the step, at the time after it."""
    times = []
    held = set(np.flatnonzero(degrees(sim) == 4))
    for _ in range(steps):
        sim.step(1)
        now = set(np.flatnonzero(degrees(sim) == 4))
        times += [sim.t] * len(now - held)
        held = now
    return np.array(times)


def test_t1_count_and_rate_against_an_independent_count():
    # (counting, not simplicity, is tested: a fold that stops the default policy is allowed)
    sim = Simulation(Scene(nx=8, ny=8, seed=4, crossings="allow", **ACTIVE))
    times = _merge_times_by_degree(sim, 1500)
    assert len(times) > 20
    assert t1_count(sim) == len(times)
    assert np.array_equal(np.sort(sim.t1_events["time"]), times)
    dt = sim.scene.dt
    # windows whose start falls half a step before or after a T1: it counts, or it does not
    windows = [1.0, 4.0, 10.0, sim.t] + [sim.t - te + h for te in times[::7]
                                         for h in (dt / 2, -dt / 2)]
    for window in windows:
        expected = np.count_nonzero(times > sim.t - window) / window
        assert t1_rate(sim, window) == pytest.approx(expected, rel=1e-12)
    # a window before any T1 and one reaching back past the start
    assert t1_rate(sim, 2 * sim.t) == pytest.approx(len(times) / (2 * sim.t))
