"""The accuracy-cost study (``vertex_env.accuracy``) on tiny configurations: every part returns
rows with the expected columns, the smooth window shows each scheme's nominal order, and the
command writes its tables, report and figures."""
import numpy as np
import pytest
from scipy import stats as scipy_stats

import vertex_env as ve
from vertex_env import accuracy as acc
from vertex_env.accuracy import common
from vertex_env.cli import main


@pytest.fixture(scope="module")
def smooth():
    w = acc.smooth_window(n=6, duration=1.0)
    rows, meta = acc.run_window(w, dts=(0.05, 0.025, 0.0125), tolerances=(1e-5, 1e-7),
                                reference_dt=1e-3)
    return w, rows, meta


def test_copy_with_a_scene_keeps_the_state_bit_for_bit():
    sim = ve.Simulation(ve.Scene(nx=8, ny=8, seed=2)).run(1.0)
    a = sim.copy().step(30)
    b = sim.copy(sim.scene).step(30)
    assert np.array_equal(a.tissue.pos, b.tissue.pos)
    assert np.array_equal(a.tensions, b.tensions)
    assert a.t == b.t and a.steps == b.steps
    c = sim.copy(sim.scene.replace(integrator="rk4", dt=0.05))
    assert c.scene.integrator == "rk4" and c.t == sim.t
    c.step(2)
    assert sim.t == pytest.approx(1.0)  # the original is untouched
    with pytest.raises(ValueError):
        sim.copy(sim.scene.replace(nx=10))


def test_short_horizon_rows(smooth):
    w, rows, meta = smooth
    assert len(rows) == 3 * 3 + 2
    for r in rows:
        assert set(r) == set(acc.SHORT_COLUMNS)
        assert r["status"] == "ok"
        assert 0 < r["position_error"] < 1e-2 and 0 < r["tension_error"] < 1e-2
        assert r["cpu_s_per_t"] > 0 and r["steps"] > 0 and r["cells"] == 36
    assert set(meta) == set(acc.WINDOW_COLUMNS)
    assert meta["director_jumps"] == 0 and meta["min_elongation"] > 0.3  # really smooth
    assert meta["reference_self_error"] < 1e-10
    adaptive = [r for r in rows if r["scheme"] == "adaptive"]
    assert adaptive[1]["position_error"] < adaptive[0]["position_error"]
    assert adaptive[1]["steps"] > adaptive[0]["steps"]


def test_smooth_window_shows_the_nominal_orders(smooth):
    _, rows, meta = smooth
    orders = {o["scheme"]: o for o in acc.convergence_orders(rows, [meta])}
    for scheme, nominal in (("euler", 1), ("heun", 2), ("rk4", 4)):
        o = orders[scheme]
        assert set(o) == set(acc.ORDER_COLUMNS)
        assert o["points"] == 3
        assert abs(o["position_order"] - nominal) < 0.3, o
        assert abs(o["tension_order"] - nominal) < 0.3, o


def test_paper_window_has_no_topology_change():
    w = acc.paper_window(n=8, t_start=5.0, duration=0.2, max_tries=3)
    assert "t1" not in w.start.scene.effects and w.t_start == pytest.approx(5.0)
    assert w.min_junction_length > w.start.scene.l0
    rows, meta = acc.run_window(w, dts=(0.1, 0.05), reference_dt=1e-3, schemes=("euler",))
    assert [r["steps"] for r in rows] == [2, 4]
    assert all(np.isfinite(r["position_error"]) for r in rows)
    assert meta["window"] == "paper-0" and meta["cells"] == 64


