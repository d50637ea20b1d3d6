"""``RunSpec.crossing_grace``: a cell crossing itself for at most the grace is stepped over, a
longer one stops the run, the stretches are kept and survive a checkpoint; a spec without a
grace keeps the digest it had before the field existed. The case: 8x8, p0 = 3.2, zeta = -0.8
(strong activity) under ``crossings="collapse"``: seed 1 crosses at t = 20 for one time unit,
seed 0 at t = 22 for five."""
import dataclasses
import json

import numpy as np
import pytest

from vertex_env import NumericalInstabilityError, Scene, Simulation
from vertex_env.reproduce import record, spec

STRONG = dict(nx=8, ny=8, p0=3.2, zeta=-0.8, crossings="collapse")


def _looks(seed, grace, t_end, while_crossed=""):
    """Step the strong case to ``t_end``, a look every time unit; the ``Crossings`` (its
    ``sim``: the simulation it left, also when it raised)."""
    crossings = record.Crossings(grace, while_crossed=while_crossed)
    sim = Simulation(Scene(seed=seed, **STRONG))
    for s in range(100, int(round(t_end * 100)) + 1, 100):
        sim = crossings.step_to(sim, s, "collapse")
    return crossings


def test_without_a_grace_the_first_crossing_stops_the_run():
    crossings = record.Crossings(0.0)
    with pytest.raises(NumericalInstabilityError, match="crosses itself"):
        sim = Simulation(Scene(seed=1, **STRONG))
        for s in range(100, 3001, 100):
            sim = crossings.step_to(sim, s, "collapse")
    assert crossings.sim.t == pytest.approx(20.0) and len(crossings.sim.crossing_cells())


def test_a_crossing_shorter_than_the_grace_is_stepped_over_and_kept():
    crossings = _looks(1, 5.0, 30.0)
    assert crossings.since is None and len(crossings.stretches) == 1
    start, length = crossings.stretches[0]
    assert start == pytest.approx(20.0) and length == pytest.approx(1.0)
    assert crossings.total == pytest.approx(1.0)
    sim = crossings.sim
    assert sim.t == pytest.approx(30.0) and not len(sim.crossing_cells())
    sim.check()  # a tiling again
    assert sim.scene.crossings == "collapse"


def test_a_crossing_longer_than_the_grace_stops_the_run_and_says_so():
    crossings = record.Crossings(2.0)
    sim = Simulation(Scene(seed=0, **STRONG))
    with pytest.raises(NumericalInstabilityError, match="persisted from t = 22"):
        for s in range(100, 3001, 100):
            sim = crossings.step_to(sim, s, "collapse")
    assert crossings.sim.t == pytest.approx(25.0)  # seen at 22, 23, 24, 25: more than 2 after 22


def test_while_crossed_steps_under_allow_and_returns_to_the_scene_policy():
    """Seed 0 crosses at t = 22 for 5 time units under the collapse pass; stepped under 'allow'
    while crossed the stretch differs, and once it closes the run is back under 'collapse'."""
    under_collapse = _looks(0, 10.0, 30.0)
    crossings = _looks(0, 10.0, 30.0, while_crossed="allow")
    assert crossings.stretches and crossings.stretches[0][0] == pytest.approx(22.0)
    assert crossings.stretches != under_collapse.stretches  # 4 time units against 5
    assert crossings.since is None and crossings.sim.scene.crossings == "collapse"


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
    with pytest.raises(ValueError, match="needs a crossing_grace"):
        spec.make_run("X", 0, nx=8, ny=8, p0=3.2, zeta=-0.8, t_end=30.0, while_crossed="allow")
    allowing = spec.make_run("X", 0, nx=8, ny=8, p0=3.2, zeta=-0.8, t_end=30.0, per_decade=6,
                             crossing_grace=5.0, while_crossed="allow")
    assert allowing.identity != graced.identity and allowing.base_identity == plain.identity


@pytest.mark.parametrize("while_crossed", ["", "allow"])
def test_a_run_killed_inside_a_crossed_stretch_resumes_to_the_same_result(tmp_path,
                                                                          while_crossed):
    """Killed at t = 24, inside the stretch from t = 22 (under 'allow' the checkpoint holds the
    simulation under that policy): resumed, the same stretches and records."""
    graced = dataclasses.replace(_spec(0, 10.0), while_crossed=while_crossed)
    straight = record.run_one(graced)
    assert straight["status"] == "complete"
    assert [round(a) for a, _ in straight["crossings"]["stretches"]] == [22]
    killed = record.run_one(graced, checkpoint_dir=tmp_path, stop_after_step=2400)
    assert killed["status"] == "interrupted" and killed["crossings"]["since"] == pytest.approx(22.0)
    resumed = record.run_one(graced, checkpoint_dir=tmp_path)
    assert resumed["crossings"] == straight["crossings"]
    for key, value in straight["records"].items():
        assert np.array_equal(value, resumed["records"][key], equal_nan=True), key


def test_one_grace_for_every_part_of_the_paper_preset():
    """The paper preset's rule for crossings is one rule: every part steps over a crossing for
    PAPER_GRACE under "allow"; the other presets stop at the first one."""
    from vertex_env.reproduce.spec import PAPER_GRACE, PRESETS

    for name, part in PRESETS["paper"]["parts"].items():
        assert (part.crossing_grace, part.while_crossed) == (PAPER_GRACE, "allow"), name
    for preset in ("quick", "tiny"):
        assert all(p.crossing_grace == 0 for p in PRESETS[preset]["parts"].values())


def test_caption_puts_stops_and_stretches_in_one_parenthesis(monkeypatch):
    """A part with both stopped and graced runs says both in one note, each count once."""
    from vertex_env.reproduce import figures

    base = dict(part="zetac", preset="paper", size=32, n_runs=210, t_end="3000",
                core_hours=2.6, command="vertex-env reproduce --paper --only zetac",
                crossing_grace=20.0, crossed_time=138.0)
    monkeypatch.setattr(figures, "provenance",
                        lambda path: {**base, "n_stopped": 8, "n_crossed": 8})
    assert ("210 runs (8 stopped early on a crossing; 8 went on past crossed cells within a "
            "grace of 20: 138 time units in all) to t = 3000") in figures.caption_line("x.h5")
    monkeypatch.setattr(figures, "provenance",
                        lambda path: {**base, "n_stopped": 0, "n_crossed": 0})
    assert "32x32, 210 runs to t = 3000;" in figures.caption_line("x.h5")
