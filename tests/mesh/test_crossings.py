"""Every state a call leaves is a tissue: the T1 rule collapses junctions that turn inside out,
``check()`` finds cells that are not simple polygons, and the scene's crossing policy says what a
crossing no T1 undoes does (issue: cells stay simple polygons)."""
import json
from pathlib import Path

import numpy as np
import pytest
from helpers import edges, shorten_junction

from vertex_env import NumericalInstabilityError, Scene, Simulation
from vertex_env.mesh import TopologyError
from vertex_env.mesh.build import hexagonal_lattice
from vertex_env.mesh.simplicity import crossing_cells

L0 = 0.01
J_TEST = 5  # a junction of the 4 x 4 lattice; nothing special about it

DATA = Path(__file__).resolve().parent.parent / "data"


def _lattice(**kw):
    """dt = 1e-4: the one update before a step's T1 phase does not undo what a test staged."""
    V, C, box = hexagonal_lattice(4, 4)
    kw = {"dt": 1e-4, "hold": 3e-4, **kw}
    return Simulation.from_cells(V, C, box, Scene(nx=4, ny=4, p0=3.6, zeta=0.0, **kw))


def _stage_inverted(sim, length, prev):
    """Junction J_TEST of ``length`` (negative: its ends swapped sides), remembered as ``prev``
    long at the previous step: a junction made by a resolution at l' that the last update
    carried through zero length."""
    sim.step(1)
    shorten_junction(sim, J_TEST, length)
    sim.tissue.prev_length[J_TEST] = prev


def test_check_finds_a_cell_that_crosses_itself():
    sim = _lattice()
    sim.check()
    before = edges(sim)[J_TEST].copy()
    shorten_junction(sim, J_TEST, -0.2 * L0)
    assert np.dot(edges(sim)[J_TEST], before) < 0  # staged as meant: turned inside out
    bad = crossing_cells(sim.geometry())
    cells = set(sim.junction_cells()[J_TEST].tolist())
    # the two cells the junction separates now walk a bow-tie; no other cell crosses
    assert {int(c) for c in bad} == cells
    with pytest.raises(TopologyError, match="not simple polygons"):
        sim.check()
    assert set(sim.crossing_cells().tolist()) == cells  # the public view of the same test


def test_a_junction_carried_through_zero_length_is_collapsed():
    """Longer than at the previous step (0.002 > 0.001), so 'shrinking' by its length alone is
    false; turned inside out, it collapsed, and the rule merges it."""
    sim = _lattice()
    _stage_inverted(sim, -0.2 * L0, prev=0.1 * L0)
    assert len(crossing_cells(sim.geometry())) == 2
    sim.step(1)
    assert list(sim.t1_events["junction"]) == [J_TEST]
    sim.check()


def test_the_same_junction_not_inverted_is_left_alone():
    """The control: same lengths, ends on their own sides: growing, so no T1."""
    sim = _lattice()
    _stage_inverted(sim, 0.2 * L0, prev=0.1 * L0)
    sim.step(1)
    assert len(sim.t1_events) == 0
    sim.check()


def test_a_crossing_no_t1_undoes_raises_naming_the_cells():
    """A long junction turned inside out (its ends swapped): longer than l0, no T1 candidate.
    The 'raise' policy stops at the end of the call and names the crossing cells."""
    sim = _lattice(crossings="raise")
    sim.step(1)
    shorten_junction(sim, J_TEST, -0.5)
    expected = set(crossing_cells(sim.geometry()).tolist())
    assert expected
    with pytest.raises(NumericalInstabilityError, match="crosses itself") as err:
        sim.step(1)
    assert set(err.value.cells) & expected  # the staged crossing is among the cells named
    assert err.value.reason.startswith("a cell's boundary crosses itself")


def test_allow_goes_on_and_check_says_the_state_is_no_tiling():
    sim = _lattice(crossings="allow")
    sim.step(1)
    shorten_junction(sim, J_TEST, -0.5)
    sim.step(3)
    with pytest.raises(TopologyError, match="not simple polygons"):
        sim.check()


