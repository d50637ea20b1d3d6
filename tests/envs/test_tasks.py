"""The task envs: registration, observations against independent references, time-limit
semantics, determinism, pickling, failures, rendering."""
import math
import pickle

import gymnasium as gym
import numpy as np
import pytest
from conftest import SMALL, make, same

import vertex_env
from vertex_env import observables as obs_
from vertex_env.envs import ENV_IDS, ConfigError, NematicEnv


def test_ids_registered_on_import_and_by_module_prefix():
    for env_id in ENV_IDS:
        assert env_id in gym.registry
    env = gym.make("vertex_env.envs:vertex_env/Nematic-v1", nx=8, ny=8)
    assert isinstance(env.unwrapped, NematicEnv)
    assert vertex_env.envs.register_envs() == list(ENV_IDS)  # idempotent, no re-registration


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
    env = make("vertex_env/NematicDirected-v1")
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
    env = make(control_interval=2.0, p0=3.6, zeta=-0.3)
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
        env = make(region_update=update, regions=(2, 2))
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
    env = make(action_mode="cells")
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
    env = make(max_episode_steps=3)
    env.reset(seed=0)
    a = np.zeros(env.action_space.shape, np.float32)
    flags = [env.step(a)[2:4] for _ in range(3)]
    assert flags == [(False, False), (False, False), (False, True)]
    raw = env.unwrapped  # no TimeLimit: it runs on
    raw.reset(seed=0)
    for _ in range(60):
        _, _, terminated, truncated, _ = raw.step(a)
        assert not terminated and not truncated


def test_options_of_the_removed_v0_envs_are_refused_with_their_replacement():
    with pytest.raises(ConfigError, match="max_episode_steps"):
        make(episode_steps=10)
    with pytest.raises(ConfigError, match="start_index"):
        make(fixed_tissue=True)
    env = make()
    with pytest.raises(ConfigError, match="cannot change at reset"):
        env.reset(options={"p0": 3.5})
    with pytest.raises(ConfigError, match="fixed-step"):
        make(integrator="adaptive")


def test_bad_actions_raise_before_the_tissue_moves():
    env = make()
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


def test_same_seed_same_episode_and_start_states(env_id):
    a, b = make(env_id), make(env_id)
    same(_episode(a, 7), _episode(b, 7))
    starts = {a.reset(seed=s)[1]["start_index"] for s in range(12)}
    assert len(starts) > 1  # the bank is sampled
    _, info = a.reset(seed=0, options={"start_index": 2})
    assert info["start_index"] == 2


def test_pickled_env_continues_identically(env_id):
    env = make(env_id)
    _episode(env, 3, 2)
    clone = pickle.loads(pickle.dumps(env))
    a = np.full(env.action_space.shape, 0.3, np.float32)
    for _ in range(3):
        same(env.step(a), clone.step(a))


def test_flat_observation_matches_dict_and_terms_sum_to_the_reward(env_id):
    d, f = make(env_id), make(env_id, flat=True)
    lay = d.unwrapped.flat_layout
    rng = np.random.default_rng(1)
    od, _ = d.reset(seed=5)
    of, _ = f.reset(seed=5)
    for _ in range(3):
        for key, (where, shape) in lay.items():
            np.testing.assert_array_equal(of[where].reshape(shape), od[key])
        a = rng.uniform(-1, 1, d.action_space.shape).astype(np.float32)
        od, r, _, _, info = d.step(a)
        of, rf, _, _, _ = f.step(a)
        assert r == rf == sum(info["reward_terms"].values())


# ---------------------------------------------------------------------------- failures
def test_failure_ends_the_episode_cleanly(tmp_path):
    # dt = 0.5 is far above the stable step: the tissue inverts within a few control steps
    env = make(dt=0.5, control_interval=1.0, warmup=0.0, failure_dir=str(tmp_path),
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


# ---------------------------------------------------------------------------- rendering
def test_render_marks_the_tissue(env_id):
    env = make(env_id, render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.std() > 10


def test_a_zeta_range_beyond_the_extensile_limit_warns():
    import warnings

    with pytest.warns(vertex_env.ExtensileWarning, match="zeta_range's upper end"):
        gym.make("vertex_env/Nematic-v1", zeta_range=(-0.36, 0.3), **SMALL).close()
    with warnings.catch_warnings():
        warnings.simplefilter("error", vertex_env.ExtensileWarning)
        gym.make("vertex_env/Nematic-v1", **SMALL).close()  # the default range ends at 0
