"""BatchedVectorEnv returns what SyncVectorEnv returns, bit for bit, with the tissues batched."""
import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import vertex_env  # noqa: F401  (registers the ids)
from vertex_env.envs import BatchedVectorEnv, batched_vector_env

KW = dict(nx=6, ny=6, episode_steps=3, control_interval=0.5, flat=True)


def _pair(env_id, n, mode, **kw):
    fns = [lambda: gym.make(env_id, **kw) for _ in range(n)]
    return (SyncVectorEnv(fns, autoreset_mode=mode), BatchedVectorEnv(fns, autoreset_mode=mode))


def _same(a, b):
    if isinstance(a, (tuple, list)):
        assert len(a) == len(b)
        for x, y in zip(a, b):
            _same(x, y)
    elif isinstance(a, dict):
        assert a.keys() == b.keys()
        for k in a:
            _same(a[k], b[k])
    elif isinstance(a, np.ndarray) and a.dtype == object:
        for x, y in zip(a, b):
            _same(x, y)
    else:
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
@pytest.mark.parametrize("env_id", ["vertex_env/Nematic-v0", "vertex_env/NematicDirected-v0"])
def test_batched_vector_env_equals_sync(env_id, mode):
    sync, batched = _pair(env_id, 3, mode, **KW)
    _same(sync.reset(seed=5), batched.reset(seed=5))
    rng = np.random.default_rng(0)
    for _ in range(8):  # through two autoresets
        actions = rng.uniform(-1, 1, sync.action_space.shape).astype(np.float32)
        _same(sync.step(actions), batched.step(actions))
    assert batched._batch is not None  # the tissues really went through a batch
    sync.close()
    batched.close()


def test_failures_are_reported_as_in_sync():
    # dt = 0.5 is far above the stable step: tissues invert within a few control steps
    kw = dict(nx=6, ny=6, dt=0.5, control_interval=1.0, episode_steps=50, flat=True)
    sync, batched = _pair("vertex_env/Nematic-v0", 2, AutoresetMode.NEXT_STEP, **kw)
    _same(sync.reset(seed=1), batched.reset(seed=1))
    actions = np.stack([np.full(sync.single_action_space.shape, -1.0, np.float32),
                        np.zeros(sync.single_action_space.shape, np.float32)])
    failed = 0
    for _ in range(30):
        out_s, out_b = sync.step(actions), batched.step(actions)
        _same(out_s, out_b)
        failed += int(out_s[2].sum())
    assert failed >= 2  # the failure path was taken, and autoreset after it


def test_bad_action_raises_before_any_tissue_moves():
    envs = batched_vector_env("vertex_env/Nematic-v0", 2, **KW)
    envs.reset(seed=0)
    before = [e.unwrapped.sim.t for e in envs.envs]
    bad = np.zeros(envs.action_space.shape, np.float32)
    bad[1, 0] = np.nan
    with pytest.raises(ValueError):
        envs.step(bad)
    assert [e.unwrapped.sim.t for e in envs.envs] == before
    with pytest.raises(ValueError, match="num_envs"):
        batched_vector_env("vertex_env/Nematic-v0", 0)


def test_action_wrappers_keep_the_env_out_of_the_batch():
    def make():
        return gym.wrappers.RescaleAction(gym.make("vertex_env/Nematic-v0", **KW), 0.0, 1.0)

    sync = SyncVectorEnv([make, make])
    batched = BatchedVectorEnv([make, make])
    _same(sync.reset(seed=2), batched.reset(seed=2))
    actions = np.full(sync.action_space.shape, 0.25, np.float32)
    for _ in range(2):
        _same(sync.step(actions), batched.step(actions))


class _Halve(gym.Wrapper):
    """A plain wrapper (not an ActionWrapper) that changes the action inside step()."""

    def step(self, action):
        return self.env.step(0.5 * action - 0.5)


def test_plain_wrappers_that_change_actions_are_honoured():
    def make():
        return _Halve(gym.make("vertex_env/Nematic-v0", **KW))

    sync = SyncVectorEnv([make, make])
    batched = BatchedVectorEnv([make, make])
    _same(sync.reset(seed=2), batched.reset(seed=2))
    actions = np.full(sync.action_space.shape, 0.8, np.float32)
    for _ in range(2):
        _same(sync.step(actions), batched.step(actions))
    expected = batched.envs[0].unwrapped.zeta_map.zeta(0.5 * 0.8 - 0.5)
    np.testing.assert_allclose(batched.envs[0].unwrapped.sim.zeta, expected, rtol=1e-6)
