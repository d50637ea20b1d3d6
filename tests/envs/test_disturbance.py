"""Disturbance-v1: the hidden patch acts during the step, is never observed, and is the only
difference from the same task without it."""
import gymnasium as gym
import numpy as np
import pytest
from conftest import SMALL, same

from vertex_env.envs import ConfigError, ZetaMap

KW = dict(SMALL, onset=(2, 3), patch_radius=2.0)


def make(**kw):
    return gym.make("vertex_env/Disturbance-v1", **{**KW, **kw})


def rollout(env, n, a=0.6):
    obs, info = env.reset(seed=3)
    out = [(obs, info)]
    for _ in range(n):
        obs, r, term, trunc, info = env.step(np.full(env.action_space.shape, a, np.float32))
        out.append((obs, info))
    return out


def test_check_env():
    from gymnasium.utils.env_checker import check_env

    check_env(make().unwrapped, skip_render_check=True)


def test_patch_changes_the_tissue_only_from_onset_and_stays_hidden():
    on, off = make(), make(disturbance=False)
    a = 0.6
    ron, roff = rollout(on, 4, a), rollout(off, 4, a)
    for k in range(3):  # steps 0, 1 (and the reset): the patch is not there yet
        same(ron[k][0], roff[k][0])
    assert not ron[2][1]["disturbance_on"] and ron[3][1]["disturbance_on"]
    assert ron[3][1]["patch_cells"] > 0 and ron[3][1]["onset_step"] == 2
    pos_on, pos_off = on.unwrapped.sim.tissue.pos, off.unwrapped.sim.tissue.pos
    assert not np.array_equal(pos_on, pos_off)          # the patch moved the tissue
    same(on.unwrapped.sim.tissue.zeta, off.unwrapped.sim.tissue.zeta)  # commanded zeta, exactly
    seen = ron[-1][0]["zeta"]
    np.testing.assert_allclose(seen[seen != 0], a, atol=1e-6)  # what is seen (empty bins: 0)


def test_patch_zeta_during_the_step():
    env = make().unwrapped
    env.reset(seed=1)
    seen = []
    orig = env.engine.sims[0].step

    def spy(n):
        seen.append(env.engine.sims[0].tissue.zeta.copy())
        return orig(n)

    env.engine.sims[0].step = spy
    for _ in range(3):
        env.step(np.zeros(env.action_space.shape, np.float32))
    z0 = seen[0][0]
    np.testing.assert_allclose(z0, ZetaMap(env.config["zeta_range"]).zeta(0.0), rtol=1e-14)
    cells = env.engine.params[0]["patches"][0]["cells"]
    assert np.all(seen[1] == z0)                        # before the onset step
    np.testing.assert_allclose(seen[2][cells], z0 + 0.3, rtol=1e-14)
    rest = np.setdiff1d(np.arange(len(seen[2])), cells)
    assert np.all(seen[2][rest] == z0)


def test_vector_env_matches_single_envs():
    vec = gym.make_vec("vertex_env/Disturbance-v1", num_envs=2,
                       vectorization_mode="vector_entry_point", **KW)
    singles = [make() for _ in range(2)]
    obs, _ = vec.reset(seed=[5, 6])
    for i, e in enumerate(singles):
        o, _ = e.reset(seed=5 + i)
        same(o, {k: v[i] for k, v in obs.items()})
    rng = np.random.default_rng(0)
    for _ in range(4):
        acts = rng.uniform(-1, 1, (2,) + singles[0].action_space.shape).astype(np.float32)
        obs, rew, term, trunc, info = vec.step(acts)
        for i, e in enumerate(singles):
            o, r, t, _, inf = e.step(acts[i])
            same(o, {k: v[i] for k, v in obs.items()})
            assert r == rew[i] and inf["patch_cells"] == info["patch_cells"][i]


