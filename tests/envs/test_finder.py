"""The windowed defect finder of DefectPlacement-v1 against the whole-tissue finder of
``observables``: identical on the whole box, and near the target on warmed-up tissues."""
import numpy as np
import pytest

import vertex_env as ve
from vertex_env import observables as obs_
from vertex_env.envs.finder import find_near


@pytest.fixture(scope="module")
def tissues():
    out = []
    for seed in range(3):
        # the tissues the window measurement below was made on: under the default crossing
        # repair seeds 0 and 2 take 3 and 7 repairs by t = 60 and end elsewhere, and there one
        # +1 defect's window of radius 6 finds it 5.2 away: a limit of the window, not tested here
        sim = ve.Simulation(ve.Scene(nx=16, ny=16, dt=0.05, seed=seed, crossings="raise"))
        sim.run(60.0)
        out.append(sim)
    return out


def _by_core(table):
    return {int(r["core_vertex"]): r for r in table}


def test_the_whole_box_gives_the_paper_finder(tissues):
    for sim in tissues:
        ref = obs_.defect_table(sim)
        mine = find_near(sim, (0.0, 0.0), 1e3)
        assert len(ref) == len(mine) > 0
        a, b = _by_core(ref), _by_core(mine)
        assert a.keys() == b.keys()
        for core in a:
            assert a[core]["charge"] == b[core]["charge"] and a[core]["kind"] == b[core]["kind"]
            np.testing.assert_allclose([b[core]["x"], b[core]["y"], b[core]["alignment"]],
                                       [a[core]["x"], a[core]["y"], a[core]["alignment"]],
                                       atol=1e-9)


def _offset_of_nearest_plus_one(sim, p, radius):
    box = sim.tissue.box
    mine = find_near(sim, np.array([p["x"], p["y"]]) + 0.5, radius)
    d = np.stack([mine["x"], mine["y"]], axis=1) - [p["x"], p["y"]]
    d -= box * np.round(d / box)
    d = np.hypot(d[:, 0], d[:, 1])[mine["charge"] == 1.0]
    return d.min() if len(d) else np.inf


def test_near_the_target_the_window_agrees(tissues):
    # every +1 defect of the paper's finder, with the target 0.7 from it: a window of radius 6
    # finds it exactly; the env's default 4 finds it within half a cell (measured: 7 of these 8
    # exactly, one 0.32 away, its group cut by the window)
    offsets4, offsets6 = [], []
    for sim in tissues:
        ref = obs_.defect_table(sim)
        for p in ref[ref["charge"] == 1.0]:
            offsets4.append(_offset_of_nearest_plus_one(sim, p, 4.0))
            offsets6.append(_offset_of_nearest_plus_one(sim, p, 6.0))
    assert len(offsets6) >= 5
    assert max(offsets6) < 1e-9
    assert max(offsets4) < 0.5 and np.mean(np.array(offsets4) < 1e-9) >= 0.75


def test_the_finder_keeps_no_state(tissues):
    sim = tissues[0]
    first = find_near(sim, (3.0, 4.0), 4.0)
    find_near(sim, (9.0, 1.0), 6.0)
    again = find_near(sim, (3.0, 4.0), 4.0)
    np.testing.assert_array_equal(first, again)


@pytest.mark.parametrize("flat", [False, True])
def test_the_observation_holds_the_defects_near_the_target(flat):
    # the table of the observation is the window finder's, nearest first; it was empty (all
    # zeros) in every Dict observation until the row count stopped being read from the order
    # of the two slices in the buffer
    from vertex_env.envs import DefectPlacementEnv

    env = DefectPlacementEnv(nx=12, ny=12, warmup=20.0, bank_size=2, control_interval=1.0,
                             flat=flat, finder_radius=6.0)
    obs, info = env.reset(seed=3)
    lay = env.flat_layout if flat else None

    def field(key):
        if lay is None:
            return np.asarray(obs[key])
        where, shape = lay[key]
        return np.asarray(obs)[where].reshape(shape)

    for _ in range(3):
        obs, _, _, _, info = env.step(env.action_space.sample() * 0)
        sim = env.engine.sims[0]
        target = info["target"]
        ref = find_near(sim, target, 6.0)
        mask, table = field("defect_mask"), field("defects")
        n = min(len(ref), len(mask))
        assert n > 0 and mask[:n].all() and not mask[n:].any()
        d = np.hypot(*[(ref[k] - target[i] + sim.box[i] / 2) % sim.box[i] - sim.box[i] / 2
                       for i, k in enumerate(("x", "y"))])
        near = np.sort(d)[:n]
        got = np.hypot(*[(table[:n, 1 + i] * sim.box[i] - target[i] + sim.box[i] / 2)
                         % sim.box[i] - sim.box[i] / 2 for i in range(2)])
        np.testing.assert_allclose(got, near, atol=1e-5)
        assert sorted(table[:n, 0]) == sorted(ref["charge"][np.argsort(d)[:n]])
