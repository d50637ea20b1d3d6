"""Measured convergence orders of the fixed-step schemes and the adaptive scheme's tolerance.

The window is smooth: an affinely stretched hexagonal tissue (every cell clearly elongated,
kappa > 0.3, so no director can flip) with the coupling on and no T1. Near-isotropic cells make
the active right-hand side non-smooth (a director jumps by 90 degrees when a cell passes through
isotropy), which lowers every scheme to order ~1; that is the model, not the integrators.
"""
import numpy as np
import pytest

import vertex_env as ve
from vertex_env.mesh.build import hexagonal_lattice

EFFECTS = ("area", "perimeter", "shape_tension")


@pytest.fixture(scope="module")
def stretched():
    vertices, cells, box = hexagonal_lattice(6, 6)
    stretch = np.array([1.3, 1 / 1.3])
    rng = np.random.default_rng(1)
    vertices = vertices * stretch + rng.uniform(-0.03, 0.03, vertices.shape)
    return vertices, cells, box * stretch


def run(tiling, integrator, dt, duration=1.0, **extra):
    vertices, cells, box = tiling
    scene = ve.Scene(nx=6, ny=6, p0=3.2, zeta=-0.3, dt=dt, integrator=integrator,
                     effects=EFFECTS, **extra)
    sim = ve.Simulation.from_cells(vertices, cells, box, scene)
    sim.run(duration)
    assert sim.geometry().elongation.min() > 0.3  # still a smooth window
    return sim


def distance(a, b):
    d = a.tissue.pos - b.tissue.pos
    d -= np.round(d / a.box) * a.box
    return max(np.abs(d).max(), np.abs(a.tensions - b.tensions).max())


@pytest.fixture(scope="module")
def reference(stretched):
    return run(stretched, "rk4", 0.002)


@pytest.mark.parametrize("integrator, order", [("euler", 1), ("heun", 2), ("rk4", 4)])
def test_convergence_order(stretched, reference, integrator, order):
    dts = [0.1, 0.05, 0.025]
    errors = [distance(run(stretched, integrator, dt), reference) for dt in dts]
    measured = np.polyfit(np.log(dts), np.log(errors), 1)[0]
    assert abs(measured - order) < 0.3, (errors, measured)


@pytest.mark.parametrize("tolerance", [1e-5, 1e-7])
def test_adaptive_meets_tolerance(stretched, reference, tolerance):
    sim = run(stretched, "adaptive", 0.1, tolerance=tolerance)
    assert sim.t == pytest.approx(1.0, abs=1e-12)
    assert distance(sim, reference) < 10 * tolerance
    looser = run(stretched, "adaptive", 0.1, tolerance=tolerance * 100)
    assert looser.steps < sim.steps  # error control really changes the step


def test_adaptive_resumes_bit_identically(stretched, tmp_path):
    vertices, cells, box = stretched
    scene = ve.Scene(nx=6, ny=6, dt=0.1, integrator="adaptive", tolerance=1e-6, effects=EFFECTS)
    a = ve.Simulation.from_cells(vertices, cells, box, scene).run(0.5)
    b = ve.Simulation.load(a.save(tmp_path / "mid.npz"))
    a.run(0.5)
    b.run(0.5)
    assert np.array_equal(a.tissue.pos, b.tissue.pos)
    assert np.array_equal(a.tensions, b.tensions)
