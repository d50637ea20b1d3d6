"""The T1 rule step by step on small hand-built tissues (MODEL.md, "T1 transitions").

Timeline of one T1, as seen between ``sim.step(1)`` calls: the scan at the start of a step
looks at the positions the previous step produced, so a junction observed below ``l0`` and
shrinking merges in the next call; the four-fold vertex is seen for round(hold / dt) = 3
observations, and the call after that resolves it.
"""
import numpy as np
import pytest
from helpers import (
    cell_centre,
    degrees,
    edges,
    hex_with_short_junction,
    lengths,
    min_image,
    n_holds,
    shared_junctions,
    shorten_junction,
    sides,
)

from vertex_env import Scene, Simulation
from vertex_env.mesh.build import hexagonal_lattice

L0, L_NEW = 0.01, 0.001
J_TEST = 5  # a junction of the 4 x 4 lattice; nothing special about it


def _ring_cells(sim, j):
    """(cells_lost, cells_gained) a T1 of junction j would give, read from the topology."""
    JC = sim.junction_cells()
    lost = set(JC[j])
    a, b = sim.junctions()[j]
    def cells_at(v):
        return {int(c) for c, ring in enumerate(sim.cells()) if v in ring}

    gained = (cells_at(a) | cells_at(b)) - lost
    return lost, gained


def _merge_events(sim):
    ev = sim.topology_events
    return ev[ev[:, 1] == 1]


def _resolve_events(sim):
    ev = sim.topology_events
    return ev[ev[:, 1] == 2]


# ---------------------------------------------------------------------------- one T1, paper dt
def test_one_t1_and_its_four_fold_hold_step_by_step():
    sc = Scene(nx=4, ny=4, p0=3.6, zeta=0.0, perturbation=0.0)
    V, C, box = hex_with_short_junction(4, 4, J_TEST, 0.03, sc)
    sim = Simulation.from_cells(V, C, box, sc)
    j = J_TEST
    rng = np.random.default_rng(1)
    sim.tissue.tension[:] = rng.uniform(0.0, 0.05, len(sim.tensions))
    sim.tissue.tension[j] = 0.5  # a contractile junction: it shrinks steadily
    lost, gained = _ring_cells(sim, j)
    sides0 = sides(sim)
    a, b = sim.junctions()[j]
    hold_steps = round(sc.hold / sc.dt)
    assert hold_steps == 3

    # shrink until the rule fires: a step ends with its T1 phase, so the merge comes in the
    # very step whose update takes the junction below l0 (shrinking); every state a call
    # left before that had it at l0 or longer
    history = [lengths(sim)[j]]
    while sim.junction_alive[j]:
        gamma_before = sim.tensions
        sim.step(1)
        sim.check()
        assert sim.steps < 40, "junction never merged"
        if sim.junction_alive[j]:
            history.append(lengths(sim)[j])
            assert len(_merge_events(sim)) == 0
    assert min(history) >= L0 and np.all(np.diff(history) < 0), np.round(history, 5)
    merge_step = sim.steps  # the call that merged
    assert merge_step == len(history)
    # lengths 0.030, 0.028, ..., 0.0103, then 0.0073 in the 9th step, which merges (t = 0.09)
    assert merge_step == 9, np.round(history, 5)

    ev = sim.t1_events
    assert len(ev) == 1
    assert ev["time"][0] == pytest.approx(merge_step * sc.dt, abs=1e-12)
    assert ev["junction"][0] == j
    assert set(ev["cells_lost"][0]) == lost and set(ev["cells_gained"][0]) == gained
    v = int(ev["vertex"][0])
    assert v in (a, b)
    # the slot is dead and its tension cleared; every other junction kept its own tension
    assert not sim.junction_alive[j] and np.all(sim.junctions()[j] == -1)
    assert np.all(sim.junction_cells()[j] == -1) and sim.tensions[j] == 0.0
    others = sim.junction_alive
    assert np.allclose(sim.tensions[others], gamma_before[others] * (1 - sc.dt), rtol=1e-12)
    # the cells that lose contact lost a side at the merge; the others not yet
    s = sides(sim)
    for c in range(len(s)):
        assert s[c] == sides0[c] - (c in lost)

    # held for exactly hold/dt observations
    deg4 = []
    while True:
        deg = degrees(sim)
        deg4.append(bool(deg[v] == 4))
        if not deg4[-1]:
            break
        assert n_holds(sim) == 1 and np.sum(deg == 4) == 1
        assert len(_resolve_events(sim)) == 0
        sim.step(1)
        sim.check()
        assert sim.steps < merge_step + 10
    assert deg4 == [True] * hold_steps + [False]
    assert sim.steps == merge_step + hold_steps
    assert np.all(degrees(sim)[sim.vertex_alive] == 3)

    res = _resolve_events(sim)
    assert len(res) == 1
    assert res[0, 0] == pytest.approx(ev["time"][0] + sc.hold, abs=1e-12)
    k = int(res[0, 7])
    assert set(res[0, 3:5].astype(int)) == lost and set(res[0, 5:7].astype(int)) == gained
    # lost cells no longer touch, gained cells share exactly the new junction
    c1, c2 = sorted(lost)
    assert len(shared_junctions(sim, c1, c2)) == 0
    g1, g2 = sorted(gained)
    assert list(shared_junctions(sim, g1, g2)) == [k]
    assert set(sim.junction_cells()[k]) == gained
    assert v in sim.junctions()[k]
    # new junction: tension 0 and exactly l' long (the resolution ends the step)
    assert sim.tensions[k] == 0.0
    L = lengths(sim)[k]
    assert L == pytest.approx(sc.l_new, rel=1e-9), L
    # net side changes -1, -1, +1, +1
    s = sides(sim)
    for c in range(len(s)):
        assert s[c] == sides0[c] - (c in lost) + (c in gained)
    assert s.sum() == sides0.sum()
    # the tissue goes on
    sim.step(20)
    sim.check()


