"""Episodes: determinism, pickling, the constant-zeta trajectory, spaces, info, options."""
import pickle

import gymnasium as gym
import numpy as np
import pytest
from conftest import actions, assert_same_obs, make

import vertex_env
from vertex_env import Scene, Simulation
from vertex_env.envs import ENV_IDS, NematicEnv
from vertex_env.observables import nematic_order


def test_ids_registered_on_import_and_by_module_prefix():
    for env_id in ENV_IDS:
        assert env_id in gym.registry
    env = gym.make("vertex_env:vertex_env/Nematic-v0", nx=8, ny=8)
    assert isinstance(env.unwrapped, NematicEnv)
    assert vertex_env.envs.register_envs() == list(ENV_IDS)  # idempotent, no re-registration


def run_episode(env, seed, acts):
    obs, info = env.reset(seed=seed)
    out = [(obs, 0.0, info)]
    for a in acts:
        obs, r, term, trunc, info = env.step(a)
        out.append((obs, r, info))
        if term or trunc:
            break
    return out


def test_same_seed_same_episode(env_id):
    env = make(env_id)
    acts = actions(env, 6)
    a = run_episode(env, 7, acts)
    b = run_episode(make(env_id), 7, acts)
    c = run_episode(env, 7, acts)  # the same env, reset again
    assert len(a) == len(b) == len(c) == 7
    for x, y, z in zip(a, b, c):
        assert_same_obs(x[0], y[0])
        assert_same_obs(x[0], z[0])
        assert x[1] == y[1] == z[1]
        assert x[2]["S"] == y[2]["S"] and x[2]["t1_count"] == y[2]["t1_count"]
    d = run_episode(env, 8, acts)
    assert d[0][2]["scene_seed"] != a[0][2]["scene_seed"]


def test_env_pickles_and_resumes_identically(env_id):
    env = make(env_id, episode_steps=10)
    env.reset(seed=3)
    for a in actions(env, 2, seed=1):
        env.step(a)
    clone = pickle.loads(pickle.dumps(env))
    for a in actions(env, 3, seed=2):
        o1, r1, t1, u1, i1 = env.step(a)
        o2, r2, t2, u2, i2 = clone.step(a)
        assert_same_obs(o1, o2)
        assert (r1, t1, u1) == (r2, t2, u2)
        assert i1["t1_count"] == i2["t1_count"] and i1["S"] == i2["S"]
    assert np.array_equal(env.unwrapped.sim.tissue.pos, clone.unwrapped.sim.tissue.pos)


def test_pickle_after_render_drops_the_renderer():
    env = make(render_mode="rgb_array")
    env.reset(seed=0)
    env.render()
    clone = pickle.loads(pickle.dumps(env))
    assert clone.unwrapped._renderer is None
    assert clone.render().shape == env.render().shape


@pytest.mark.parametrize("mode", ["regions", "cells"])
@pytest.mark.parametrize("env_id", ["vertex_env/Nematic-v0", "vertex_env/DefectPlacement-v0"])
def test_constant_action_reproduces_plain_simulation(env_id, mode):
    """A constant action = an unmodulated run of the core at that zeta, bit for bit."""
    env = make(env_id, action_mode=mode, episode_steps=8)
    _, info = env.reset(seed=11)
    action = np.full(env.action_space.shape, 0.5, np.float32)
    zeta = float(env.unwrapped.zeta_for_action(action).flat[0])
    for _ in range(8):
        env.step(action)
    scene = env.unwrapped.sim.scene
    assert scene.seed == info["scene_seed"]
    plain = Simulation(Scene(nx=8, ny=8, p0=scene.p0, zeta=zeta, seed=info["scene_seed"]))
    plain.run(8 * env.unwrapped.config["control_interval"])
    sim = env.unwrapped.sim
    assert sim.steps == plain.steps
    assert np.array_equal(sim.tissue.pos, plain.tissue.pos)
    assert np.array_equal(sim.tissue.tension, plain.tissue.tension)
    assert np.array_equal(sim.t1_events, plain.t1_events)


def test_default_action_is_the_scene_zeta():
    env = make()
    env.reset(seed=0)
    assert np.all(env.unwrapped.zeta_for_action(np.zeros((4, 4))) == Scene().zeta)
    a = env.unwrapped.action_for_zeta(-0.09)
    assert a.shape == (4, 4) and a.dtype == np.float32
    assert np.allclose(env.unwrapped.zeta_for_action(a), -0.09)


