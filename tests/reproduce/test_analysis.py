"""The numbers behind figures and claims, each checked against an independent computation:
the arrest test's slope, zeta_c brackets, profiles pooled over runs and their jackknife errors,
the global orders, the T1 rate and the undone T1s."""
from types import SimpleNamespace

import numpy as np
import pytest

import vertex_env as ve
from vertex_env import observables as ob
from vertex_env.reproduce import analysis, record, spec


def _fake_run(t, msd):
    return SimpleNamespace(records={"time": np.asarray(t, float), "msd": np.asarray(msd, float)})


def test_msd_slope_over_the_last_decade():
    t = np.logspace(-1, 4, 61)
    run = _fake_run(t, 0.3 * t ** 0.25)
    assert analysis.msd_slope(run, 1e3, 1e4) == pytest.approx(0.25, abs=1e-12)
    kinked = _fake_run(t, np.where(t < 1e3, t ** 1.0, 1e3 ** 0.9 * t ** 0.1))
    res = analysis.arrest_test([kinked, run])
    assert (res["t_lo"], res["t_hi"]) == (1e3, 1e4)
    assert res["slopes"] == pytest.approx([0.1, 0.25], abs=1e-9)
    # mean 0.175, 95 % interval with one degree of freedom: 12.706 * 0.075
    assert res["mean"] == pytest.approx(0.175)
    assert res["half"] == pytest.approx(12.706 * 0.075, rel=1e-4)
    assert np.isnan(analysis.msd_slope(_fake_run([1, 2], [1, 2]), 1, 2))


def test_t95_matches_students_t():
    assert analysis.t95(2) == pytest.approx(12.706, abs=1e-3)
    assert analysis.t95(10) == pytest.approx(2.262, abs=1e-3)
    assert analysis.t95(61) == pytest.approx(2.000, abs=1e-3) and np.isnan(analysis.t95(1))
    mean, half, n = analysis.mean_interval([1.0, 2.0, 3.0, float("nan")])
    assert (mean, n) == (2.0, 3) and half == pytest.approx(4.303 / np.sqrt(3), rel=1e-3)


def test_onset_bracket():
    zeta = np.array([0.0, -0.01, -0.02, -0.03, -0.05])
    inf = np.inf
    first = np.array([[inf, inf, inf],
                      [inf, 500.0, inf],
                      [2000.0, 40.0, inf],
                      [30.0, 10.0, 900.0],
                      [5.0, 3.0, 2.0]])
    late = analysis.onset_bracket(zeta, first, 3000.0)
    # seeds: (-0.01, -0.02), (0, -0.01), (-0.02, -0.03)
    assert late["zeta_c"] == pytest.approx(np.mean([-0.015, -0.005, -0.025]))
    assert (late["lo"], late["hi"], late["n"], late["status"]) == (-0.03, 0.0, 3, "in")
    early = analysis.onset_bracket(zeta, first, 100.0)
    assert early["zeta_c"] == pytest.approx(np.mean([-0.025, -0.015, -0.04]))
    assert analysis.onset_bracket(zeta, first, 1.0)["status"] == "below"
    above = first.copy()
    above[0, 0] = 1.0
    b = analysis.onset_bracket(zeta, above, 3000.0)
    assert b["n"] == 2 and b["status"] == "above+in"
    missing = first.copy()
    missing[2, 1] = np.nan
    assert analysis.onset_bracket(zeta, missing, 3000.0)["n"] == 2
    with pytest.raises(ValueError):
        analysis.onset_bracket(zeta[::-1], first[::-1], 1.0)


@pytest.fixture(scope="module")
def active_states():
    """Three states of an active 8x8 tissue with +1 defects."""
    sims = []
    for seed in (0, 1, 2):
        sim = ve.Simulation(ve.Scene(nx=8, ny=8, p0=3.6, zeta=-0.3, seed=seed))
        sim.run(4.0)
        sims.append(sim)
    return sims


class _Stored:
    """A stored run's ``profile(step)`` from ``record.profile`` output."""

    def __init__(self, prof, dr):
        self.profile_steps = [1]
        self._prof = dict(prof, dr=dr)
        self.records = {"step": np.array([1]), "mean_q": np.array([4.0]),
                        "mean_kappa": np.array([0.1]), "side_fraction": np.ones((1, 13)) / 13}

    def profile(self, step):
        return self._prof


def test_pooled_profiles_equal_one_accumulator_over_every_state(active_states):
    stored = [_Stored(record.profile(sim, 0.2), 0.2) for sim in active_states]
    pooled = analysis.pool_profiles(stored)[1]
    direct = ob.DefectProfiles(dr=0.2, r_max=0.5 * float(np.min(active_states[0].box)))
    for sim in active_states:
        direct.add(sim)
    ref = direct.result()
    assert pooled["n_defects"] == ref.n_defects >= 3
    for key in ("area", "q", "kappa", "C_phi_gamma"):
        assert np.allclose(pooled[key], getattr(ref, key), rtol=1e-12, atol=1e-14,
                           equal_nan=True), key
    assert np.allclose(pooled["f"][5], ref.f[5], rtol=1e-12, atol=0)
    assert np.array_equal(pooled["cell_counts"], ref.cell_counts)


