"""The SB3 VecEnv over the native vector env gives what SB3's DummyVecEnv gives over the same
envs: observations, float32 rewards, dones, infos (terminal_observation, TimeLimit.truncated),
reset_infos, seeds."""
import gymnasium as gym
import numpy as np
import pytest
from conftest import IDS, SMALL, same
from stable_baselines3.common.vec_env import DummyVecEnv

import vertex_env.envs  # noqa: F401  (registers the ids)
from vertex_env.envs.sb3 import SB3VecEnv, make_sb3_vec_env


@pytest.mark.parametrize("flat", [True, False])
@pytest.mark.parametrize("env_id", IDS)
def test_sb3_vec_env_equals_dummy_vec_env(env_id, flat):
    kw = {**SMALL, "flat": flat}
    dummy = DummyVecEnv([lambda: gym.make(env_id, max_episode_steps=3, **kw)] * 3)
    native = make_sb3_vec_env(env_id, 3, max_episode_steps=3, **kw)
    dummy.seed(9)
    native.seed(9)
    same(dummy.reset(), native.reset())
    same(dummy.reset_infos, native.reset_infos)
    rng = np.random.default_rng(1)
    for k in range(7):
        a = rng.uniform(-1, 1, (3,) + dummy.action_space.shape).astype(np.float32)
        same(dummy.step(a), native.step(a), f"step {k}")
        same(dummy.reset_infos, native.reset_infos, f"reset infos {k}")


def test_sb3_vec_env_needs_same_step_autoreset():
    venv = gym.make_vec("vertex_env/Nematic-v1", 2, vectorization_mode="vector_entry_point",
                        **SMALL)
    with pytest.raises(ValueError, match="SAME_STEP"):
        SB3VecEnv(venv)
