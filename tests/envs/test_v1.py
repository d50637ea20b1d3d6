"""The -v1 envs: observations against independent references, time-limit semantics,
determinism, pickling, failures, the checkers, and v0 left as it was."""
import hashlib
import math
import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from conftest import make_v1, same
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env
from test_checkers import SB3_DICT_ADVISORIES

import vertex_env
from vertex_env import observables as obs_
from vertex_env.envs import ConfigError


def _bins(points, box, shape):
    gy, gx = shape
    p = np.mod(points, box)
    ix = np.minimum((p[:, 0] * (gx / box[0])).astype(int), gx - 1)
    iy = np.minimum((p[:, 1] * (gy / box[1])).astype(int), gy - 1)
    return iy, ix


def _mean_grid(iy, ix, values, shape):
    total, count = np.zeros(shape), np.zeros(shape)
    np.add.at(total, (iy, ix), values)
    np.add.at(count, (iy, ix), 1.0)
    return total / np.maximum(count, 1.0)


def test_observation_and_info_match_the_observables():
    env = make_v1("vertex_env/NematicDirected-v1")
    u = env.unwrapped
    obs, info = env.reset(seed=4)
    rng = np.random.default_rng(0)
    for _ in range(4):
        obs, reward, terminated, truncated, info = env.step(
            rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))
    sim = u.sim
    geom = sim.geometry()
    box = sim.tissue.box
    iy, ix = _bins(geom.centre, box, (8, 8))
    np.testing.assert_allclose(obs["nematic"][0], _mean_grid(iy, ix, geom.director[:, 0], (8, 8)),
                               atol=1e-6)
    np.testing.assert_allclose(obs["nematic"][1], _mean_grid(iy, ix, geom.director[:, 1], (8, 8)),
                               atol=1e-6)
    np.testing.assert_allclose(obs["elongation"], _mean_grid(iy, ix, geom.elongation, (8, 8)),
                               atol=1e-6)
    zn = np.clip((sim.zeta - (-0.36)) / 0.36 * 2 - 1, -1, 1)
    np.testing.assert_allclose(obs["zeta"], _mean_grid(iy, ix, zn, (8, 8)), atol=1e-6)
    q = obs_.fine_charges(sim)
    vy, vx = _bins(sim.vertices, box, (8, 8))
    charge = np.zeros((8, 8))
    np.add.at(charge, (vy, vx), q)
    np.testing.assert_array_equal(obs["charge"], np.clip(charge, -2, 2).astype(np.float32))
    assert info["fine_charges"] == int(np.count_nonzero(q))
    assert info["S"] == obs_.nematic_order(sim)
    phi = info["direction"]
    d = geom.director[(geom.director != 0).any(axis=1)]
    assert info["S_direction"] == pytest.approx(np.mean(d @ [math.cos(2 * phi), math.sin(2 * phi)]),
                                                abs=1e-12)
    assert reward == info["reward_terms"]["order"] == info["S_direction"]
    np.testing.assert_allclose(obs["direction"], [math.cos(2 * phi), math.sin(2 * phi)],
                               rtol=1e-6)
    kappa = geom.elongation[:, None] * geom.director
    assert info["S_kappa"] == pytest.approx(np.hypot(*kappa.mean(axis=0)), abs=1e-12)
    assert "time" not in obs


def test_t1_counts_and_zeta_follow_the_simulation():
    env = make_v1(control_interval=2.0, p0=3.6, zeta=-0.3)
    u = env.unwrapped
    _, info = env.reset(seed=1)
    start = len(u.sim.t1_events)
    total = 0
    for k in range(6):
        action = np.full(env.action_space.shape, -1.0 + 0.4 * k, np.float32)
        _, _, _, _, info = env.step(action)
        total += info["t1_step"]
        np.testing.assert_array_equal(u.sim.zeta, np.full(64, u.zeta_map.zeta(action[0, 0])))
    assert info["t1_count"] == total == len(u.sim.t1_events) - start > 0


def test_regions_follow_the_cells_or_stay():
    for update in ("step", "reset"):
        env = make_v1(region_update=update, regions=(2, 2))
        u = env.unwrapped
        env.reset(seed=2)
        first = u.region_of_cell
        action = np.array([[-1.0, -0.5], [0.5, 1.0]], np.float32)
        for _ in range(3):
            env.step(action)
        now = u.region_of_cell
        iy, ix = _bins(u.sim.geometry().centre, u.sim.tissue.box, (2, 2))
        if update == "reset":
            np.testing.assert_array_equal(now, first)
        else:
            np.testing.assert_array_equal(now, iy * 2 + ix)
        env.close()


def test_cells_action_mode():
    env = make_v1(action_mode="cells")
    assert env.action_space.shape == (64,)
    env.reset(seed=0)
    a = np.linspace(-1, 1, 64).astype(np.float32)
    env.step(a)
    np.testing.assert_array_equal(env.unwrapped.sim.zeta, env.unwrapped.zeta_map.zeta(a))


# ---------------------------------------------------------------------------- time limit
def test_horizon_is_registered_and_the_env_never_truncates():
    for env_id, horizon in (("vertex_env/Nematic-v1", 50), ("vertex_env/DefectPlacement-v1", 100)):
        assert gym.spec(env_id).max_episode_steps == horizon
        assert gym.spec(env_id).vector_entry_point is not None
    env = make_v1(max_episode_steps=3)
    env.reset(seed=0)
    a = np.zeros(env.action_space.shape, np.float32)
    flags = [env.step(a)[2:4] for _ in range(3)]
    assert flags == [(False, False), (False, False), (False, True)]
    raw = env.unwrapped  # no TimeLimit: it runs on
    raw.reset(seed=0)
    for _ in range(60):
        _, _, terminated, truncated, _ = raw.step(a)
        assert not terminated and not truncated


