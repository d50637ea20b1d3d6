"""Small, fast env set-ups shared by the env tests (8 x 8 tissues, short episodes)."""
import gymnasium as gym
import numpy as np
import pytest

import vertex_env  # noqa: F401  (registers the ids)

IDS = ("vertex_env/Nematic-v0", "vertex_env/NematicDirected-v0", "vertex_env/DefectPlacement-v0")
SMALL = dict(nx=8, ny=8, episode_steps=6)


def make(env_id="vertex_env/Nematic-v0", **kw):
    return gym.make(env_id, **{**SMALL, **kw})


def actions(env, n, seed=0):
    rng = np.random.default_rng(seed)
    shape = env.action_space.shape
    return [rng.uniform(-1, 1, shape).astype(np.float32) for _ in range(n)]


def assert_same_obs(a, b):
    if isinstance(a, dict):
        assert a.keys() == b.keys()
        for k in a:
            assert np.array_equal(a[k], b[k]), k
    else:
        assert np.array_equal(a, b)


@pytest.fixture(params=IDS)
def env_id(request):
    return request.param
