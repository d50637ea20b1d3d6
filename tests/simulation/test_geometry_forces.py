"""Analytic forces against central finite differences of the energy.

Passive scene: F = -grad e_VM. Full scene at frozen tensions: F = -grad (e_VM + sum_j gamma_j l_j),
i.e. ``Simulation.forces()`` is minus the gradient of ``Simulation.energy().total``.
Error measure: max |F - F_fd| / max |F_fd| over all live vertex coordinates, step h = 1e-6.
"""
import numpy as np
import pytest
from helpers import ACTIVE, compact_tiling, degrees, fd_forces, n_holds, relative_error, scene

from vertex_env import Simulation

TOL = 1e-6
H = 1e-6
PASSIVE = ("area", "perimeter")


def _random_tensions(sim, rng, scale=0.3):
    alive = sim.junction_alive
    gamma = rng.uniform(-scale, scale, alive.sum())
    gamma[np.abs(gamma) < 0.02] = 0.05  # all non-zero
    sim.tissue.tension[alive] = gamma
    return gamma


def _fd_error(sim):
    F = sim.forces()
    F_fd = fd_forces(sim, H)
    dead = ~sim.vertex_alive
    assert np.all(F[dead] == 0.0)
    assert np.max(np.abs(F_fd)) > 1e-3, "degenerate test: no force to compare"
    return relative_error(F, F_fd)


@pytest.mark.parametrize("nx,ny,seed", [(6, 6, 0), (8, 8, 3)])
def test_passive_forces_match_fd_on_perturbed_lattice(nx, ny, seed):
    sim = Simulation(scene(nx, ny, p0=3.6, seed=seed, perturbation=0.2, effects=PASSIVE))
    assert sim.energy().line_tension == 0.0
    err = _fd_error(sim)
    print(f"passive FD error {nx}x{ny}: {err:.2e}")
    assert err < TOL


@pytest.mark.parametrize("p0", [3.2, 3.9])
def test_passive_forces_match_fd_both_signs_of_perimeter_tension(p0):
    # p0 below / above the regular-hexagon shape index 3.72: contractile / extensile perimeters
    sim = Simulation(scene(6, 6, p0=p0, seed=5, perturbation=0.2, effects=PASSIVE))
    assert _fd_error(sim) < TOL


def test_area_only_forces_match_fd():
    sim = Simulation(scene(6, 6, seed=2, perturbation=0.2, effects=("area",)))
    assert _fd_error(sim) < TOL


def _energies_from_polygons(sim):
    """e_VM and sum gamma l from the cell polygons and junction list alone (NumPy, minimum
    image between neighbouring vertices; shoelace areas), not from the compiled geometry."""
    box, pos, sc = sim.box, sim.vertices, sim.scene
    passive = 0.0
    for ring in sim.cells():
        d = np.diff(pos[np.append(ring, ring[0])], axis=0)
        d -= box * np.round(d / box)
        pts = np.vstack([[0.0, 0.0], np.cumsum(d, axis=0)[:-1]])
        area = 0.5 * np.sum(pts[:, 0] * np.roll(pts[:, 1], -1) - np.roll(pts[:, 0], -1) * pts[:, 1])
        perimeter = np.sum(np.hypot(d[:, 0], d[:, 1]))
        passive += (area - 1.0) ** 2 + sc.k_p * (perimeter - sc.p0) ** 2
    alive = sim.junction_alive
    ends = sim.junctions()[alive]
    e = pos[ends[:, 1]] - pos[ends[:, 0]]
    e -= box * np.round(e / box)
    line = float(np.sum(sim.tensions[alive] * np.hypot(e[:, 0], e[:, 1])))
    return passive, line


def test_energy_matches_polygons_and_junctions(rng, t1_tissue_with_holds):
    for sim in (Simulation(scene(8, 8, seed=4, perturbation=0.2, **ACTIVE)), t1_tissue_with_holds):
        _random_tensions(sim, rng)
        passive, line = _energies_from_polygons(sim)
        e = sim.energy()
        assert abs(line) > 0.1
        assert e.passive == pytest.approx(passive, rel=1e-12)
        assert e.line_tension == pytest.approx(line, rel=1e-12)
        assert e.total == pytest.approx(passive + line, rel=1e-12)


def test_active_forces_match_fd_at_frozen_tensions_on_perturbed_lattice(rng):
    sim = Simulation(scene(8, 8, seed=4, perturbation=0.2, **ACTIVE))
    _random_tensions(sim, rng)
    assert sim.energy().line_tension != 0.0
    err = _fd_error(sim)
    print(f"active FD error 8x8 perturbed: {err:.2e}")
    assert err < TOL