def test_collapse_and_repair_undo_a_longer_fold_that_raise_reports():
    """A junction of 2 l0 folded over its neighbour (a corner swept through zero angle): no
    candidate by length, so 'raise' stops; 'collapse' merges it, the default 'repair' gives it
    a T1 at once, and both go on with a tiling."""
    for policy in ("raise", "collapse", "repair"):
        sim = _lattice(crossings=policy)
        sim.step(1)
        J, E = sim.junctions(), edges(sim)
        a, b = J[J_TEST]
        # fold J_TEST over the next junction counter-clockwise at its first end
        others = [k for k in np.flatnonzero(sim.junction_alive)
                  if k != J_TEST and a in J[k]]
        k = others[0]
        d = E[k] if J[k][0] == a else -E[k]
        turn = np.array([[np.cos(0.05), -np.sin(0.05)], [np.sin(0.05), np.cos(0.05)]])
        for sign in (1.0, -1.0):
            rot = turn if sign > 0 else turn.T
            new = sim.tissue.pos[a] + 2 * L0 * rot @ (d / np.linalg.norm(d))
            old = sim.tissue.pos[b].copy()
            sim.tissue.pos[b] = new  # in the frame of a (the junction does not cross the box)
            if len(crossing_cells(sim.geometry())):
                break
            sim.tissue.pos[b] = old
        assert len(crossing_cells(sim.geometry())), "the fold was not staged"
        if policy == "raise":
            with pytest.raises(NumericalInstabilityError, match="crosses itself"):
                sim.step(1)
        else:
            sim.step(1)
            assert J_TEST in sim.t1_events["junction"]
            assert sim.repair_count == (1 if policy == "repair" else 0)
            sim.check()


def test_the_default_policy_is_repair():
    assert Scene().crossings == "repair"


@pytest.mark.parametrize("length", [1.5 * L0, 2 * L0, 9 * L0, 25 * L0])
def test_repair_gives_an_inverted_junction_longer_than_l0_its_t1(length):
    """The crossing of the paper's scene: a junction longer than l0 that turned inside out
    within one step. 'raise' stops on it; 'repair' merges it at once (kind 3) into a held
    four-fold vertex, resolves it after the hold into a junction of 1.5 l0 between the cells
    that did not touch, and leaves a tiling at every step."""
    raised = _lattice(crossings="raise")
    _stage_inverted(raised, -length, prev=0.5 * L0)
    assert len(crossing_cells(raised.geometry())) == 2
    with pytest.raises(NumericalInstabilityError, match="crosses itself"):
        raised.step(1)

    sim = _lattice()
    _stage_inverted(sim, -length, prev=0.5 * L0)
    lost = set(sim.junction_cells()[J_TEST].tolist())
    sim.step(1)
    sim.check()  # closed simple cells, V - E + F = 0, areas add up to the box
    assert sim.repair_count == 1 and sim.t1_count == 1
    rep = sim.repair_events[0]
    assert rep["junction"] == J_TEST and set(rep["cells_lost"].tolist()) == lost
    assert sim.topology_events[:, 1].tolist() == [3.0]  # merged, held
    for _ in range(4):  # the hold (3e-4) is 3 steps of 1e-4
        sim.step(1)
        sim.check()
    assert sim.topology_events[:, 1].tolist() == [3.0, 2.0]
    new = int(sim.topology_events[1, 7])
    gained = set(sim.junction_cells()[new].tolist())
    assert gained == set(rep["cells_gained"].tolist()) and not gained & lost
    assert np.linalg.norm(edges(sim)[new]) == pytest.approx(1.5 * L0, rel=0.05)
    sim.step(20)  # longer than l0: the new junction is no T1 candidate again at once
    assert sim.t1_count == 1
    sim.check()


