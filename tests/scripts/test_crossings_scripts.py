"""scripts/crossings_table.py and scripts/crossings_summary.py: the grid behind the README's
"Crossings and T1 flicker (measured)" table and the summary that prints it."""
import csv
import importlib.util
import math
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
GUARANTEES = ROOT / "docs" / "guarantees"


def _load(name):
    spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _table_rows(out: str) -> list[list[str]]:
    lines = [line for line in out.splitlines() if line.startswith("|")]
    assert lines[1] == "|---|---|---|---|---|---|"
    return [[c.strip() for c in line.strip("|").split("|")] for line in lines[2:]]


def test_summary_of_the_stored_csvs_has_one_row_per_scene(capsys):
    _load("crossings_summary").main(GUARANTEES)
    rows = _table_rows(capsys.readouterr().out)
    with open(GUARANTEES / "crossings_old.csv") as f:
        old = list(csv.DictReader(f))
    keys = sorted({(float(r["p0"]), float(r["zeta"])) for r in old})
    assert [(float(r[0]), float(r[1])) for r in rows] == keys
    # the old core's column is the mean over seeds of the fraction of crossed snapshots
    first = [float(r["crossed"]) for r in old if (float(r["p0"]), float(r["zeta"])) == keys[0]]
    assert rows[0][2] == f"{sum(first) / len(first):.0%}"
    assert all(len(r) == 6 for r in rows)


# the summary's old-core column is empty here: np.mean of no rows warns and prints nan
@pytest.mark.filterwarnings("ignore::RuntimeWarning")
def test_table_runs_a_grid_point_and_the_summary_reads_it(tmp_path, capsys, monkeypatch):
    table = _load("crossings_table")
    monkeypatch.setattr(table, "GRID_P0", (3.8,))
    monkeypatch.setattr(table, "GRID_ZETA", (0.3,))
    assert table.main(["--out", str(tmp_path), "--policy", "collapse", "--t-end", "2",
                       "--seeds", "1"]) == 0
    with open(tmp_path / "crossings_collapse_lnew0.001.csv") as f:
        (row,) = list(csv.DictReader(f))
    assert (float(row["p0"]), float(row["zeta"]), row["policy"]) == (3.8, 0.3,
                                                                   "crossings='collapse'")
    assert math.isnan(float(row["stop_t"])) and float(row["t"]) == 2.0
    assert 0.0 <= float(row["crossed"]) <= 1.0 and int(row["t1"]) >= 0
    capsys.readouterr()
    _load("crossings_summary").main(tmp_path)
    (summary,) = _table_rows(capsys.readouterr().out)
    assert summary[:2] == ["3.8", "0.3"] and summary[4].startswith("1/1")