def test_observations_in_space_finite_and_fresh(env_id):
    env = make(env_id)
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    kept = {k: v.copy() for k, v in obs.items()}
    for a in actions(env, 4):
        new, *_ = env.step(a)
        assert env.observation_space.contains(new)
        assert all(np.all(np.isfinite(v)) for v in new.values())
    assert_same_obs(obs, kept)  # a later step never overwrites an observation handed out


def test_flat_observation_matches_dict(env_id):
    d = make(env_id)
    f = make(env_id, flat=True)
    od, _ = d.reset(seed=4)
    of, _ = f.reset(seed=4)
    assert of.shape == f.observation_space.shape and of.dtype == np.float32
    for key, (sl, shape) in f.unwrapped.flat_layout.items():
        assert np.array_equal(of[sl].reshape(shape), od[key])
    assert np.array_equal(gym.spaces.flatten(d.observation_space, od), of)


def test_info_terms_sum_to_reward_and_counts(env_id):
    env = make(env_id)
    _, info = env.reset(seed=0)
    for key in ("S", "reward_terms", "defect_count", "t1_count", "t1_step", "t", "failure"):
        assert key in info
    total_t1 = 0
    for a in actions(env, 5):
        _, r, _, _, info = env.step(a)
        assert r == pytest.approx(sum(info["reward_terms"].values()), abs=1e-12)
        assert info["S"] == pytest.approx(nematic_order(env.unwrapped.sim))
        assert info["defect_count"] >= 0
        total_t1 += info["t1_step"]
    assert info["t1_count"] == total_t1 == len(env.unwrapped.sim.t1_events)


def test_episode_truncates_after_episode_steps():
    env = make(episode_steps=3)
    env.reset(seed=0)
    flags = [env.step(env.action_space.sample())[2:4] for _ in range(3)]
    assert flags == [(False, False), (False, False), (False, True)]
    assert env.unwrapped.sim.t == pytest.approx(3.0)


def test_no_defect_finder_when_not_needed(monkeypatch):
    """Nematic-v0 with observe_defects=False never calls the finder; DefectPlacement always."""
    import vertex_env.envs.base as base

    def forbidden(sim):
        raise AssertionError("the defect finder ran")

    monkeypatch.setattr(base, "find_defects", forbidden)
    env = make(observe_defects=False)
    obs, info = env.reset(seed=0)
    assert "defects" not in obs and info["defect_count"] == -1
    for a in actions(env, 3):
        _, _, _, _, info = env.step(a)
    assert info["defect_count"] == -1
    with pytest.raises(AssertionError, match="finder ran"):
        make("vertex_env/DefectPlacement-v0").reset(seed=0)


def test_region_update_modes():
    """'step' re-bins cells in space every step; 'reset' keeps the bins of the reset."""
    a = np.zeros((4, 4), np.float32)
    a[0, 0] = -1.0  # one active region
    for mode in ("step", "reset"):
        env = make(region_update=mode, p0=3.6, zeta=-0.3, episode_steps=30, warmup=5.0)
        env.reset(seed=0)
        start = env.unwrapped._region_of_cell.copy()
        for _ in range(25):
            env.step(a)
        now = env.unwrapped._bin_cells((4, 4))
        zeta = env.unwrapped.sim.zeta
        hot = env.unwrapped.zeta_for_action(np.float32(-1.0))
        if mode == "step":
            assert np.array_equal(zeta == hot, env.unwrapped._region_of_cell == 0)
        else:
            assert np.array_equal(zeta == hot, start == 0)
            assert not np.array_equal(start, now)  # cells moved to other regions


def test_reset_options_last_one_episode_and_scene_fields():
    env = make()
    obs, _ = env.reset(seed=0, options={"p0": 3.5, "control_interval": 0.5, "nx": 10})
    assert env.unwrapped.sim.scene.p0 == 3.5 and env.unwrapped.sim.scene.nx == 10
    env.step(env.action_space.sample())
    assert env.unwrapped.sim.t == pytest.approx(0.5)
    env.reset(seed=0)
    assert env.unwrapped.sim.scene.p0 == 3.2 and env.unwrapped.sim.scene.nx == 8
    scene = Scene(nx=8, ny=10, p0=3.7)
    env = gym.make("vertex_env/Nematic-v0", scene=scene, episode_steps=2)
    env.reset(seed=0)
    assert env.unwrapped.sim.scene.ny == 10 and env.unwrapped.sim.scene.p0 == 3.7
    env.reset(seed=0, options={"scene": {"p0": 3.3}})
    assert env.unwrapped.sim.scene.p0 == 3.3 and env.unwrapped.sim.scene.ny == 10


