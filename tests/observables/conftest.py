"""Shared tissues for the observables tests."""
import pytest

from vertex_env import Scene, Simulation


@pytest.fixture(scope="session")
def lattice16():
    """A perturbed 16x16 lattice (the simulator's own initial condition)."""
    return Simulation(Scene(nx=16, ny=16, seed=3))


@pytest.fixture(scope="session")
def ordered_run():
    """The paper's nematic regime on a small tissue: 16x16, p0 = 3.2, zeta = -0.18, t = 200."""
    sim = Simulation(Scene(nx=16, ny=16, p0=3.2, zeta=-0.18))
    sim.run(200)
    return sim