def test_jackknife_errors_against_brute_force_leave_one_out(active_states):
    stored = [_Stored(record.profile(sim, 0.2), 0.2) for sim in active_states]
    pooled = analysis.pool_profiles(stored)[1]
    found = [[d for d in ob.defects(sim) if d.charge == 1.0 and d.kind in ("vortex", "aster")]
             for sim in active_states]
    pairs = [(k, i) for k, ds in enumerate(found) for i in range(len(ds))]
    n = len(pairs)
    loo_q, loo_c = [], []
    for k, i in pairs:  # pool every defect but one, from the states themselves
        acc = ob.DefectProfiles(dr=0.2, r_max=0.5 * float(np.min(active_states[0].box)))
        for kk, sim in enumerate(active_states):
            acc.add(sim, [d for j, d in enumerate(found[kk]) if (kk, j) != (k, i)])
        res = acc.result()
        loo_q.append(res.q)
        loo_c.append(res.C_phi_gamma)
    for loo, key in ((np.array(loo_q), "q_err"), (np.array(loo_c), "C_phi_gamma_err")):
        with np.errstate(invalid="ignore"), analysis.quiet():
            cnt = np.sum(np.isfinite(loo), axis=0)
            brute = np.sqrt((cnt - 1) / cnt * np.nansum((loo - np.nanmean(loo, axis=0)) ** 2,
                                                        axis=0))
        brute = np.where(cnt >= 2, brute, np.nan)
        assert np.allclose(pooled[key], brute, rtol=1e-9, atol=1e-12, equal_nan=True), key
    assert n == pooled["n_defects"]
    assert pooled["defects_in_bin"].max() <= n and pooled["defects_in_bin"][-1] > 0


def test_global_orders_from_the_snapshot_fields(active_states):
    sim = active_states[0]
    weighted, plain = record.global_orders(sim)
    snap = record.snapshot(sim)
    psi, kappa = snap["director_angle"], snap["elongation"]
    z = np.exp(2j * np.nan_to_num(psi))
    has = np.isfinite(psi)
    assert weighted == pytest.approx(abs(np.mean(np.where(has, kappa * z, 0))), rel=1e-12)
    assert plain == pytest.approx(abs(np.mean(z[has])), rel=1e-12)
    assert 0 < weighted < plain < 1


def test_records_t1_rate_and_undone_against_the_simulator(tmp_path):
    run = spec.make_run("A", 0, nx=8, ny=8, p0=3.6, zeta=-0.3, t_end=5.0)
    res = record.run_one(run)
    from vertex_env.reproduce.store import _derive

    rec = _derive(res["records"])
    sim = ve.Simulation(run.scene_obj)
    steps, times = rec["step"], rec["time"]
    k = len(steps) - 1
    sim.step(int(steps[k - 1]))
    count_prev = len(sim.t1_events)
    sim.step(int(steps[k] - steps[k - 1]))
    assert len(sim.t1_events) == rec["t1_count"][k] > count_prev
    window = times[k] - times[k - 1]
    w = window - 1e-9  # T1s after the previous record, by the simulator's own rate
    assert rec["t1_rate"][k] * window == pytest.approx(ob.t1_rate(sim, w) * w, rel=1e-9)
    assert rec["t1_rate"][k] * window == pytest.approx(len(sim.t1_events) - count_prev,
                                                       rel=1e-12)
    mask = ob.undone_mask(sim.t1_events, run.undo_window)
    assert rec["t1_undone"][k] == np.count_nonzero(mask)
    assert rec["t1_first"][k] == sim.t1_events["time"][0]
    assert np.isnan(rec["t1_rate"][0])


def test_msd_recorder_state_round_trip(active_states):
    sim = active_states[1].copy()
    a = ob.MSDRecorder(sim)
    sim.step(50)
    a.record(sim)
    b = ob.MSDRecorder.from_state(a.state())
    sim.step(50)
    assert a.record(sim) == b.record(sim) and np.array_equal(a.unwrapped, b.unwrapped)
    assert np.array_equal(a.times, b.times) and np.array_equal(a.msd, b.msd)


def _scan_run(zeta, t_end, t1_at, status="complete", seed=0):
    time = np.linspace(0.0, t_end, 11)
    t1 = np.where(time >= t1_at, t1_at, np.inf)
    n = len(time)
    records = {"time": time, "t1_first": t1, "side_fraction": np.tile(np.eye(10)[6], (n, 1)),
               **{k: np.full(n, 0.5) for k in ("S", "mean_kappa", "order_kappa", "t1_count",
                                                "n_plus1", "msd")}}
    return SimpleNamespace(scene={"p0": 3.0, "zeta": zeta, "seed": seed}, records=records,
                           attrs={"status": status})


