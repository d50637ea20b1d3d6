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


def test_collapse_undoes_a_longer_fold_that_raise_reports():
    """A junction of 2 l0 folded over its neighbour (a corner swept through zero angle): no
    candidate by length, so 'raise' stops; the default 'collapse' merges it and goes on."""
    for policy in ("raise", "collapse"):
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
            sim.check()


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