def test_long_horizon_rows_and_summary():
    ref = acc.Setting("euler", 0.01)
    settings = [acc.Setting("heun", 0.02), acc.Setting("adaptive", 0.05, 1e-3)]
    rows = acc.run_ensembles(settings, ref, nx=8, ny=8, t=1.0, seeds=(0, 1))
    assert len(rows) == 6
    for r in rows:
        assert set(r) == set(acc.MEMBER_COLUMNS)
        assert r["status"] == "ok" and r["t"] == pytest.approx(1.0)
        assert -1 <= r["S"] <= 1 and r["q"] > 3.7 and r["cpu_s"] > 0
    summary = acc.summarise(rows, ref)
    assert [s["setting"] for s in summary] == [ref.label] + [s.label for s in settings]
    for s in summary:
        assert set(s) == set(acc.SUMMARY_COLUMNS)
        assert s["members"] == 2 and s["failed"] == 0
    # the differences against the reference, from the member rows and scipy's own Welch test
    ref_S = [r["S"] for r in rows if r["setting"] == ref.label]
    for s in summary[1:]:
        mine = [r["S"] for r in rows if r["setting"] == s["setting"]]
        welch = scipy_stats.ttest_ind(mine, ref_S, equal_var=False).confidence_interval(0.95)
        assert s["S_diff"] == pytest.approx(np.mean(mine) - np.mean(ref_S), rel=1e-12)
        assert s["S_diff_ci"] == pytest.approx(0.5 * (welch.high - welch.low), rel=1e-9)
        assert s["S_ok"] == bool(welch.low <= 0 <= welch.high)


def _member(setting, seed, value, cost):
    return dict(setting=setting.label, scheme=setting.scheme, dt=setting.dt,
                tolerance=float("nan"), seed=seed, status="ok", S=value, q=3.9 + value,
                defects=2 + seed % 2, t1_rate=1.0 + value, cpu_s_per_t=cost)


def test_recommend_picks_the_cheapest_consistent_setting():
    """Synthetic ensembles with a known answer: "same" draws from the reference's
    distribution, "biased" is shifted by far more than the spread and is cheaper, so only
    "same" may be recommended (and never the reference, which is cheaper still)."""
    ref, same, biased = (acc.Setting("euler", 0.001), acc.Setting("euler", 0.01),
                         acc.Setting("euler", 0.1))
    rng = np.random.default_rng(3)
    rows = []
    for seed in range(8):
        rows.append(_member(ref, seed, 0.5 + 0.05 * rng.standard_normal(), cost=0.5))
        rows.append(_member(same, seed, 0.5 + 0.05 * rng.standard_normal(), cost=2.0))
        rows.append(_member(biased, seed, 5.0 + 0.05 * rng.standard_normal(), cost=1.0))
    summary = acc.summarise(rows, ref)
    verdict = {s["setting"]: s["consistent"] for s in summary}
    assert verdict[same.label] and not verdict[biased.label]
    assert acc.recommend(summary)["setting"] == same.label
    # with the good setting gone, nothing qualifies (the reference does not count)
    assert acc.recommend([s for s in summary if s["setting"] != same.label]) is None


def test_largest_stable_step_brackets_the_limit():
    limit, trials = acc.largest_stable_step("euler", seeds=(0,), nx=8, ny=8, t=2.0,
                                            grid=(0.2, 0.8, 3.2), iterations=1, beyond=(1.5,))
    assert set(limit) == set(acc.LIMIT_COLUMNS)
    assert limit["largest_stable_dt"] < limit["smallest_unstable_dt"]
    assert {t["phase"] for t in trials} <= {"grid", "bisect", "beyond"}
    assert all(set(t) == set(acc.TRIAL_COLUMNS) for t in trials)
    unstable = [t for t in trials if not t["stable"]]
    # unstable: stopped before the end, or reached it with cells crossing (found at the end)
    assert unstable and all(t["t_reached"] < 2.0 or "crosses itself" in t["outcome"]
                            for t in unstable)


def test_fit_order():
    order, n = common.fit_order([0.1, 0.05, 0.025], [1e-2, 2.5e-3, 1e-20], floor=1e-12)
    assert n == 2 and order == pytest.approx(2.0)


def test_command_writes_tables_report_and_figures(tmp_path, capsys):
    out = tmp_path / "acc"
    assert main(["accuracy", "--preset", "tiny", "--parts", "short", "--out", str(out),
                 "--quiet"]) == 0
    for name in ("short_horizon.csv", "orders.csv", "windows.csv", "results.md", "meta.json"):
        assert (out / name).exists(), name
    for name in ("pareto.png", "convergence.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    text = capsys.readouterr().out
    assert "Measured convergence order" in text and "| smooth | rk4 |" in text
    assert main(["accuracy", "--parts", "nonsense", "--out", str(out)]) == 2