def test_zetac_scan_keeps_the_time_of_runs_that_did_not_stop(monkeypatch):
    """A run stopped on an instability (far past the onset) does not cut the scan at its stop:
    its first T1 counts at every later time, the maps leave it out after the stop, and a stopped
    run without a T1 says nothing after its stop."""
    runs = [_scan_run(0.0, 100.0, np.inf), _scan_run(-0.1, 100.0, 50.0),
            _scan_run(-0.2, 20.0, 4.0, "failed")]
    monkeypatch.setattr(analysis, "read_runs", lambda path: runs)
    scan = analysis.zetac_scan("unused.h5", times=[10.0, 100.0])
    assert scan["t"] == 100.0 and scan["stopped"][0, 2, 0]
    assert np.isnan(scan["S"][0, 2]) and scan["S"][0, 1] == 0.5  # stopped: not in the maps
    assert scan["zeta_c"][1, 0] == pytest.approx(-0.05)  # bracket (0, -0.1) at t = 100
    assert scan["zeta_c"][0, 0] == pytest.approx(-0.15)  # at t = 10 only the stopped run had its T1
    runs[2] = _scan_run(-0.2, 20.0, np.inf, "failed")  # stopped without a T1
    scan = analysis.zetac_scan("unused.h5", times=[10.0, 100.0])
    assert scan["zeta_c_status"][0, 0] == "below"  # before its stop: no T1 anywhere by t = 10
    assert scan["zeta_c_status"][1, 0] == "missing" and scan["zeta_c_seeds"][1, 0] == 0


def _dyn_run(label, seed, t_end, msd_power, status="complete"):
    t = np.logspace(-1, np.log10(t_end), 40)
    n = len(t)
    records = {"time": t, "step": np.rint(t * 100).astype(np.int64), "msd": t ** msd_power,
               "S": np.full(n, 0.8), "mean_q": np.full(n, 4.0), "n_plus1": np.full(n, 2.0),
               "n_vortex": np.full(n, 2), "n_aster": np.zeros(n, int),
               "order_director": np.full(n, 0.2)}
    return SimpleNamespace(label=label, records=records, attrs={"status": status},
                           scene={"nx": 8, "ny": 8, "p0": 3.2, "zeta": -0.1, "seed": seed})


def test_dynamics_claims_leave_out_runs_stopped_on_a_crossing(monkeypatch):
    """End values and the arrest test come from the runs that reached the end time: a run that
    stopped at t = 50 has its last records at t = 50 and its last decade at 5..50, and taking it
    in would measure every set at t = 50 (the old code did)."""
    from vertex_env.reproduce import claims

    runs = [_dyn_run("A", 0, 1e4, 0.1), _dyn_run("A", 1, 1e4, 0.1),
            _dyn_run("A", 2, 50.0, 1.9, "failed"),
            *(_dyn_run(lab, s, 1e4, 0.1) for lab in "BC" for s in range(2))]
    monkeypatch.setattr(claims, "read_runs", lambda path: runs)
    rows = claims.dynamics_claims("unused.h5")
    at = rows[1][2]
    assert "t = 10000" in at and "A: 1 of 3 stopped on a crossing at t = 50" in at
    assert "A 2 of 3, B 2 of 2, C 2 of 2" in at
    arrest = rows[3][3]
    assert "A: 0.1" in arrest and "t = 1000..10000, 2 runs" in arrest
    assert rows[3][4] == "yes"  # slope 0.1 in every run that reached the end
    runs[:2] = [_dyn_run("A", s, 50.0, 1.9, "failed") for s in range(2)]
    rows = claims.dynamics_claims("unused.h5")
    assert len(rows) == 1 and rows[0][4] == "n/a" and "every run stopped" in rows[0][3]


def test_dynamics_claims_ignore_an_older_runs_crossed_stretches(monkeypatch):
    """Runs stored under the old crossing grace carry crossed_stretches, crossed_time and
    crossing_grace attributes: read as any other run, nothing said about them."""
    from vertex_env.reproduce import claims

    runs = [*(_dyn_run(lab, s, 1e4, 0.1) for lab in "ABC" for s in range(2))]
    runs[0].attrs.update(crossed_stretches="[[2405.0, 2.0], [7000.0, 8.0]]", crossed_time=10.0,
                         crossing_grace=20.0)
    monkeypatch.setattr(claims, "read_runs", lambda path: runs)
    rows = claims.dynamics_claims("unused.h5")
    assert rows[1][2] == "8x8, runs that reached the end: A 2 of 2, B 2 of 2, C 2 of 2; t = 10000"
    assert not any("grace" in str(x) or "crossed" in str(x) for row in rows for x in row)
