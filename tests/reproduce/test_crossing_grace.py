"""``RunSpec.crossing_grace``: a cell crossing itself for at most the grace is stepped over, a
longer one stops the run, the stretches are kept and survive a checkpoint; a spec without a
grace keeps the digest it had before the field existed. The case: 8x8, p0 = 3.2, zeta = -0.8
(strong activity) under ``crossings="collapse"``: seed 1 crosses at t = 20 for one time unit,
seed 0 at t = 22 for five."""
import json

import numpy as np
import pytest

from vertex_env import NumericalInstabilityError, Scene, Simulation
from vertex_env.reproduce import record, spec

STRONG = dict(nx=8, ny=8, p0=3.2, zeta=-0.8, crossings="collapse")


def _looks(sim, grace, t_end):
    crossings = record.Crossings(grace)
    for s in range(100, int(round(t_end * 100)) + 1, 100):
        crossings.step_to(sim, s)
    return crossings


def test_without_a_grace_the_first_crossing_stops_the_run():
    sim = Simulation(Scene(seed=1, **STRONG))
    with pytest.raises(NumericalInstabilityError, match="crosses itself"):
        _looks(sim, 0.0, 30.0)
    assert sim.t == pytest.approx(20.0) and len(sim.crossing_cells())


def test_a_crossing_shorter_than_the_grace_is_stepped_over_and_kept():
    sim = Simulation(Scene(seed=1, **STRONG))
    crossings = _looks(sim, 5.0, 30.0)
    assert crossings.since is None and len(crossings.stretches) == 1
    start, length = crossings.stretches[0]
    assert start == pytest.approx(20.0) and length == pytest.approx(1.0)
    assert crossings.total == pytest.approx(1.0)
    assert sim.t == pytest.approx(30.0) and not len(sim.crossing_cells())
    sim.check()  # a tiling again


def test_a_crossing_longer_than_the_grace_stops_the_run_and_says_so():
    sim = Simulation(Scene(seed=0, **STRONG))
    with pytest.raises(NumericalInstabilityError, match="persisted from t = 22"):
        _looks(sim, 2.0, 30.0)
    assert sim.t == pytest.approx(25.0)  # seen at 22, 23, 24, 25: more than 2 after 22


def _spec(seed, grace, t_end=30.0):
    return spec.make_run("X", seed, nx=8, ny=8, p0=3.2, zeta=-0.8, t_end=t_end, per_decade=6,
                         crossing_grace=grace)


def test_a_grace_changes_the_identity_but_not_the_base_and_zero_keeps_old_digests():
    plain, graced = _spec(0, 0.0), _spec(0, 5.0)
    assert "crossing_grace" not in plain.to_dict()  # specs written before the field: same digest
    assert graced.identity != plain.identity and graced.base_identity == plain.identity
    assert spec.RunSpec.from_dict(json.loads(graced.to_json())) == graced
    with pytest.raises(ValueError, match="crossing_grace"):
        _spec(0, float("nan"))


def test_a_run_killed_inside_a_crossed_stretch_resumes_to_the_same_result(tmp_path):
    graced = _spec(0, 10.0)
    straight = record.run_one(graced)
    assert straight["status"] == "complete"
    assert [round(a) for a, _ in straight["crossings"]["stretches"]] == [22]
    killed = record.run_one(graced, checkpoint_dir=tmp_path, stop_after_step=2400)
    assert killed["status"] == "interrupted" and killed["crossings"]["since"] == pytest.approx(22.0)
    resumed = record.run_one(graced, checkpoint_dir=tmp_path)
    assert resumed["crossings"] == straight["crossings"]
    for key, value in straight["records"].items():
        assert np.array_equal(value, resumed["records"][key], equal_nan=True), key
