"""scripts/zeta_c_order.py: tiny jobs are written and resumed, the onset is the zeta it should
be on records where the answer is known (including "never passes"), and the report and the
figure are built from what is on disk."""
import importlib.util
import json
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]


def _load():
    spec = importlib.util.spec_from_file_location("zeta_c_order",
                                                  ROOT / "scripts" / "zeta_c_order.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_runs_resume_report_and_figure(tmp_path, capsys, monkeypatch):
    mod = _load()
    monkeypatch.setitem(mod.JOBS, "tiny", dict(nx=6, dt=0.05, t_end=5.0, p0=(3.6,),
                                               zeta=(0.0, -0.3), seeds=range(2)))
    path = tmp_path / "tiny.jsonl"
    mod.main(["tiny", "--out", str(tmp_path), "--seeds", "1-1"])
    assert len(path.read_text().splitlines()) == 2  # seed 1 only
    mod.main(["tiny", "--out", str(tmp_path)])  # resumes: adds seed 0
    rows = [json.loads(x) for x in path.read_text().splitlines()]
    assert sorted((r["zeta"], r["seed"]) for r in rows) == [(-0.3, 0), (-0.3, 1), (0.0, 0),
                                                             (0.0, 1)]
    for r in rows:
        assert r["reason"] == "ok" and r["reached"] == 5.0 and r["nx"] == 6
        assert [rec["t"] for rec in r["records"]] == [2.5, 5.0]
        rec = r["records"][-1]
        assert 0 <= rec["kappa"] < 1 and 0 <= rec["S_kappa"] <= rec["kappa"] + 1e-12
        assert rec["q"] > 3 and 0 <= rec["non_hex"] <= 1 and rec["t1_count"] == r["t1"]
        assert (r["first_t1"] is None) == (r["t1"] == 0)
    mod.main(["tiny", "--out", str(tmp_path)])  # nothing left to do: no line added
    assert len(path.read_text().splitlines()) == 4
    capsys.readouterr()
    mod.main(["--report", "--out", str(tmp_path), "--figure", str(tmp_path / "z.png")])
    out = capsys.readouterr().out
    assert "| 6x6, 5 | 3.6 |" in out and "n/a (no baseline run)" in out  # no zeta = -0.02 run
    assert "Above \u03b6_c < 0 cells stay six-sided" in out and "`tiny`: 4 runs" in out
    assert (tmp_path / "z.png").stat().st_size > 1000


ZETAS = [0.0, -0.01, -0.02, -0.03, -0.04, -0.05, -0.06]


def test_onset_on_values_with_a_known_answer():
    mod = _load()
    elastic = dict(baseline=-0.02, factor=2.0)
    # seed-means 0.001, 0.02, 0.04, 0.06, 0.09, 0.2, 0.3: twice kappa(0) at -0.01, twice
    # kappa(-0.02) = 0.08 first at -0.04
    k = np.array([[0.001] * 5, [0.02] * 5, [0.04] * 5, [0.06] * 5,
                  [0.07, 0.07, 0.11, 0.11, 0.09], [0.2] * 5, [0.3] * 5])
    o = mod.onset(ZETAS, k, baseline=0.0, factor=2.0)
    assert o["zeta_c"] == -0.01 and o["bracket"] == (-0.01, 0.0) and o["ci"] == (-0.01, -0.01)
    o = mod.onset(ZETAS, k, **elastic)
    assert o["zeta_c"] == -0.04 and o["bracket"] == (-0.04, -0.03) and o["status"] == "in"
    # a resample with two or more 0.07 more than 0.11 at -0.04 falls below 0.08 and passes at
    # -0.05 only; none can pass at -0.03
    assert o["ci"] == (-0.05, -0.04) and o["n"] == 5
    # never passes: flat beyond the baseline
    flat = np.vstack([k[:3], np.full((4, 5), 0.05)])
    o = mod.onset(ZETAS, flat, **elastic)
    assert o["zeta_c"] is None and o["status"] == "below" and o["ci"] == (None, None)
    # first T1 (any seed): seed 2 from -0.02 on, the others from -0.04
    t1 = np.zeros((7, 5))
    t1[4:] = 1.0
    t1[2:, 2] = 1.0
    o = mod.onset(ZETAS, t1, level=0.0)
    assert o["zeta_c"] == -0.02 and o["bracket"] == (-0.02, -0.01)
    assert o["ci"] == (-0.04, -0.02)  # a resample without seed 2 starts at -0.04
    t1[0, 0] = 1.0  # a T1 already at zeta = 0: the onset is above the grid
    assert mod.onset(ZETAS, t1, level=0.0)["status"] == "above"
    # a missing or stopped run (NaN) leaves the seed-mean of the others
    k2 = k.copy()
    k2[5, 0] = np.nan
    assert mod.onset(ZETAS, k2, **elastic)["means"][5] == 0.2
    assert mod.onset(ZETAS[1:], k[1:], baseline=0.0)["status"] == "no baseline"


def _synthetic_rows(onset_kappa, onset_t1):
    """Runs of two p0 whose kappa is elastic (0.02) from -0.01 down to the p0's onset, then
    0.3; a T1 at and below onset_t1 (seed 0 one step earlier)."""
    rows = []
    for p0 in (3.2, 3.8):
        for z in ZETAS:
            for s in range(5):
                kappa = 0.001 if z == 0 else 0.3 if z <= onset_kappa[p0] + 1e-9 else 0.02
                t1_at = onset_t1[p0] + (0.01 if s == 0 else 0.0)
                first = 50.0 if z <= t1_at + 1e-9 else None
                recs = [dict(t=t, kappa=kappa, S_kappa=0.1 * kappa, S=kappa, q=3.9,
                             non_hex=0.1 if first else 0.0, t1_count=1 if first else 0)
                        for t in (50.0, 100.0)]
                rows.append(dict(job="syn", nx=8, dt=0.01, t_end=100.0, p0=p0, zeta=z, seed=s,
                                 reached=100.0, reason="ok", first_t1=first,
                                 t1=1 if first else 0, repairs=0, records=recs, cpu_s=0.1))
    return rows


def test_onsets_and_claims_from_records_on_disk(tmp_path):
    mod = _load()
    rows = _synthetic_rows({3.2: -0.05, 3.8: -0.03}, {3.2: -0.04, 3.8: -0.02})
    (tmp_path / "syn.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    found = {(o["p0"], o["definition"], o["when"]): o for o in mod.onsets(tmp_path)}
    assert found[(3.2, "order0", "T")]["zeta_c"] == -0.01
    assert found[(3.2, "elastic", "T")]["zeta_c"] == -0.05
    assert found[(3.8, "elastic", "T/2")]["zeta_c"] == -0.03
    assert found[(3.2, "t1", "T")]["zeta_c"] == -0.03  # seed 0 one step before the others
    assert found[(3.8, "t1", "T")]["ci"] == (-0.02, -0.01)
    # the project's first T1: mean of the seeds' midpoints, -0.025 once and -0.035 four times
    proj = found[(3.2, "t1", "T")]["project"]
    assert np.isclose(proj["zeta_c"], -0.033) and (proj["lo"], proj["hi"]) == (-0.04, -0.02)
    table = mod.onset_table(tmp_path)
    assert "| 8x8, 100 | 3.2 | 0.001, 0.02 | -0.01 [-0.01, -0.01] (T/2: -0.01) |" in table
    verdicts = {r[0]: r[4] for r in mod.claims(tmp_path)}
    el = "[\u03b6_c: " + mod.LABELS["elastic"] + "]"
    # T1s happen above the order onset (-0.04 > -0.05): not six-sided there
    assert verdicts["Above \u03b6_c < 0 cells stay six-sided " + el] == "**no**"
    assert verdicts["|\u03b6_c| decreases as p0 grows " + el] == "yes"
    assert verdicts["(the onset no longer moves) " + el] == "yes"
    t1 = "[\u03b6_c: " + mod.LABELS["t1"] + "]"
    assert verdicts["Above \u03b6_c < 0 cells stay six-sided " + t1] == "yes"
    assert "| claim (paper) |" in mod.claims_rows(tmp_path)
