"""Baselines: one interface on both routes; the feedback rule reads the observation as documented;
the single-agent and multi-agent routes run the same tissue for the same policy."""
import gymnasium as gym
import numpy as np
import pytest

import vertex_env
import vertex_env.envs  # noqa: F401  (registers the ids)
from agents import ConstantZeta, EnvSpec, FeedbackController, RandomZeta, compare, make_policy

SMALL = dict(nx=8, ny=8, regions=(4, 4), warmup=5.0, bank_size=4,
             control_interval=0.5, max_episode_steps=4)


def single(env_id="vertex_env/Nematic-v1", **kw):
    return gym.make(env_id, **{**SMALL, **kw})


def marl(env_id="vertex_env/Nematic-v1", **kw):
    return vertex_env.parallel_env(env_id, **{**SMALL, **kw})


@pytest.mark.parametrize("flat", [True, False])
def test_constant_is_the_scene_zeta(flat):
    env = single(flat=flat)
    obs, _ = env.reset(seed=0)
    a = make_policy("constant", env).act(obs)
    assert a.shape == (4, 4) and a.dtype == np.float32 and np.all(a == 0.0)  # -0.18 = action 0
    a = ConstantZeta(EnvSpec.of(env), zeta=-0.36).act(obs)
    assert np.all(a == -1.0)
    p = marl(flat=flat)
    obs, _ = p.reset(seed=0)
    a = make_policy("constant", p).act(obs["region_0_0"])
    assert a.shape == (1,) and a[0] == 0.0


def test_random_is_in_range_and_reseeded():
    env = single()
    pol = RandomZeta(EnvSpec.of(env))
    pol.reset(3)
    a = [pol.act(None) for _ in range(3)]
    pol.reset(3)
    b = [pol.act(None) for _ in range(3)]
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    assert all(env.action_space.contains(x) for x in a)


def _nematic_obs(env, q):
    """A Dict observation whose region (i, j) has uniform order q[i, j] along x."""
    obs = {k: np.zeros(s.shape, np.float32) for k, s in
           env.unwrapped.dict_observation_space.spaces.items()}
    obs["nematic"][0] = np.kron(q, np.ones((2, 2)))
    return obs


def test_feedback_more_activity_where_order_is_low():
    env = single(flat=False)
    pol = FeedbackController(EnvSpec.of(env), q_saturation=0.5)
    q = np.zeros((4, 4))
    q[0, 0], q[1, 2], q[3, 3] = 1.0, 0.25, 0.5
    a = pol.act(_nematic_obs(env, q))
    zeta = env.unwrapped.zeta_map.zeta(a)
    assert np.isclose(zeta[0, 0], -0.18) and np.isclose(zeta[3, 3], -0.18)  # ordered: calm
    assert np.isclose(zeta[1, 2], -0.27)  # half way
    assert np.isclose(zeta[2, 2], -0.36)  # disordered: most active
    # the same rule on the flat layout
    flat_env = single(flat=True)
    obs = _nematic_obs(flat_env, q)
    flat = gym.spaces.flatten(flat_env.unwrapped.dict_observation_space, obs)
    assert np.array_equal(FeedbackController(EnvSpec.of(flat_env)).act(flat), a)


def test_feedback_directed_reads_the_direction():
    env = single("vertex_env/NematicDirected-v1", flat=False, direction=np.pi / 2)
    pol = FeedbackController(EnvSpec.of(env))
    obs = _nematic_obs(env, np.ones((4, 4)))  # ordered along x ...
    obs["direction"][:] = (-1.0, 0.0)          # ... but y is requested: order 0, most active
    assert np.all(pol.act(obs) == -1.0)
    obs["direction"][:] = (1.0, 0.0)
    assert np.allclose(pol.act(obs), 0.0, atol=1e-6)


def test_feedback_placement_disk_around_the_target():
    env = single("vertex_env/DefectPlacement-v1", flat=False, nx=12, ny=12)
    pol = FeedbackController(EnvSpec.of(env), radius=4.0)
    obs = {k: np.zeros(s.shape, np.float32) for k, s in
           env.unwrapped.dict_observation_space.spaces.items()}
    obs["target"][:] = (0.5, 0.5)
    a = pol.act(obs)
    assert np.all(a[1:3, 1:3] == -1.0)  # the four regions around the centre: most active
    assert a[0, 0] == 1.0 and a[3, 0] == 1.0  # far away: passive


@pytest.mark.parametrize("env_id", ["vertex_env/Nematic-v1", "vertex_env/NematicDirected-v1",
                                    "vertex_env/DefectPlacement-v1",
                                    "vertex_env/Disturbance-v1"])
def test_routes_agree(env_id):
    """Every baseline drives the same tissue through the same zeta in both routes."""
    seeds = (0, 1)
    policies = {"constant": "constant", "random": "random", "feedback": "feedback"}
    a = compare(policies, env_id, SMALL, seeds)
    b = compare(policies, env_id, SMALL, seeds, marl=True)
    for ra, rb in zip(a, b):
        for ea, eb in zip(ra.episodes, rb.episodes):
            assert np.isclose(ea["return"], eb["return"], rtol=1e-6, atol=1e-9), ra.policy
            assert ea["final_S"] == eb["final_S"]


def test_unknown_baseline():
    with pytest.raises(ValueError, match="baselines are"):
        make_policy("clever", single())
