"""The exact fine-grained charge sums to zero on the torus; the paper's finder need not."""
import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from vertex_env import Scene, Simulation
from vertex_env.mesh.halfedge import COUNTER_HOLDS
from vertex_env.observables import defect_table, fine_charges, ring_charges, tables_for

_SIMS = {}


def _sim(n, seed):
    key = (n, seed)
    if key not in _SIMS:
        _SIMS[key] = Simulation(Scene(nx=n, ny=n, seed=seed, perturbation=0.2))
    return _SIMS[key]


def _field(rng, nc, style, nan_fraction):
    if style == "uniform":
        psi = rng.uniform(-np.pi, np.pi, nc)
    elif style == "ties":  # multiples of pi/4: differences of exactly +-pi/2 occur
        psi = rng.integers(-4, 5, nc) * (np.pi / 4)
    else:  # smooth plus noise
        psi = np.cumsum(rng.normal(0, 0.6, nc))
    psi[rng.random(nc) < nan_fraction] = np.nan
    return psi


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(n=st.sampled_from([8, 10, 12]), seed=st.integers(0, 3), field_seed=st.integers(0, 2**31),
       style=st.sampled_from(["uniform", "ties", "smooth"]),
       nan_fraction=st.sampled_from([0.0, 0.05, 0.5]))
def test_fine_charges_sum_to_zero(n, seed, field_seed, style, nan_fraction):
    sim = _sim(n, seed)
    rng = np.random.default_rng(field_seed)
    q = fine_charges(sim, directors=_field(rng, len(sim.tissue.cell_he), style, nan_fraction))
    assert q.sum() == 0.0
    assert set(np.unique(q)) <= {-0.5, 0.0, 0.5}  # three-cell loops
    assert np.all(q[~sim.vertex_alive] == 0)


def test_fine_charges_with_a_four_fold_vertex():
    sim = Simulation(Scene(nx=12, ny=12, p0=3.2, zeta=-0.18))
    sim.run(5)
    while sim.tissue.counters[COUNTER_HOLDS] == 0:
        sim.step(1)
    tab = tables_for(sim.tissue)
    assert np.any(tab.vert_deg == 4)
    rng = np.random.default_rng(0)
    for _ in range(20):
        psi = rng.uniform(0, np.pi, len(sim.tissue.cell_he))
        q = fine_charges(sim, directors=psi)
        assert q.sum() == 0.0
        assert np.all(q[~sim.vertex_alive] == 0)
    assert fine_charges(sim).sum() == 0.0
    assert np.all(ring_charges(sim)[~sim.vertex_alive] == 0)


def test_fine_charges_of_a_run(ordered_run):
    q = fine_charges(ordered_run)
    assert q.sum() == 0.0 and np.any(q != 0)


def test_paper_charges_are_half_integers(ordered_run):
    table = defect_table(ordered_run)
    assert np.all(table["charge"] != 0)
    assert np.all(2 * table["charge"] == np.round(2 * table["charge"]))
    assert np.any((table["charge"] == 1.0) & (table["kind"] == 1))  # a +1 vortex