def test_fixed_tissue_uses_scene_seed():
    env = make(fixed_tissue=True, seed=5)
    _, i1 = env.reset(seed=0)
    _, i2 = env.reset(seed=1)
    assert i1["scene_seed"] == i2["scene_seed"] == 5


def test_directed_order_definition():
    env = make("vertex_env/Nematic-v0", direction=0.3)
    obs, info = env.reset(seed=2)
    d = env.unwrapped.sim.geometry().director
    has = np.any(d != 0, axis=1)
    want = np.mean(d[has] @ np.array([np.cos(0.6), np.sin(0.6)]))
    assert info["S_direction"] == pytest.approx(want)
    assert np.allclose(obs["direction"], [np.cos(0.6), np.sin(0.6)])
    _, r, *_ = env.step(np.zeros((4, 4), np.float32))
    env2 = make("vertex_env/NematicDirected-v0")
    phis = {env2.reset(seed=s)[1]["direction"] for s in range(3)}
    assert len(phis) == 3 and all(0 <= p < np.pi for p in phis)


def test_defect_placement_reward_terms(monkeypatch):
    """placement = exp(-d^2 / 2 sigma^2) for the nearest +1; stray = -0.02 sum |q| of others."""
    import vertex_env.envs.base as base

    env = make("vertex_env/DefectPlacement-v0", target=(0.25, 0.5))
    env.reset(seed=0)
    box = env.unwrapped.sim.box
    tx, ty = 0.25 * box[0], 0.5 * box[1]
    fake = np.array([(1.0, tx + 1.0, ty, 1, -0.8),               # vortex at d = 1
                     (1.0, (tx - 3.0) % box[0], ty, 2, 0.9),     # aster at d = 3
                     (-0.5, tx, ty + 2.0, 0, 0.0),               # d = 2
                     (-1.0, (tx + box[0] / 2) % box[0], 0.0, 0, 0.0)],  # the farthest
                    dtype=base.TABLE_DTYPE)
    monkeypatch.setattr(base, "find_defects", lambda sim: fake.copy())
    obs, r, *_, info = env.step(np.zeros((4, 4), np.float32))
    terms = info["reward_terms"]
    assert terms["placement"] == pytest.approx(np.exp(-1.0 / (2 * 2.0**2)))
    assert terms["stray"] == pytest.approx(-0.02 * (1.0 + 0.5 + 1.0))
    assert info["target_distance"] == pytest.approx(1.0) and info["is_success"]
    assert np.allclose(obs["target"], [0.25, 0.5])
    # rows sorted by distance to the target, normalised positions, mask
    assert obs["defect_mask"].tolist() == [1, 1, 1, 1] + [0] * 12
    assert obs["defects"][0].tolist() == pytest.approx(
        [1.0, (tx + 1.0) / box[0], 0.5, -0.8], abs=1e-6)
    assert obs["defects"][1:4, 0].tolist() == [-0.5, 1.0, -1.0]  # d = 2, 3, then the far one
    env2 = make("vertex_env/DefectPlacement-v0", target=(0.25, 0.5), target_kind="aster")
    env2.reset(seed=0)
    _, _, _, _, info = env2.step(np.zeros((4, 4), np.float32))
    assert info["target_distance"] == pytest.approx(3.0)


def test_sync_vector_env():
    envs = gym.make_vec("vertex_env/Nematic-v0", num_envs=2, vectorization_mode="sync",
                        nx=8, ny=8, episode_steps=3)
    obs, info = envs.reset(seed=0)
    assert obs["nematic"].shape == (2, 2, 8, 8)
    assert info["scene_seed"][0] != info["scene_seed"][1]
    for _ in range(4):  # crosses an autoreset
        obs, r, term, trunc, info = envs.step(envs.action_space.sample())
    assert r.shape == (2,) and np.all(np.isfinite(r))
    envs.close()