def test_v0_only_options_are_refused_with_their_replacement():
    with pytest.raises(ConfigError, match="max_episode_steps"):
        make_v1(episode_steps=10)
    with pytest.raises(ConfigError, match="start_index"):
        make_v1(fixed_tissue=True)
    env = make_v1()
    with pytest.raises(ConfigError, match="cannot change at reset"):
        env.reset(options={"p0": 3.5})
    with pytest.raises(ConfigError, match="fixed-step"):
        make_v1(integrator="adaptive")


def test_bad_actions_raise_before_the_tissue_moves():
    env = make_v1()
    env.reset(seed=0)
    t = env.unwrapped.sim.t
    for bad in (np.zeros((3, 3), np.float32), np.full((4, 4), np.nan, np.float32),
                np.zeros((4, 4), np.int64), "a"):
        with pytest.raises(ValueError):
            env.unwrapped.step(bad)
    assert env.unwrapped.sim.t == t


# ---------------------------------------------------------------------------- determinism
def _episode(env, seed, n=5):
    out = [env.reset(seed=seed)]
    rng = np.random.default_rng(seed)
    for _ in range(n):
        out.append(env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32)))
    return out


def test_same_seed_same_episode_and_start_states(v1_id):
    a, b = make_v1(v1_id), make_v1(v1_id)
    same(_episode(a, 7), _episode(b, 7))
    starts = {a.reset(seed=s)[1]["start_index"] for s in range(12)}
    assert len(starts) > 1  # the bank is sampled
    _, info = a.reset(seed=0, options={"start_index": 2})
    assert info["start_index"] == 2


def test_pickled_env_continues_identically(v1_id):
    env = make_v1(v1_id)
    _episode(env, 3, 2)
    clone = pickle.loads(pickle.dumps(env))
    a = np.full(env.action_space.shape, 0.3, np.float32)
    for _ in range(3):
        same(env.step(a), clone.step(a))


# ---------------------------------------------------------------------------- failures
def test_failure_ends_the_episode_cleanly(tmp_path):
    # dt = 0.5 is far above the stable step: the tissue inverts within a few control steps
    env = make_v1(dt=0.5, control_interval=1.0, warmup=0.0, failure_dir=str(tmp_path),
                  max_episode_steps=200)
    env.reset(seed=1)
    a = np.full(env.action_space.shape, -1.0, np.float32)
    for _ in range(200):
        obs, reward, terminated, truncated, info = env.step(a)
        if terminated:
            break
    assert terminated and not truncated
    assert info["failure"] and "failure_message" in info and reward == -1.0
    assert info["reward_terms"]["failure"] == -1.0
    assert all(np.isfinite(v).all() for v in obs.values())
    ckpt = vertex_env.Simulation.load(info["failure_checkpoint"])
    with pytest.raises(vertex_env.NumericalInstabilityError):
        ckpt.step(env.unwrapped.engine.n_interval)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(a)
    env.reset(seed=2)  # a new episode starts cleanly
    assert env.unwrapped.failure is None


# ---------------------------------------------------------------------------- checkers
@pytest.mark.parametrize("flat", [False, True])
def test_gymnasium_check_env(v1_id, flat):
    env = make_v1(v1_id, flat=flat, render_mode="rgb_array")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        gym_check_env(env.unwrapped)
    # the checker also tries render_mode="human": headless, our one warning says so
    assert [str(w.message) for w in caught if "render_mode='human'" not in str(w.message)] == []


def test_sb3_check_env(v1_id):
    flat = make_v1(v1_id, flat=True)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sb3_check_env(flat.unwrapped)
    assert [str(w.message) for w in caught] == []
    d = make_v1(v1_id)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sb3_check_env(d.unwrapped)
    assert [str(w.message) for w in caught
            if not any(s in str(w.message) for s in SB3_DICT_ADVISORIES)] == []


def test_render_marks_the_tissue(v1_id):
    env = make_v1(v1_id, render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.std() > 10


# ---------------------------------------------------------------------------- v0 unchanged
# Recorded with the v0 env code of main at b21eb8d (before v1) on the core of main at 11d1d81
# (whose T1 phase at the end of each step changed the 12x12 trajectory; the 8x8 ones were the
# same before): the v0 envs must keep these bits. A core change that changes trajectories
# (tests/simulation/test_digests.py says so) changes them too; record them again then.
V0_DIGESTS = {
    ("vertex_env/Nematic-v0", ()): "b57dffd08858d8ee",
    ("vertex_env/NematicDirected-v0", (("observe_defects", False),)): "e46d1b0a391eb213",
    ("vertex_env/DefectPlacement-v0", (("nx", 12), ("ny", 12))): "83c313c52b74a7d2",
}


@pytest.mark.parametrize("key", list(V0_DIGESTS))
def test_v0_envs_are_unchanged(key):
    env_id, extra = key
    kw = {"nx": 8, "ny": 8, "flat": True, "episode_steps": 6, **dict(extra)}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env = gym.make(env_id, **kw)
    h = hashlib.sha1()
    env.reset(seed=3)
    rng = np.random.default_rng(1)
    for _ in range(6):
        obs, r, _, _, _ = env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))
        h.update(np.ascontiguousarray(obs).tobytes())
        h.update(np.float64(r).tobytes())
    assert h.hexdigest()[:16] == V0_DIGESTS[key]