def test_t1_transition_at_tiny_dt_gives_the_exact_new_junction():
    """With dt = 1e-6 the one Euler update after a resolution moves vertices by ~1e-6, so the
    new junction is seen as created: length l', centred on the four-fold vertex, pointing along
    the line between the centres of the cells that lost contact (MODEL.md Decision)."""
    dt = 1e-6
    sc = Scene(nx=8, ny=8, p0=3.6, zeta=-0.3, perturbation=0.2, seed=3, dt=dt, hold=3 * dt)
    sim = Simulation(sc)
    rng = np.random.default_rng(0)
    sim.tissue.tension[:] = rng.uniform(-0.2, 0.2, len(sim.tensions))
    # four junctions far apart (no shared cell): all merge in the same step
    JC = sim.junction_cells()
    J = sim.junctions()
    chosen = []
    used_cells = set()
    for j in range(len(J)):
        lost, gained = _ring_cells(sim, j)
        cells = lost | gained
        if cells & used_cells:
            continue
        nbrs = {int(c) for jj in range(len(J)) if set(JC[jj]) & cells for c in JC[jj]}
        if nbrs & used_cells:
            continue
        chosen.append(j)
        used_cells |= nbrs
        if len(chosen) == 4:
            break
    assert len(chosen) == 4
    info = {}
    for j in chosen:
        info[j] = dict(lost=_ring_cells(sim, j)[0], gained=_ring_cells(sim, j)[1],
                       old=edges(sim)[j].copy())
        shorten_junction(sim, j, 0.5 * L0)
    sim.check()
    mid = {j: sim.tissue.pos[sim.junctions()[j][0]] + 0.5 * edges(sim)[j] for j in chosen}
    sim.step(1)
    ev = sim.t1_events
    assert sorted(ev["junction"]) == sorted(chosen)
    four = {}
    for row in ev:
        j = int(row["junction"])
        v = int(row["vertex"])
        four[j] = v
        assert degrees(sim)[v] == 4
        # merged at the junction's midpoint (plus one Euler step of ~1e-6)
        assert np.linalg.norm(min_image(sim.tissue.pos[v] - mid[j], sim.box)) < 1e-5
    sim.step(2)
    assert n_holds(sim) == 4
    before = {j: sim.tissue.pos[v].copy() for j, v in four.items()}
    gamma_before = sim.tensions
    sim.step(1)
    sim.check()
    assert n_holds(sim) == 0
    res = _resolve_events(sim)
    assert len(res) == 4
    angles_rule, angles_perp = [], []
    for row in res:
        v, k = int(row[2]), int(row[7])
        j = next(jj for jj, vv in four.items() if vv == v)
        assert set(row[3:5].astype(int)) == info[j]["lost"]
        assert set(sim.junction_cells()[k]) == info[j]["gained"]
        a, b = sim.junctions()[k]
        e = edges(sim)[k]
        assert abs(np.linalg.norm(e) - L_NEW) < 1e-2 * L_NEW
        centre = sim.tissue.pos[a] + 0.5 * e
        assert np.linalg.norm(min_image(centre - before[j], sim.box)) < 1e-5
        # direction: centres of the lost cells, taken with the four-fold vertex in place
        m = sim.tissue.pos[a] + 0.5 * e
        cA, cB = (cell_centre(sim, c, {a: m, b: m}) for c in sorted(info[j]["lost"]))
        d = min_image(cB - cA, sim.box)
        u = e / np.linalg.norm(e)
        angles_rule.append(abs(u[0] * d[1] - u[1] * d[0]) / np.linalg.norm(d))
        o = info[j]["old"] / np.linalg.norm(info[j]["old"])
        angles_perp.append(abs(np.dot(u, o)))  # the alternative rule: perpendicular to the old one
        # new junction starts with zero tension (one Euler step of the relaxation at most)
        assert abs(sim.tensions[k]) <= dt * abs(sc.zeta) * 1.0001
    print("sin(angle) to the centre line:", np.round(angles_rule, 6),
          "cos(angle) to the old junction:", np.round(angles_perp, 6))
    assert max(angles_rule) < 2e-3
    assert max(angles_perp) > 1e-2, "test cannot tell the rule from 'perpendicular to the old'"
    # every other junction kept its tension (up to one relaxation step)
    alive = sim.junction_alive
    keep = alive & np.isin(np.arange(len(alive)), [int(r[7]) for r in res], invert=True)
    assert np.all(np.abs(sim.tensions[keep] - gamma_before[keep]) < 2 * dt)


