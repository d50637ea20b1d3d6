"""The native vector env as a stable-baselines3 ``VecEnv`` (what ``train.py`` trains on).

    from vertex_env.envs.sb3 import make_sb3_vec_env
    venv = make_sb3_vec_env("vertex_env/Nematic-v1", n_envs=16, seed=0, flat=True)

SB3's conventions, as its ``DummyVecEnv`` gives them over the same envs (bit for bit:
``tests/envs/test_sb3_vec.py``): ``reset()`` returns the batched observation (seeds from
``seed()``, options from ``set_options()``; the infos in ``reset_infos``); ``step`` returns
float32 rewards, ``dones = terminated | truncated`` and one info dict per env; an env whose
episode ended is reset at once (the native vector env's SAME_STEP autoreset), its returned
observation is the new episode's first one, and its info is the last step's info with
``terminal_observation`` and ``TimeLimit.truncated`` (truncated and not terminated).
Imports stable-baselines3, so ``vertex_env.envs`` does not import this module itself.
"""
from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env import VecEnv

from .native_vector import VertexVectorEnv


def _rows(infos: dict, n: int) -> list:
    """Gymnasium vector infos (arrays and ``_key`` masks) as one dict per env."""
    rows = [{} for _ in range(n)]
    for key, value in infos.items():
        if key.startswith("_") or key in ("final_obs", "final_info"):
            continue
        mask = infos.get(f"_{key}")
        if isinstance(value, dict):
            sub = _rows(value, n)
            for i in range(n):
                if mask is None or mask[i]:
                    rows[i][key] = sub[i]
            continue
        for i in range(n):
            if mask is None or mask[i]:
                v = value[i]
                rows[i][key] = v.item() if isinstance(v, np.generic) else v
    return rows


class SB3VecEnv(VecEnv):
    """An SB3 ``VecEnv`` over a ``VertexVectorEnv`` with SAME_STEP autoreset."""

    def __init__(self, venv: VertexVectorEnv):
        if not isinstance(venv.unwrapped, VertexVectorEnv):
            raise TypeError(f"SB3VecEnv wraps a vertex_env native vector env, got {venv!r}")
        if venv.unwrapped.autoreset_mode != AutoresetMode.SAME_STEP:
            raise ValueError("SB3VecEnv needs autoreset_mode=AutoresetMode.SAME_STEP (SB3 "
                             "resets an env in the step that ends its episode)")
        self.venv = venv
        self.render_mode = venv.unwrapped.render_mode
        super().__init__(venv.num_envs, venv.unwrapped.single_observation_space,
                         venv.unwrapped.single_action_space)
        self._actions = None

    def reset(self):
        seeds = [None if s is None else int(s) for s in self._seeds]
        options = [o for o in self._options if o]
        if options and any(o != options[0] for o in options):
            raise ValueError("the native vector env takes one set of reset options for every env")
        obs, infos = self.venv.reset(seed=seeds if any(s is not None for s in seeds) else None,
                                     options=options[0] if options else None)
        self.reset_infos = _rows(infos, self.num_envs)
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self):
        obs, rewards, terminated, truncated, infos = self.venv.step(self._actions)
        dones = terminated | truncated
        rows = _rows(infos, self.num_envs)
        ended = np.flatnonzero(dones)
        if len(ended):
            finals = _rows(infos["final_info"], self.num_envs)
            for i in ended:
                self.reset_infos[i] = rows[i]
                rows[i] = finals[i]
                rows[i]["terminal_observation"] = infos["final_obs"][i]
        for i in range(self.num_envs):
            rows[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        return obs, rewards.astype(np.float32), dones, rows

    def close(self) -> None:
        self.venv.close()

    def get_images(self):
        frames = self.venv.render()
        return list(frames) if frames is not None else [None] * self.num_envs

    def get_attr(self, attr_name, indices=None):
        value = getattr(self.venv.unwrapped, attr_name)
        return [value for _ in self._get_indices(indices)]

    def set_attr(self, attr_name, value, indices=None) -> None:
        setattr(self.venv.unwrapped, attr_name, value)

    def env_method(self, method_name, *method_args, indices=None, **method_kwargs):
        method = getattr(self.venv.unwrapped, method_name)
        result = method(*method_args, **method_kwargs)
        return [result for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False for _ in self._get_indices(indices)]


def make_sb3_vec_env(env_id: str, n_envs: int = 1, seed: int | None = None,
                     max_episode_steps: int | None = None, **options) -> SB3VecEnv:
    """``n_envs`` copies of a task as one SB3 ``VecEnv`` (one native vector env). ``seed``:
    env ``k`` resets with ``seed + k`` at the first reset (SB3's convention)."""
    kwargs = {} if max_episode_steps is None else {"max_episode_steps": max_episode_steps}
    venv = gym.make_vec(env_id, n_envs, vectorization_mode="vector_entry_point",
                        autoreset_mode=AutoresetMode.SAME_STEP, **kwargs, **options)
    out = SB3VecEnv(venv)
    if seed is not None:
        out.seed(seed)
    return out
