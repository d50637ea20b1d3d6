"""Parameter sharing with stable-baselines3: the parallel env as an SB3 ``VecEnv`` with one slot
per agent, so one policy is trained on the experience of every agent.

Two small pieces:

* ``JointEnv``: all agents of one ``VertexParallelEnv`` as a Gymnasium env (observation
  ``(n_agents, d)``, action ``(n_agents, 1)``). Its scalar reward is the mean over the agents;
  the per-agent rewards travel in ``info["agent_rewards"]``. It exists so that SB3's own
  ``DummyVecEnv`` / ``SubprocVecEnv`` can run (and auto-reset) K copies, in subprocesses if
  wanted; it is not meant to be trained on directly.
* ``AgentVecEnv``: a ``VecEnv`` over such a vectorised ``JointEnv``: ``K x n_agents`` slots,
  slot ``k * n_agents + i`` = agent ``i`` (``possible_agents`` order) of copy ``k``.
  SB3 semantics: ``step`` returns per-slot observations, rewards, dones (all agents of a copy
  end together) and infos; when a copy's episode ends, every slot of it carries
  ``info["terminal_observation"]`` (that agent's last observation) and
  ``info["TimeLimit.truncated"]``, and the returned observation is the first of the next
  episode (auto-reset).

``make_agent_vec_env(task, n_envs=K, vec_env_cls=SubprocVecEnv, seed=S, **options)`` builds the
whole stack. SuperSuit's ``pettingzoo_env_to_vec_env_v1`` + ``concat_vec_envs_v1`` is an
alternative route if SuperSuit is installed; it is not needed here.
"""
from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv

from .parallel import VertexParallelEnv


class JointEnv(gym.Env):
    """Every agent of a ``VertexParallelEnv`` at once (flat agent observations required)."""

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 10}

    def __init__(self, parallel_env: VertexParallelEnv):
        self.parallel_env = parallel_env
        self.agents = list(parallel_env.possible_agents)
        obs_space = parallel_env.observation_space(self.agents[0])
        act_space = parallel_env.action_space(self.agents[0])
        if not isinstance(obs_space, spaces.Box):
            raise TypeError("the SB3 adapter needs flat agent observations: make the parallel env "
                            "with flat=True")
        n = len(self.agents)
        self.agent_observation_space = obs_space
        self.agent_action_space = act_space
        self.observation_space = spaces.Box(np.tile(obs_space.low, (n, 1)),
                                            np.tile(obs_space.high, (n, 1)), dtype=obs_space.dtype)
        self.action_space = spaces.Box(np.tile(act_space.low, (n, 1)),
                                       np.tile(act_space.high, (n, 1)), dtype=act_space.dtype)
        self.render_mode = parallel_env.render_mode

    def _stack(self, obs):
        return np.stack([obs[a] for a in self.agents])

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        obs, infos = self.parallel_env.reset(seed=seed, options=options)
        return self._stack(obs), {"agent_infos": [infos[a] for a in self.agents]}

    def step(self, action):
        action = np.asarray(action)
        obs, rew, term, trunc, infos = self.parallel_env.step(
            {a: action[k] for k, a in enumerate(self.agents)})
        rewards = np.array([rew[a] for a in self.agents], np.float64)
        info = {"agent_rewards": rewards, "agent_infos": [infos[a] for a in self.agents]}
        terminated = any(term.values())
        truncated = (not terminated) and any(trunc.values())
        return self._stack(obs), float(rewards.mean()), terminated, truncated, info

    def render(self):
        return self.parallel_env.render()

    def close(self):
        self.parallel_env.close()


