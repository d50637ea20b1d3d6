"""What the simulator exports imports again: ``vertices``, ``cells()`` and ``box`` of any state a
call leaves (four-fold holds included) give, through ``from_cells``, the same tissue: positions,
cells and forces (with the tensions carried over junction by junction)."""
import numpy as np
from helpers import n_holds

from vertex_env import NumericalInstabilityError, Scene, Simulation


def _carry_tensions(src, dst):
    """Copy each junction's tension to the junction of ``dst`` with the same two vertices."""
    key = {}
    for j in np.flatnonzero(src.junction_alive):
        key[frozenset(src.junctions()[j].tolist())] = src.tensions[j]
    for j in np.flatnonzero(dst.junction_alive):
        dst.tissue.tension[j] = key[frozenset(dst.junctions()[j].tolist())]


def _same_tissue(sim):
    back = Simulation.from_cells(sim.vertices, sim.cells(), sim.box, sim.scene)
    live = sim.vertex_alive
    assert np.array_equal(back.vertex_alive[: len(live)], live)
    assert np.array_equal(back.vertices[: len(live)][live], sim.vertices[live])
    assert [c.tolist() for c in back.cells()] == [c.tolist() for c in sim.cells()]
    _carry_tensions(sim, back)
    f, g = sim.forces()[live], back.forces()[: len(live)][live]
    assert np.max(np.abs(f - g)) <= 1e-12 * max(1.0, np.max(np.abs(f)))
    back.check()


def test_round_trip_over_snapshots_of_strongly_active_scenes():
    snapshots = holds = 0
    for p0, zeta, seed in [(3.6, -0.3, 1), (3.8, -0.4, 2), (3.4, -0.5, 3)]:
        sim = Simulation(Scene(nx=8, ny=8, p0=p0, zeta=zeta, seed=seed, crossings="collapse"))
        try:
            for _ in range(30):
                sim.step(7)  # 7 steps: lands inside holds (3 steps) often
                _same_tissue(sim)
                snapshots += 1
                holds += n_holds(sim) > 0
        except NumericalInstabilityError as err:
            assert "crosses itself" in str(err)
    assert snapshots >= 40 and holds >= 4, (snapshots, holds)