# ---------------------------------------------------------------------------- the rule's conditions
def _lattice_sim(nx=4, ny=4, **kw):
    """The regular lattice, stepped with dt = 1e-4 (hold = 3 steps): a position written
    between calls is moved by one update before the step's T1 phase sees it, and at this dt
    that update is too small to undo the staging (at dt = 0.01 a junction staged at l0/2
    relaxes back past l0 in one step)."""
    V, C, box = hexagonal_lattice(nx, ny)
    kw = {"dt": 1e-4, "hold": 3e-4, **kw}
    return Simulation.from_cells(V, C, box, Scene(nx=nx, ny=ny, p0=3.6, zeta=0.0, **kw))


def test_short_but_not_shrinking_junction_does_not_t1():
    sc = Scene(nx=4, ny=4, p0=3.6, zeta=0.0)
    V, C, box = hex_with_short_junction(4, 4, J_TEST, 0.5 * L0, sc)
    sim = Simulation.from_cells(V, C, box, sc)  # built short: not shorter than "before"
    sim.tissue.tension[J_TEST] = -1.0  # and it grows
    L = lengths(sim)[J_TEST]
    sim.step(1)
    assert lengths(sim)[J_TEST] > L
    sim.step(1)
    assert len(sim.topology_events) == 0


def test_junction_shortened_below_l0_merges_on_the_next_step():
    sim = _lattice_sim()
    sim.step(1)
    shorten_junction(sim, J_TEST, 0.5 * L0)
    sim.step(1)
    assert list(sim.t1_events["junction"]) == [J_TEST]


def test_a_junction_just_above_l0_does_not_merge():
    sim = _lattice_sim()
    sim.step(1)
    shorten_junction(sim, J_TEST, 1.5 * L0)
    sim.tissue.tension[J_TEST] = 0.0
    sim.step(1)
    assert len(sim.t1_events) == 0


@pytest.mark.parametrize("shorter", [0, 1])
def test_candidates_are_merged_shortest_first(shorter):
    """Two junctions at one vertex, both short and shrinking: only the shorter merges (the other
    then touches a four-fold vertex)."""
    sim = _lattice_sim()
    sim.step(1)
    J = sim.junctions()
    j1 = J_TEST
    a, b = J[j1]
    j2 = next(k for k in range(len(J)) if k != j1 and b in J[k])
    c = J[j2][0] if J[j2][1] == b else J[j2][1]
    pos = sim.tissue.pos
    la, lc = (0.004, 0.006) if shorter == 0 else (0.006, 0.004)
    for far, length in ((a, la), (c, lc)):
        d = min_image(pos[far] - pos[b], sim.box)
        pos[far] = pos[b] + d / np.linalg.norm(d) * length
    sim.check()
    sim.step(1)
    assert list(sim.t1_events["junction"]) == [j1 if shorter == 0 else j2]
    assert n_holds(sim) == 1


