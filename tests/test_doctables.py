"""The documentation's result tables are what their committed data give
(``python -m vertex_env.doctables``), and a table edited by hand is caught."""
import shutil
from pathlib import Path

import pytest

from vertex_env import doctables

ROOT = Path(__file__).resolve().parents[1]


def test_every_table_matches_its_data():
    differ = doctables.run(check=True, root=ROOT)
    assert differ == [], ("tables differ from their data; run `python -m vertex_env.doctables`: "
                          f"{differ}")


def test_every_table_is_used_and_every_document_has_one():
    used = set()
    for path in doctables.documents(ROOT):
        used |= set(doctables.OPEN.findall(path.read_text()))
    assert used == set(doctables.TABLES)
    assert "leaderboard.disturbance" in doctables.OPEN.findall((ROOT / "README.md").read_text())


def _copy(tmp_path):
    """The documents, the data their tables read and the scripts that build some of them, in a
    scratch repository."""
    for rel in ["README.md", "docs", "models", "scripts"]:
        src = ROOT / rel
        if src.is_dir():
            shutil.copytree(src, tmp_path / rel,
                            ignore=shutil.ignore_patterns("*.zip", "*.pkl", "*.png", "*.gif"))
        else:
            shutil.copy(src, tmp_path / rel)
    return tmp_path


def test_a_tampered_table_is_detected_and_rewritten(tmp_path):
    root = _copy(tmp_path)
    readme = root / "README.md"
    text = readme.read_text()
    assert "| 18.85 (19.17 / 18.61 / 18.76) |" in text
    readme.write_text(text.replace("| 18.85 (19.17 / 18.61 / 18.76) |",
                                   "| 19.85 (19.17 / 18.61 / 18.76) |"))
    assert doctables.run(check=True, root=root) == [("README.md", "leaderboard.disturbance")]
    assert doctables.main(["--check", "--root", str(root)]) == 1
    # regenerating restores the table, and the check passes again
    assert doctables.run(check=False, root=root) == [("README.md", "leaderboard.disturbance")]
    assert readme.read_text() == text
    assert doctables.main(["--check", "--root", str(root)]) == 0


def test_changed_data_is_detected(tmp_path):
    root = _copy(tmp_path)
    csv_path = root / "docs" / "bench" / "sizes.csv"
    lines = csv_path.read_text().splitlines()
    head, first = lines[0].split(","), lines[1].split(",")
    first[head.index("t1_events")] = "999"
    csv_path.write_text("\n".join([lines[0], ",".join(first), *lines[2:]]) + "\n")
    assert doctables.run(check=True, root=root) == [("docs/performance.md", "bench.sizes")]


def test_bad_markers_raise():
    with pytest.raises(ValueError, match="unknown table"):
        doctables.render("<!-- table:nope -->\n<!-- /table:nope -->\n")
    with pytest.raises(ValueError, match="not closed"):
        doctables.render("<!-- table:bench.sizes -->\n| x |\n")
