"""The native vector env of the -v1 ids returns exactly what SyncVectorEnv returns over
``gymnasium.make(id)`` envs (every autoreset mode, flat and Dict, failures), in every mode of
``gymnasium.make_vec``; bad actions and per-env wrappers are refused; vector wrappers work."""
import gymnasium as gym
import numpy as np
import pytest
from conftest import IDS, SMALL, same
from gymnasium.vector import AutoresetMode

import vertex_env.envs  # noqa: F401  (registers the ids)
from vertex_env.envs import ConfigError
from vertex_env.envs.native_vector import VertexVectorEnv

MODES = [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP]


def _pair(env_id, n, mode, horizon=3, **kw):
    kw = {**SMALL, **kw}
    sync = gym.make_vec(env_id, n, vectorization_mode="sync", max_episode_steps=horizon,
                        vector_kwargs={"autoreset_mode": mode}, **kw)
    native = gym.make_vec(env_id, n, vectorization_mode="vector_entry_point",
                          max_episode_steps=horizon, autoreset_mode=mode, **kw)
    return sync, native


@pytest.mark.parametrize("flat", [False, True])
@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("env_id", IDS)
def test_native_equals_sync(env_id, mode, flat):
    sync, native = _pair(env_id, 3, mode, flat=flat)
    assert isinstance(native.unwrapped, VertexVectorEnv)
    assert native.metadata["autoreset_mode"] == mode
    same(sync.reset(seed=5), native.reset(seed=5))
    rng = np.random.default_rng(0)
    for k in range(8):  # through two autoresets of every env
        a = rng.uniform(-1, 1, sync.action_space.shape).astype(np.float32)
        same(sync.step(a), native.step(a), f"step {k}")


def test_disabled_autoreset_and_reset_mask():
    sync, native = _pair("vertex_env/Nematic-v1", 3, AutoresetMode.DISABLED, horizon=2)
    same(sync.reset(seed=1), native.reset(seed=1))
    a = np.zeros(sync.action_space.shape, np.float32)
    for _ in range(2):
        same(sync.step(a), native.step(a))
    with pytest.raises(RuntimeError, match="reset_mask"):
        native.step(a)
    mask = np.array([True, False, True])
    same(sync.reset(options={"reset_mask": mask}), native.reset(options={"reset_mask": mask}))


def test_failures_and_autoreset_after_them():
    kw = dict(dt=0.5, control_interval=1.0, warmup=0.0)
    for mode in MODES:
        sync, native = _pair("vertex_env/Nematic-v1", 2, mode, horizon=40, flat=True, **kw)
        same(sync.reset(seed=1), native.reset(seed=1))
        a = np.stack([np.full((4, 4), -1.0, np.float32), np.zeros((4, 4), np.float32)])
        failed = 0
        for _ in range(30):
            out_s, out_n = sync.step(a), native.step(a)
            same(out_s, out_n)
            failed += int(out_s[2].sum())
        assert failed >= 2  # the failure path was taken, and the autoreset after it


def test_make_vec_in_every_mode_gives_the_same():
    outs = []
    for mode in ("sync", "async", "vector_entry_point"):
        envs = gym.make_vec("vertex_env/Nematic-v1", 2, vectorization_mode=mode, flat=True,
                            **SMALL)
        run = [envs.reset(seed=3)[0]]
        a = np.full(envs.action_space.shape, 0.5, np.float32)
        for _ in range(3):
            obs, r, te, tr, _ = envs.step(a)
            run.append((obs, r, te, tr))
        envs.close()
        outs.append(run)
    same(outs[0], outs[1])
    same(outs[0], outs[2])


def test_bad_actions_raise_before_any_tissue_moves():
    _, native = _pair("vertex_env/Nematic-v1", 2, AutoresetMode.NEXT_STEP)
    native.reset(seed=0)
    before = [s.t for s in native.unwrapped.sims]
    bad = np.zeros(native.action_space.shape, np.float32)
    bad[1, 0, 0] = np.nan
    for a in (bad, np.zeros((3, 4, 4), np.float32), np.zeros((2, 4, 4), np.int64)):
        with pytest.raises(ValueError):
            native.step(a)
    assert [s.t for s in native.unwrapped.sims] == before
    with pytest.raises(ValueError, match="num_envs"):
        VertexVectorEnv(0, **SMALL)


def test_per_env_wrappers_are_refused_and_vector_wrappers_honoured():
    with pytest.raises(gym.error.Error, match="wrappers"):
        gym.make_vec("vertex_env/Nematic-v1", 2, vectorization_mode="vector_entry_point",
                     wrappers=[gym.wrappers.ClipAction], **SMALL)
    with pytest.raises(ConfigError, match="wrappers"):
        VertexVectorEnv(2, wrappers=[gym.wrappers.ClipAction], **SMALL)
    sync = gym.make_vec("vertex_env/Nematic-v1", 2, vectorization_mode="sync", flat=True,
                        wrappers=[lambda e: gym.wrappers.RescaleAction(e, 0.0, 1.0)],
                        **SMALL)
    native = gym.wrappers.vector.RescaleAction(
        gym.make_vec("vertex_env/Nematic-v1", 2, vectorization_mode="vector_entry_point",
                     flat=True, **SMALL), 0.0, 1.0)
    same(sync.reset(seed=2), native.reset(seed=2))
    a = np.full(sync.action_space.shape, 0.25, np.float32)  # zeta near the active end
    for _ in range(2):
        same(sync.step(a), native.step(a))
    z = native.unwrapped.sims[0].zeta
    np.testing.assert_allclose(z, -0.36 + 0.25 * 0.36)


@pytest.mark.parametrize("options", [{"action_mode": "cells"}, {"region_update": "reset"},
                                     {"observe_defects": True, "observe_charge": False}])
def test_native_equals_sync_with_other_options(options):
    sync, native = _pair("vertex_env/NematicDirected-v1", 2, AutoresetMode.NEXT_STEP, **options)
    same(sync.reset(seed=8), native.reset(seed=8))
    rng = np.random.default_rng(3)
    for k in range(5):
        a = rng.uniform(-1, 1, sync.action_space.shape).astype(np.float32)
        same(sync.step(a), native.step(a), f"step {k}")