class AgentVecEnv(VecEnv):
    """One SB3 slot per agent over a ``VecEnv`` of ``JointEnv`` copies (see the module
    docstring)."""

    def __init__(self, joint_venv: VecEnv):
        self.venv = joint_venv
        agent_obs = joint_venv.get_attr("agent_observation_space", [0])[0]
        agent_act = joint_venv.get_attr("agent_action_space", [0])[0]
        self.n_agents = int(joint_venv.observation_space.shape[0])
        self.n_copies = joint_venv.num_envs
        self.agents = joint_venv.get_attr("agents", [0])[0]
        super().__init__(self.n_copies * self.n_agents, agent_obs, agent_act)

    # ------------------------------------------------------------------ slots
    def _flat(self, x):
        return np.asarray(x).reshape((self.num_envs,) + np.shape(x)[2:])

    def _copies(self, indices):
        return sorted({i // self.n_agents for i in self._get_indices(indices)})

    def _per_slot(self, values, indices):
        by_copy = dict(zip(self._copies(indices), values))
        return [by_copy[i // self.n_agents] for i in self._get_indices(indices)]

    # ------------------------------------------------------------------ VecEnv API
    def reset(self):
        obs = self.venv.reset()  # the copies hold the seeds and options (seed, set_options)
        self.reset_infos = [dict(info) for k in range(self.n_copies)
                            for info in self.venv.reset_infos[k]["agent_infos"]]
        return self._flat(obs)

    def seed(self, seed=None):
        """Copy ``k`` resets with ``seed + k`` at the next reset (SB3's convention per env); its
        agents share it. Returns the seed of every slot."""
        per_copy = self.venv.seed(seed)
        return [s for s in per_copy for _ in range(self.n_agents)]

    def set_options(self, options=None):
        if isinstance(options, list):
            options = options[:: self.n_agents]
        self.venv.set_options(options)

    def step_async(self, actions):
        actions = np.asarray(actions).reshape((self.n_copies, self.n_agents, -1))
        self.venv.step_async(actions)

    def step_wait(self):
        obs, _, dones, infos = self.venv.step_wait()
        rewards = np.empty(self.num_envs, np.float32)
        slot_dones = np.repeat(np.asarray(dones, bool), self.n_agents)
        slot_infos = []
        for k in range(self.n_copies):
            info = infos[k]
            rewards[k * self.n_agents:(k + 1) * self.n_agents] = info["agent_rewards"]
            terminal = info.get("terminal_observation")
            for i in range(self.n_agents):
                s = dict(info["agent_infos"][i])
                s["TimeLimit.truncated"] = bool(info.get("TimeLimit.truncated", False))
                if terminal is not None:
                    s["terminal_observation"] = terminal[i]
                slot_infos.append(s)
        return self._flat(obs), rewards, slot_dones, slot_infos

    def close(self):
        self.venv.close()

    def get_images(self):
        return self.venv.get_images()

    def get_attr(self, attr_name, indices=None):
        copies = self._copies(indices)
        return self._per_slot(self.venv.get_attr(attr_name, copies), indices)

    def set_attr(self, attr_name, value, indices=None):
        self.venv.set_attr(attr_name, value, self._copies(indices))

    def env_method(self, method_name, *method_args, indices=None, **method_kwargs):
        copies = self._copies(indices)
        out = self.venv.env_method(method_name, *method_args, indices=copies, **method_kwargs)
        return self._per_slot(out, indices)

    def env_is_wrapped(self, wrapper_class, indices=None):
        copies = self._copies(indices)
        return self._per_slot(self.venv.env_is_wrapped(wrapper_class, copies), indices)


def make_agent_vec_env(task="vertex_env/Nematic-v1", n_envs: int = 1, seed: int | None = None,
                       vec_env_cls=DummyVecEnv, vec_env_kwargs: dict | None = None,
                       **options: Any) -> AgentVecEnv:
    """``n_envs`` copies of ``parallel_env(task, flat=True, **options)`` as one ``AgentVecEnv``
    (``n_envs * n_agents`` slots). ``vec_env_cls``: SB3's ``DummyVecEnv`` (in process) or
    ``SubprocVecEnv`` (one process per copy). ``seed``: copy ``k`` resets with ``seed + k``."""
    options = {**options, "flat": True}

    def factory():
        from .tasks import parallel_env

        return JointEnv(parallel_env(task, **options))

    venv = AgentVecEnv(vec_env_cls([factory for _ in range(n_envs)], **(vec_env_kwargs or {})))
    if seed is not None:
        venv.seed(seed)
    return venv


def from_parallel_env(parallel_env: VertexParallelEnv) -> AgentVecEnv:
    """An existing (flat) parallel env as an in-process ``AgentVecEnv`` (one copy)."""
    return AgentVecEnv(DummyVecEnv([lambda: JointEnv(parallel_env)]))
