"""Run specs and presets: record grids that a longer run extends, the paper's sizes and times,
cost estimates from the bench rates. No simulation."""
import json

import numpy as np
import pytest

from vertex_env.reproduce import spec
from vertex_env.reproduce.cli import parse_t_end


def test_log_grid_of_a_longer_run_extends_the_shorter_one():
    short, long = spec.log_grid(4_000_000), spec.log_grid(40_000_000)
    assert np.array_equal(long[:len(short)], short)
    assert len(long) > len(short) and long[-1] <= 40_000_000 and short[-1] <= 4_000_000
    per_decade = np.count_nonzero((long >= 1000) & (long < 10_000))
    assert per_decade == 12


def test_identity_ignores_the_end_time_and_the_digest_does_not():
    a = spec.make_run("A", 0, nx=8, ny=8, p0=3.2, zeta=-0.18, t_end=5.0, snapshot_times=(2, 8))
    b = a.with_t_end(10.0)
    assert a.identity == b.identity and a.digest != b.digest
    assert a.snapshots_due == (200,) and b.snapshots_due == (200, 800)  # 8 waits for a longer run
    # every record step of the short run but its end is a record step of the long one
    assert set(a.record_steps[:-1]) <= set(b.record_steps)
    other = spec.make_run("A", 1, nx=8, ny=8, p0=3.2, zeta=-0.18, t_end=5.0)
    assert other.identity != a.identity


def test_an_end_time_off_the_tracking_grid_is_refused():
    with pytest.raises(ValueError, match="tracking"):
        spec.make_run("A", 0, nx=8, ny=8, p0=3.2, zeta=-0.18, t_end=2.5)
    with pytest.raises(ValueError, match="whole number of steps"):
        spec.make_run("A", 0, nx=8, ny=8, p0=3.2, zeta=-0.18, t_end=5.0, snapshot_times=(0.015,))


def test_paper_preset_has_the_papers_sizes_runs_and_times():
    prof = spec.part_set("paper", "profiles")
    assert len(prof.runs) == 20 and {r.scene["nx"] for r in prof.runs} == {64}
    assert {(r.t_end, r.profile_steps, r.scene["p0"], r.scene["zeta"]) for r in prof.runs} == {
        (1000.0, (100_000,), 3.2, -0.18)}
    assert len({r.scene["seed"] for r in prof.runs}) == 20
    snaps = spec.part_set("paper", "snapshots")
    assert [(r.scene["nx"], r.t_end, r.snapshot_steps) for r in snaps.runs] == [
        (32, 1e4, (100_000, 1_000_000))]
    dyn = spec.part_set("paper", "dynamics")
    assert len(dyn.runs) == 30 and {r.t_end for r in dyn.runs} == {4e4}
    assert dyn.labels == ["A", "B", "C"] and {r.scene["nx"] for r in dyn.runs} == {32}
    # the runs to 4e5 are the same trajectories: --resume --t-end 4e5 extends them
    longer = spec.part_set("paper", "dynamics", t_end=4e5)
    assert [r.identity for r in longer.runs] == [r.identity for r in dyn.runs]
    setc = spec.part_set("paper", "setc")
    assert sorted({(r.scene["p0"], r.scene["zeta"]) for r in setc.runs}) == [
        (3.4, -0.1), (3.5, -0.1), (3.6, -0.1), (3.8, -0.1)]
    zc = spec.part_set("paper", "zetac")
    seeds = {}
    for r in zc.runs:
        seeds.setdefault((r.scene["p0"], r.scene["zeta"]), set()).add(r.scene["seed"])
    assert min(len(s) for s in seeds.values()) >= 3 and {r.scene["nx"] for r in zc.runs} == {32}
    zetas = np.array(sorted({z for _, z in seeds}, reverse=True))
    near = zetas[zetas >= -0.1]
    assert np.allclose(np.diff(near), -0.01) and len(near) == 11  # the fine grid at the onset
    assert np.all(np.diff(zetas[zetas < -0.1]) < -0.01)  # coarser beyond it


def test_cost_estimate_uses_the_bench_rates():
    run = spec.part_set("paper", "dynamics").runs[0]
    # 9,585 steps/s at 32x32 (bench, full physics), 4e6 steps, then what recording adds
    stepping = 4e6 / 9585
    assert stepping < run.core_seconds() < 1.06 * stepping
    big = spec.part_set("paper", "profiles").runs[0]
    assert 1e5 / 2417 < big.core_seconds() < 1.1 * 1e5 / 2417
    # the second half of a run costs half the stepping, and no building
    rest = run.core_seconds(from_step=2_000_000)
    assert rest == pytest.approx(0.5 * stepping, rel=0.05) and rest < 0.5 * run.core_seconds()


def test_set_c_is_flagged_as_a_guess():
    assert "guess" in spec.SET_NOTES["C"]
    assert dict((lab, p0) for lab, p0, _ in spec.FIG2_SETS)["C"] == 3.5


def test_t_end_option():
    assert parse_t_end("4e5", ("dynamics", "setc")) == {"dynamics": 4e5, "setc": 4e5}
    assert parse_t_end("dynamics=4e5", ("dynamics", "setc")) == {"dynamics": 4e5}
    for bad in ("x", "nonsense=4", "dynamics=-1"):
        with pytest.raises(ValueError):
            parse_t_end(bad, ("dynamics",))


def test_every_preset_runs_under_the_scenes_own_crossing_policy():
    """No part sets a crossing policy or a grace: every run takes ``Scene``'s default (the
    crossing repair); a policy given by hand still reaches the scene."""
    from vertex_env import Scene

    default = Scene().crossings
    for preset in spec.PRESETS:
        for part in spec.PARTS:
            rs = spec.part_set(preset, part)
            assert {r.scene["crossings"] for r in rs.runs} == {default}, (preset, part)
            assert "grace" not in rs.description
            assert not set(spec.LEGACY_FIELDS) & set(rs.runs[0].to_dict())
    run = spec.make_run("A", 0, nx=8, ny=8, p0=3.2, zeta=-0.18, t_end=5.0, crossings="raise")
    assert run.scene["crossings"] == "raise"


def test_an_older_specs_grace_fields_are_read_and_ignored():
    """A stored spec of the old paper preset (a grace, stepping under 'allow', scene under
    'collapse') reads; it is another spec than today's, and ``differences`` says how."""
    new = spec.make_run("A", 0, nx=8, ny=8, p0=3.2, zeta=-0.18, t_end=5.0)
    old = json.loads(new.to_json())
    old.update(crossing_grace=20.0, while_crossed="allow", t_end=4.0)
    old["scene"]["crossings"] = "collapse"
    read = spec.RunSpec.from_dict(old)
    assert read.scene["crossings"] == "collapse" and read.identity != new.identity
    assert spec.differences(old, new) == ["crossing_grace: 20.0 -> none",
                                          "scene.crossings: 'collapse' -> 'repair'",
                                          "while_crossed: 'allow' -> none"]
    assert spec.differences(json.loads(new.with_t_end(9.0).to_json()), new) == []
    with pytest.raises(ValueError, match="unknown RunSpec fields"):
        spec.RunSpec.from_dict({**old, "no_such_field": 1})