def test_a_junction_touching_a_four_fold_vertex_cannot_t1():
    sim = _lattice_sim(hold=0.1)  # 10 steps of hold
    sim.step(1)
    shorten_junction(sim, J_TEST, 0.5 * L0)
    sim.step(1)
    v = int(sim.t1_events["vertex"][0])
    assert degrees(sim)[v] == 4
    J = sim.junctions()
    touching = [k for k in np.flatnonzero(sim.junction_alive) if v in J[k]]
    assert len(touching) == 4
    j2 = touching[0]
    far = J[j2][0] if J[j2][1] == v else J[j2][1]
    pos = sim.tissue.pos
    for length in (0.006, 0.005, 0.004, 0.003, 0.002):
        # a candidate in every other respect: below l0 and shorter than at the last scan
        d = min_image(pos[far] - pos[v], sim.box)
        pos[far] = pos[v] + d / np.linalg.norm(d) * length
        assert lengths(sim)[j2] < min(L0, sim.tissue.prev_length[j2])
        sim.check()
        sim.step(1)
        assert len(sim.t1_events) == 1, "a junction touching a four-fold vertex merged"
        assert degrees(sim)[v] == 4
    sim.check()


def test_the_junction_of_a_three_sided_cell_does_not_t1():
    """Only area elasticity and the T1 rule act, at dt = 1e-4 (see ``_lattice_sim``): staged
    shapes then barely move; l' = 2 l0, so a new junction that shrinks a little is no candidate
    (with l' < l0 any shrinking makes it one at once: T1 flicker)."""
    V, C, box = hexagonal_lattice(6, 6)
    sim = Simulation.from_cells(V, C, box, Scene(nx=6, ny=6, p0=3.6, zeta=0.0, dt=1e-4,
                                                 hold=3e-4, l_new=2 * L0,
                                                 effects=("area", "t1")))
    X = 14
    J, JC = sim.junctions(), sim.junction_cells()
    ring = list(sim.cells()[X])
    around = [k for k in range(len(J)) if X in JC[k]]
    # the junctions of X in ring order, then every other one: three T1s make X a triangle
    around.sort(key=lambda k: min(ring.index(J[k][0]), ring.index(J[k][1]))
                if abs(ring.index(J[k][0]) - ring.index(J[k][1])) == 1 else len(ring))
    for k in around[::2]:
        shorten_junction(sim, k, 0.5 * L0)
    sim.step(4)
    sim.step(30)
    sim.check()
    assert len(sim.t1_events) == 3 and n_holds(sim) == 0
    assert sides(sim)[X] == 3
    tri = [k for k in np.flatnonzero(sim.junction_alive) if X in sim.junction_cells()[k]]
    assert len(tri) == 3
    # a control junction far from X, of two cells with more than three sides
    far_cells = {c for c in range(36) if np.linalg.norm(
        min_image(cell_centre(sim, c) - cell_centre(sim, X), sim.box)) > 2.5}
    control = next(k for k in np.flatnonzero(sim.junction_alive)
                   if set(sim.junction_cells()[k]) <= far_cells
                   and all(sides(sim)[c] > 3 for c in sim.junction_cells()[k]))
    shorten_junction(sim, tri[0], 0.8 * L0)
    shorten_junction(sim, control, 0.8 * L0)
    sim.check()
    sim.step(1)
    merged = list(sim.t1_events["junction"][3:])
    assert merged == [control], merged
    assert sim.junction_alive[tri[0]] and sides(sim)[X] == 3


def test_junction_of_a_resolved_vertex_waits_one_step():
    """A junction touching a vertex changed in this step's T1 phase (here: split by a
    resolution) is not merged in the same step, but is in the next if still a candidate."""
    sim = _lattice_sim()
    sim.step(1)
    shorten_junction(sim, J_TEST, 0.5 * L0)
    sim.step(1)
    v = int(sim.t1_events["vertex"][0])
    sim.step(2)  # the next call resolves v
    assert degrees(sim)[v] == 4
    J = sim.junctions()
    touching = [k for k in np.flatnonzero(sim.junction_alive) if v in J[k]]
    # stage: a touching junction that will be short and shrinking at the resolution step
    j2 = touching[0]
    far = J[j2][0] if J[j2][1] == v else J[j2][1]
    pos = sim.tissue.pos
    d = min_image(pos[far] - pos[v], sim.box)
    pos[far] = pos[v] + d / np.linalg.norm(d) * 0.004
    scanned_before = sim.tissue.prev_length[j2]
    sim.step(1)
    assert len(_resolve_events(sim)) == 1
    # prev_length holds what this step's scan measured (after the resolution): a candidate in
    # every respect but having a vertex changed in this step
    scanned = sim.tissue.prev_length[j2]
    assert scanned < L0 and scanned < scanned_before
    assert sim.junction_alive[j2] and len(sim.t1_events) == 1  # it waited
    sim.check()
    # next step, short and shrinking again: now it merges
    shorten_junction(sim, j2, 0.5 * min(L0, scanned))
    sim.step(1)
    assert list(sim.t1_events["junction"]) == [J_TEST, j2]
    sim.check()