def test_a_fold_made_by_a_shorter_junction_is_left_to_the_t1_rule():
    """A junction shorter than l0 turned inside out folds the fans at its ends, and with them
    every junction there; the repair leaves them alone (the rule merges the short one)."""
    sim = _lattice()
    _stage_inverted(sim, -0.2 * L0, prev=0.1 * L0)
    sim.step(1)
    assert sim.repair_count == 0
    assert list(sim.t1_events["junction"]) == [J_TEST]
    sim.check()


def test_repair_leaves_a_junction_inverted_past_its_watch_to_the_check():
    """Only junctions shorter than 10 l0 are watched: a junction of 0.5 turned inside out is no
    numerical slip but a tissue folded over, and the check at the end of the call stops."""
    sim = _lattice()
    sim.step(1)
    shorten_junction(sim, J_TEST, -0.5)
    with pytest.raises(NumericalInstabilityError, match="crosses itself"):
        sim.step(1)
    assert sim.repair_count == 0


def test_repairs_resume_bit_for_bit_and_threads_give_the_serial_bits(tmp_path):
    """A strongly active scene at a coarse step that needs repairs: the threaded run equals the
    serial one, and save/load halfway equals the run in one go, repairs included."""
    scene = Scene(nx=16, ny=16, p0=3.2, zeta=-0.18, seed=5, dt=0.05)
    whole = Simulation(scene).run(500)
    assert whole.repair_count > 0
    whole.check()
    threaded = Simulation(scene.replace(threads=2)).run(500)
    assert np.array_equal(threaded.vertices, whole.vertices)
    half = Simulation(scene).run(250)
    half.save(tmp_path / "half.npz")
    resumed = Simulation.load(tmp_path / "half.npz").run(250)
    assert np.array_equal(resumed.vertices, whole.vertices)
    assert np.array_equal(resumed.repair_events["time"], whole.repair_events["time"])


def test_unknown_policy_is_refused():
    with pytest.raises(ValueError, match="crossings must be one of"):
        Scene(crossings="ignore")


def test_trajectory_unchanged_until_the_first_crossing_and_a_tissue_after():
    """The strongly active scene the issue found: the old core's T1 log before its first
    lasting crossing (t = 2.73) is reproduced exactly; after it, the cells stay simple."""
    ref = json.loads((DATA / "crossing_reference.json").read_text())
    sim = Simulation(Scene(**ref["scene"]))
    sim.step(280)
    old = np.array(ref["events"])
    assert np.array_equal(sim.topology_events[: len(old)], old)
    assert sim.topology_events[len(old), 0] >= 2.725  # the first difference comes at the crossing
    for _ in range(10):
        sim.step(30)
        sim.check()


@pytest.mark.parametrize("policy", ["raise", "collapse"])
def test_strongly_active_runs_leave_only_tissues(policy):
    """Every state a call returns passes check(), simplicity included, or the call raised."""
    sim = Simulation(Scene(nx=12, ny=12, p0=3.6, zeta=-0.3, seed=2, crossings=policy))
    checked = 0
    try:
        for _ in range(60):
            sim.step(25)
            sim.check()
            checked += 1
    except NumericalInstabilityError as e:
        assert "crosses itself" in str(e)
        assert e.cells
    assert checked >= 10


def test_collapse_policy_skips_free_vertex_slots():
    """Regression: the fold pass read the vertex table row of a slot a merge had freed (rows
    of free slots go stale), collapsed a junction that was not there and hung this run at
    t = 26.72. In a subprocess, so that a hang fails the test instead of stalling the suite."""
    import subprocess
    import sys

    code = ("import vertex_env as ve\n"
            "sim = ve.Simulation(ve.Scene(nx=16, ny=16, p0=3.6, zeta=-0.5, seed=2, l_new=0.02,"
            " crossings='collapse'))\n"
            "try:\n    sim.run(30.0)\nexcept ve.NumericalInstabilityError as e:\n"
            "    assert 'crosses itself' in str(e), e\n"
            "print('t', sim.t)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    assert float(out.stdout.split()[-1]) > 26.72