def test_line_tension_part_alone_matches_fd(rng):
    """The active part: forces(full) - forces(passive) = -grad sum gamma l."""
    sim = Simulation(scene(6, 6, seed=6, perturbation=0.2, **ACTIVE))
    _random_tensions(sim, rng)
    passive = Simulation.from_cells(*compact_tiling(sim), scene(6, 6, effects=PASSIVE, **ACTIVE))
    # same tiling, no T1 yet: slots coincide
    assert np.array_equal(passive.tissue.pos, sim.tissue.pos)
    F_active = sim.forces() - passive.forces()
    fd = fd_forces(sim, H) - fd_forces(passive, H)
    assert relative_error(F_active, fd) < TOL


def test_passive_forces_match_fd_after_many_t1(t1_tissue_without_holds):
    sim = t1_tissue_without_holds
    assert len(sim.t1_events) >= 30 and n_holds(sim) == 0
    p = Simulation.from_cells(*compact_tiling(sim), scene(8, 8, effects=PASSIVE, **ACTIVE))
    err = _fd_error(p)
    print(f"passive FD error post-T1: {err:.2e}")
    assert err < TOL


def test_active_forces_match_fd_after_many_t1(t1_tissue_without_holds, rng):
    sim = t1_tissue_without_holds
    assert len(sim.t1_events) >= 30 and n_holds(sim) == 0
    assert np.any(sim.tensions != 0.0)  # the tensions the dynamics built up
    err = _fd_error(sim)
    _random_tensions(sim, rng)
    err2 = _fd_error(sim)
    print(f"active FD error post-T1: {err:.2e} (evolved tensions), {err2:.2e} (random)")
    assert err < TOL and err2 < TOL


def test_active_forces_match_fd_with_four_fold_vertices_held(t1_tissue_with_holds, rng):
    sim = t1_tissue_with_holds
    assert n_holds(sim) > 0 and np.all(np.isin(degrees(sim)[sim.vertex_alive], (3, 4)))
    _random_tensions(sim, rng)
    err = _fd_error(sim)
    print(f"active FD error with {n_holds(sim)} four-fold vertices: {err:.2e}")
    assert err < TOL
    # the four-fold vertices themselves
    four = np.flatnonzero(degrees(sim) == 4)
    F = sim.forces()
    F_fd = fd_forces(sim, H)
    assert np.max(np.abs(F[four] - F_fd[four])) < TOL * np.max(np.abs(F_fd))


def test_energy_is_the_documented_sum():
    """e_VM = sum (a-1)^2 + k_p (p-p0)^2 and the line part sum gamma l, from geometry."""
    sim = Simulation(scene(6, 6, seed=1, perturbation=0.2, **ACTIVE))
    rng = np.random.default_rng(0)
    _random_tensions(sim, rng)
    g = sim.geometry()
    area, perim = np.array(g.area), np.array(g.perimeter)
    length = np.array(g.length)
    expected = np.sum((area - 1) ** 2) + 0.02 * np.sum((perim - 3.6) ** 2)
    e = sim.energy()
    assert e.passive == pytest.approx(expected, rel=1e-12)
    alive = sim.junction_alive
    assert e.line_tension == pytest.approx(np.sum(sim.tensions[alive] * length[alive]), rel=1e-12)
    assert abs(area.sum() - np.prod(sim.box)) < 1e-9 * np.prod(sim.box)
    # shoelace / perimeter from the CCW vertex lists, independently of the kernels
    box = sim.box
    for c, ring in enumerate(sim.cells()):
        p = sim.tissue.pos[ring]
        d = p[np.r_[1:len(p), 0]] - p
        d -= np.round(d / box) * box
        q = np.vstack([np.zeros(2), np.cumsum(d, axis=0)[:-1]])
        a = 0.5 * np.sum(q[:, 0] * np.roll(q[:, 1], -1) - np.roll(q[:, 0], -1) * q[:, 1])
        assert a == pytest.approx(area[c], rel=1e-12)
        assert np.sum(np.linalg.norm(d, axis=1)) == pytest.approx(perim[c], rel=1e-12)


def test_passive_forces_vanish_on_regular_lattice_of_unit_cells():
    """Regular hexagons of area 1: area forces vanish; a force-balanced lattice by symmetry."""
    sim = Simulation(scene(6, 6, perturbation=0.0, effects=PASSIVE))
    F = sim.forces()
    assert np.max(np.abs(F)) < 1e-12
    e = sim.energy()
    s = np.sqrt(2 / (3 * np.sqrt(3)))
    assert e.passive == pytest.approx(36 * 0.02 * (6 * s - 3.2) ** 2, rel=1e-12)
