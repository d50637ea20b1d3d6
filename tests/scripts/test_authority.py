"""scripts/authority.py on tiny jobs: the runs are written, a second call resumes instead of
redoing them, a run that stops on a crossing (in its warm-up or under its pattern) is recorded
as stopped, the report's tables are built from what is on disk, and the patterns put the zeta
they say where they say."""
import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]


def _load():
    spec = importlib.util.spec_from_file_location("authority", ROOT / "scripts" / "authority.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _rows(path):
    return [json.loads(x) for x in path.read_text().splitlines()]


def _table(markdown):
    """The body rows of a markdown table, as lists of cells."""
    lines = markdown.splitlines()
    assert lines[1].startswith("|---|")
    return [[c.strip() for c in line.strip("|").split("|")] for line in lines[2:]]


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """Two tiny jobs run once for the module: 8x8, dt 0.05, warm-up 2, horizon 5, 2 seeds;
    ``tiny`` with three patterns of the table and a uniform zeta = +1 (far beyond the
    extensile limit: it folds the tissue), ``hot`` whose warm-up itself folds."""
    mod = _load()
    out = tmp_path_factory.mktemp("authority")
    mod.PATTERNS["fold"] = dict(kind="uniform", level=1.0, text="uniform +1 (folds)")
    mod.JOBS.clear()
    mod.JOBS["tiny"] = dict(nx=8, dt=0.05, warmup=2.0, horizon=5, every=1, seeds=range(2),
                            patterns=("u-0.18", "disk-0.36", "move0.1", "fold"))
    mod.JOBS["hot"] = dict(nx=10, dt=0.05, warmup=3.0, horizon=5, every=1, seeds=range(2),
                           patterns=("u-0.18",), scene=dict(zeta=1.0))
    with pytest.warns(UserWarning, match="extensile limit"):  # the hot job's scene
        mod.main(["all", "--out", str(out)])
    return mod, out


def test_runs_are_written_and_a_second_call_resumes(tiny):
    from vertex_env import Scene

    mod, out = tiny
    rows = _rows(out / "tiny.jsonl")
    assert sorted((r["pattern"], r["seed"]) for r in rows) == sorted(
        (p, s) for p in ("u-0.18", "disk-0.36", "move0.1", "fold") for s in (0, 1))
    for r in rows:
        if r["pattern"] == "fold":
            continue
        assert r["stopped"] is None and r["reached"] == 5
        rec = r["records"]
        assert all(len(v) == 6 for v in rec.values())  # t = 0, 1, ..., 5
        assert ("d_disk" in rec) == (r["pattern"] == "move0.1")
        assert r["target"] == pytest.approx(list(0.5 * Scene(nx=8, ny=8).box), abs=1e-3)
        assert all(-1 <= s <= 1 for s in rec["S"]) and all(0 <= q <= 1 for q in rec["order"])
        assert rec["near"] == [int(d is not None and d <= 2.0) for d in rec["d_target"]]
        assert sum(rec["t1"]) == r["t1"] and sum(rec["repairs"]) == r["repairs"]
        assert all(n <= m for n, m in zip(rec["n_plus1"], rec["n_defects"]))
    assert mod.run_jobs(["tiny", "hot"], out) == 0  # nothing left to do
    mod.main(["tiny", "--out", str(out), "--seeds", "0", "--patterns", "u-0.18,fold"])
    mod.main(["tiny", "--out", str(out)])
    assert len((out / "tiny.jsonl").read_text().splitlines()) == 8


def test_a_run_that_folds_is_recorded_as_stopped(tiny):
    mod, out = tiny
    for r in _rows(out / "tiny.jsonl"):
        if r["pattern"] != "fold":
            continue
        st = r["stopped"]
        assert st["phase"] == "main" and r["reached"] < st["t"] <= 5
        assert "crosses itself" in st["reason"]
        assert len(r["records"]["n_plus1"]) == r["reached"] + 1
    for r in _rows(out / "hot.jsonl"):  # the warm-up folded: recorded, not replaced
        assert r["stopped"]["phase"] == "warmup" and 0 < r["stopped"]["t"] <= 3
        assert r["reached"] == 0 and r["records"]["n_plus1"] == []


def test_a_run_does_not_depend_on_the_shared_warm_up(tiny):
    mod, out = tiny
    mod._WARM.clear()
    first = mod.one_run("tiny", "disk-0.36", 1)
    again = mod.one_run("tiny", "disk-0.36", 1)  # from the warm-up kept by the first
    stored = next(r for r in _rows(out / "tiny.jsonl")
                  if (r["pattern"], r["seed"]) == ("disk-0.36", 1))
    assert first["records"] == again["records"] == stored["records"]


def test_the_tables_are_built_from_disk(tiny, capsys):
    mod, out = tiny
    rows = _rows(out / "tiny.jsonl")

    def label(p):
        return mod.PATTERNS[p]["text"]

    coarse = {r[1]: r for r in _table(mod.coarsening_table(out)) if r[0] == "8x8"}
    assert coarse[label("u-0.18")][2] == "2/2" and coarse[label("fold")][2] == "0/2"
    end = [r["records"]["n_plus1"][-1] for r in rows if r["pattern"] == "disk-0.36"]
    assert coarse[label("disk-0.36")][5].startswith(f"{np.mean(end):.1f}")
    place = {r[1]: r for r in _table(mod.placement_table(out))}
    share = [np.mean(r["records"]["near"][1:]) for r in rows if r["pattern"] == "move0.1"]
    assert place[label("move0.1")][2].startswith(f"{np.mean(share):.2f}")
    assert place[label("fold")][2] == "-"  # no run ended
    (carried,) = _table(mod.carry_table(out))
    assert carried[1] == label("move0.1")
    events = {(r[0], r[1]): r for r in _table(mod.events_table(out))}
    assert events[("8x8", label("fold"))][2].startswith("2/2")
    assert events[("8x8", label("u-0.18"))][2].startswith("0/2")
    assert len(events) == 5  # four rows of tiny, one of hot
    assert len(_table(mod.order_table(out))) == 5
    mod.main(["--report", "--out", str(out)])
    text = capsys.readouterr().out
    assert "### Moving disks" in text and "### Stops and events" in text
    mod.main(["--figure", str(out / "fig"), "--out", str(out)])
    for name in ("plus1_over_time.png", "placement.png"):
        assert (out / "fig" / name).stat().st_size > 5000


def test_carry_reads_the_stretches_of_held_records():
    mod = _load()
    r = dict(stopped=None, every=10,
             records=dict(d_disk=[9.0, 5.0, 1.0, 1.5, None, 0.5, 0.2, 0.1, 3.0]))
    assert mod.carry(r) == dict(caught=20, first=20, longest=30)
    r["records"]["d_disk"] = [0.0, 5.0, None]  # held only at t = 0, which does not count
    assert mod.carry(r) == dict(caught=None, first=0, longest=0)
    r.update(stopped=dict(phase="main", t=12.0, reason="x"))
    r["records"]["d_disk"] = [0.0, 1.0]  # stopped, but carried until then
    assert mod.carry(r) == dict(caught=10, first=10, longest=10)
    r["records"]["d_disk"] = []  # stopped in its warm-up
    assert mod.carry(r) == dict(caught=None, first=None, longest=None)


def test_patterns_put_their_zeta_where_they_say():
    from vertex_env import Scene, Simulation
    from vertex_env.periodic import distance, minimum_image

    mod = _load()
    sim = Simulation(Scene(nx=16, ny=16, seed=3))
    box = sim.box
    centres = sim.geometry().centre.copy()  # not wrapped: the patterns use minimum images
    target = 0.5 * box
    r = distance(centres, target, box)

    def zeta(name, tau=0, horizon=100):
        return mod.zeta_of(mod.PATTERNS[name], centres, box, target, tau, horizon)

    disk = zeta("disk-0.36")
    assert np.all(disk[r <= 3.0] == -0.36) and np.all(disk[r > 3.0] == 0.0)
    assert 20 < np.count_nonzero(disk) < 36  # about pi 3^2 cells of area 1
    island = zeta("island")
    assert np.all(island[r <= 3.0] == 0.0) and np.all(island[r > 3.0] == -0.18)
    ring = zeta("ring-0.18")
    inside = (r >= 2.0) & (r <= 4.0)
    assert np.all(ring[inside] == -0.18) and np.all(ring[~inside] == 0.0)
    moved = zeta("move0.03", tau=100)  # 3 cell units along x
    r_moved = distance(centres, mod.disk_centre(mod.PATTERNS["move0.03"], target, 100, box), box)
    assert np.all(moved[r_moved <= 3.0] == -0.36) and np.all(moved[r_moved > 3.0] == 0.0)
    assert mod.disk_centre(mod.PATTERNS["move0.03"], target, 100, box) == pytest.approx(
        target + [3.0, 0.0])
    stripes = zeta("stripes-0.36")
    period = box[0] / 2  # 16 cells across: two periods of 8.6
    dx = minimum_image(np.column_stack([centres[:, 0] - target[0], 0 * r]), box)[:, 0]
    on = np.abs(dx) < period / 4  # the stripe centred on the target
    off = (np.abs(dx) > period / 4) & (np.abs(dx) < 3 * period / 4)
    assert np.all(stripes[on] == -0.36) and np.all(stripes[off] == 0.0)
    assert 0.4 < np.mean(stripes == -0.36) < 0.6
    assert np.all(zeta("anneal-up", tau=0) == pytest.approx(-0.30))
    assert np.all(zeta("anneal-up", tau=50) == pytest.approx(-0.20))
    assert np.all(zeta("anneal-down", tau=100) == pytest.approx(-0.30))
    for name, pattern in mod.PATTERNS.items():  # the model's valid range, at every time
        for tau in (0, 37, 100):
            z = mod.zeta_of(pattern, centres, box, target, tau, 100)
            assert z.shape == (len(centres),) and np.all((z >= -0.36) & (z <= 0.0)), name