@pytest.mark.parametrize("bad", [dict(onset=(5, 5)), dict(patch_radius=0.0),
                                 dict(direction=0.3), dict(disturbance="yes")])
def test_bad_options_raise(bad):
    with pytest.raises(ConfigError):
        make(**bad)


def test_elongation_rate_is_the_change_of_the_grid():
    env = make()
    steps = rollout(env, 3)
    assert np.all(steps[0][0]["elongation_rate"] == 0)
    for (prev, _), (now, _) in zip(steps, steps[1:]):
        np.testing.assert_array_equal(now["elongation_rate"],
                                      np.clip(now["elongation"] - prev["elongation"], -1, 1))
    assert np.abs(steps[-1][0]["elongation_rate"]).max() > 0
    assert "elongation_rate" not in make(observe_rate=False).observation_space.spaces



def test_a_drifting_patch_moves_and_the_material_task_is_unchanged():
    still, drift = make(), make(patch_speed=0.5)
    rs, rd = rollout(still, 5), rollout(drift, 5)
    same(rs[2][0], rd[2][0])  # before the onset the two are the same episode
    centres = np.array([info["patch_centre"] for _, info in rd[3:]])
    box = np.asarray(drift.unwrapped.sim.tissue.box, float)
    step = centres[1:] - centres[:-1]
    step -= box * np.round(step / box)
    np.testing.assert_allclose(np.hypot(step[:, 0], step[:, 1]), 0.5, rtol=1e-12)
    fixed = np.array([info["patch_centre"] for _, info in rs[3:]])
    assert np.all(fixed == fixed[0])  # patch_speed = 0: where it was drawn
    np.testing.assert_array_equal(rs[3][1]["patch_centre"], rd[3][1]["patch_centre"])


def test_bad_patch_speed_raises():
    with pytest.raises(ConfigError):
        make(patch_speed=-1.0)


def test_two_patches_each_at_its_own_onset_and_overlaps_add_up():
    """TwoDisturbances-v1: each patch takes +offset on its own cells from its own onset; where
    the two overlap the offsets add; the first patch's draws are those of the one-patch task."""
    env = gym.make("vertex_env/TwoDisturbances-v1", **{**KW, "onset": (1, 4),
                                                        "patch_radius": 3.0}).unwrapped
    one = make(onset=(1, 4), patch_radius=3.0).unwrapped
    for seed in range(40):  # a seed whose two onsets differ
        env.reset(seed=seed)
        first, second = sorted(env.engine.params[0]["patches"], key=lambda q: q["onset"])
        if first["onset"] < second["onset"]:
            break
    one.reset(seed=seed)
    p1 = one.engine.params[0]["patches"][0]
    p2 = env.engine.params[0]["patches"][0]
    assert p1["onset"] == p2["onset"] and np.array_equal(p1["centre"], p2["centre"])
    seen, orig = [], env.engine.sims[0].step

    def spy(n):
        seen.append(env.engine.sims[0].tissue.zeta.copy())
        return orig(n)

    env.engine.sims[0].step = spy
    infos = []
    for _ in range(4):
        infos.append(env.step(np.zeros(env.action_space.shape, np.float32))[-1])
    z0 = seen[0]  # step 0: before either onset
    expect = np.zeros(len(z0))
    for k in range(4):
        for q in (first, second):
            if k == q["onset"]:
                expect[q["cells"]] += 0.3
        np.testing.assert_allclose(seen[k] - z0, expect, atol=1e-14)
    assert [i["patches_on"] for i in infos] == [int(k >= first["onset"]) + int(k >= second["onset"])
                                                 for k in range(4)]
    assert infos[-1]["onset_step"] == first["onset"]
    np.testing.assert_array_equal(env.sim.tissue.zeta, z0)  # the commanded zeta after the step


def test_two_disturbances_bad_patch_count():
    with pytest.raises(ConfigError, match="patches"):
        gym.make("vertex_env/TwoDisturbances-v1", **{**KW, "patches": 0})
