"""scripts/crossing_repair.py and scripts/extensile_limit.py on tiny jobs: the runs are written,
a second call resumes instead of redoing them, and the summaries are built from what is on
disk."""
import csv
import importlib.util
import json
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _load(name):
    spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_crossing_repair_runs_resumes_and_reports(tmp_path, capsys, monkeypatch):
    mod = _load("crossing_repair")
    monkeypatch.setitem(mod.JOBS, "tiny", dict(nx=6, dt=0.05, records=(1.0, 2.0), seeds=range(2),
                                               policies=("repair", "allow")))
    mod.main(["tiny", "--out", str(tmp_path)])
    rows = [json.loads(x) for x in (tmp_path / "tiny.jsonl").read_text().splitlines()]
    assert sorted((r["policy"], r["seed"]) for r in rows) == [
        ("allow", 0), ("allow", 1), ("repair", 0), ("repair", 1)]
    for r in rows:
        assert r["reason"] == "ok" and r["reached"] == 2.0
        assert [rec["t"] for rec in r["records"]] == [1.0, 2.0]
        assert -1 <= r["records"][0]["S"] <= 1 and r["records"][0]["q"] > 3
    mod.main(["tiny", "--out", str(tmp_path)])  # nothing left to do: no line added
    assert len((tmp_path / "tiny.jsonl").read_text().splitlines()) == 4
    capsys.readouterr()
    mod.main(["--report", "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert "repair: 2/2 reached the end" in out and "t = 2 S:" in out


def test_extensile_limit_finds_the_last_level_that_passes(tmp_path, monkeypatch):
    mod = _load("extensile_limit")
    monkeypatch.setattr(mod, "K_P", (0.2,))
    monkeypatch.setattr(mod, "P0", (3.6,))
    monkeypatch.setattr(mod, "FACTORS", (0.25, 100.0))  # a mild level, then a far one
    monkeypatch.setattr(mod, "SEEDS", range(3))
    monkeypatch.setattr(mod, "T_END", 5.0)
    monkeypatch.setattr(mod, "one_run", _fake_run)
    table = mod.measure(tmp_path, workers=1)
    est = mod.estimate(0.2, 3.6)
    assert [r["zeta_max"] for r in table] == [round(0.25 * est, 6)] * 2  # 16x16 and 32x32
    with open(tmp_path / "limits.csv") as f:
        assert len(list(csv.DictReader(f))) == 2
    mod.figure(tmp_path, tmp_path / "limit.png")
    assert (tmp_path / "limit.png").stat().st_size > 1000


def _fake_run(nx, k_p, p0, zeta, seed):
    """A stand-in for one run: passes below zeta = 1, fails above (so level 2 stops after two
    failures, and the search keeps level 1)."""
    ok = zeta < 1.0
    return dict(nx=nx, k_p=k_p, p0=p0, zeta=zeta, seed=seed, reached=5.0 if ok else 1.0, ok=ok,
                reason="ok" if ok else "crossing", repairs=0)
