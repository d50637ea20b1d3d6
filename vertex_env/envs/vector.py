"""A vector env whose tissues advance together: ``BatchedVectorEnv``.

It is Gymnasium's ``SyncVectorEnv`` over B vertex_env environments (same spaces, autoreset
modes, infos), except that the B tissues of a step advance in one compiled call
(``SimulationBatch``: one replica per thread, bit-identical to advancing each alone) before each
environment measures its observation and reward. So it returns exactly what ``SyncVectorEnv``
returns for the same environments, seeds and actions (``tests/envs/test_vector.py``), faster on a
machine with more than one core. It talks to each env through the env's documented seams
(``zeta_for_step``, ``control_steps``, ``advance_externally``, ``failure``). It works for the v0
envs; the v1 envs have a native vector env (``native_vector``) that batches their measurements
too.

    envs = vertex_env.envs.batched_vector_env("vertex_env/Nematic-v0", 8, nx=16, ny=16)
    obs, info = envs.reset(seed=0)
    obs, reward, terminated, truncated, info = envs.step(envs.action_space.sample())
"""
from __future__ import annotations

import gymnasium as gym
from gymnasium.vector import AutoresetMode, SyncVectorEnv
from gymnasium.vector.utils import iterate

from ..batch import SimulationBatch
from .base import VertexEnv


class BatchedVectorEnv(SyncVectorEnv):
    """``SyncVectorEnv`` of vertex_env environments with the simulation batched (see module)."""

    def __init__(self, env_fns, **kwargs):
        super().__init__(env_fns, **kwargs)
        self._batch = None
        self._batch_sims = ()

    def _batch_of(self, sims):
        """The batch of these simulations; rebuilt only when one of them changed (a reset)."""
        if len(sims) != len(self._batch_sims) or any(a is not b for a, b in
                                                     zip(sims, self._batch_sims)):
            self._batch = SimulationBatch(sims)
            self._batch_sims = tuple(sims)
        return self._batch

    def step(self, actions):
        actions = list(iterate(self.action_space, actions))
        ready = []
        for i, env in enumerate(self.envs):
            if self.autoreset_mode == AutoresetMode.NEXT_STEP and self._autoreset_envs[i]:
                continue  # SyncVectorEnv resets it in this call instead of stepping it
            u = env.unwrapped
            if not isinstance(u, VertexEnv) or u.sim is None or u.failure is not None \
                    or not passes_actions_through(env):
                continue  # it steps its own tissue in step() (or raises there, as in Sync)
            ready.append((u, u.zeta_for_step(actions[i])))  # bad actions raise here
        groups = {}
        for u, zeta in ready:  # no tissue is touched before every action has been checked
            u.sim.set_zeta(zeta)
            groups.setdefault(u.control_steps, []).append(u)
        for n, group in groups.items():  # one batch per control interval (one for one config)
            sims = [u.sim for u in group]
            if not self._batchable(sims):
                continue  # each env advances its own tissue in step()
            batch = self._batch_of(sims)
            status = batch.step(n)
            for k, u in enumerate(group):
                u.advance_externally(batch.errors.get(k) if status[k] != 0 else None)
        return super().step(actions)

    @staticmethod
    def _batchable(sims):
        flags = {s.scene.flags for s in sims}
        return len(flags) == 1 and all(s.scene.integrator != "adaptive" for s in sims)


def _safe_steps():
    from gymnasium.wrappers import (
        OrderEnforcing,
        PassiveEnvChecker,
        RecordEpisodeStatistics,
        TimeLimit,
    )

    return {gym.Wrapper.step, gym.ObservationWrapper.step, gym.RewardWrapper.step,
            TimeLimit.step, OrderEnforcing.step, PassiveEnvChecker.step,
            RecordEpisodeStatistics.step}


def passes_actions_through(env) -> bool:
    """Whether every wrapper between the vector env and the task env hands the action on
    unchanged: each one's ``step`` is Gymnasium's own for wrappers that do not touch actions
    (``TimeLimit``, ``OrderEnforcing``, ``PassiveEnvChecker``, ``RecordEpisodeStatistics``,
    observation and reward wrappers). Any other wrapper with a ``step`` of its own (an
    ``ActionWrapper``, or a plain ``Wrapper`` that changes actions inside ``step``) may change
    them, so that env is left out of the batch and steps its own tissue: what it does is
    honoured, as in ``SyncVectorEnv``."""
    safe = _safe_steps()
    while isinstance(env, gym.Wrapper):
        if type(env).step not in safe:
            return False
        env = env.env
    return True


def batched_vector_env(env_id: str, num_envs: int, vector_kwargs=None, **env_kwargs):
    """``BatchedVectorEnv`` of ``num_envs`` copies of ``gymnasium.make(env_id, **env_kwargs)``."""
    if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
        raise ValueError(f"num_envs must be a whole number >= 1, got {num_envs!r}")
    fns = [lambda: gym.make(env_id, **env_kwargs) for _ in range(num_envs)]
    return BatchedVectorEnv(fns, **(vector_kwargs or {}))
