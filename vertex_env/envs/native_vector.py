"""The native vector env of the tasks: B tissues stepped in a few compiled calls.

    envs = gymnasium.make_vec("vertex_env/Nematic-v1", num_envs=64,
                              vectorization_mode="vector_entry_point")
    obs, info = envs.reset(seed=0)
    obs, reward, terminated, truncated, info = envs.step(envs.action_space.sample())

A control step of all B tissues is one ``StepEngine`` step with B replicas (``engine``): one
compiled call writes every cell's zeta, one ``SimulationBatch.step`` advances every tissue (one
replica per thread), one compiled call measures every replica (``measure.measure_batch``: the
geometry, the observation rows, the scalars, in parallel over replicas) and the rewards and info
columns are NumPy arrays over the replicas. Python work per replica is left only in resets (a
start state copied in place, the task's draws; about one reset every ``max_episode_steps / B``
steps) and, for ``DefectPlacement-v1``, in the defect finder.

It is exactly Gymnasium's ``SyncVectorEnv`` over ``gymnasium.make(id)`` envs (the same
``TimeLimit`` horizon, autoreset modes NEXT_STEP (default), SAME_STEP and DISABLED, seeds
``seed + i``, observations, rewards, terminations, truncations and infos, bit for bit:
``tests/envs/test_native_vector.py``), only faster. Threads: numba's (``numba.set_num_threads``).

Wrappers: the replicas are built here, so no per-env wrapper can sit between the vector env and
a task (``gymnasium.make_vec`` refuses ``wrappers=`` in this mode, and so does this class);
Gymnasium's vector wrappers (``gymnasium.wrappers.vector.RescaleAction``, ``ClipAction``,
``NormalizeObservation``, ``RecordEpisodeStatistics``, ...) wrap the vector env and are
honoured as for any vector env.
"""
from __future__ import annotations

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .base import VertexEnv, info_row
from .config import ConfigError
from .defect_placement import DefectPlacementEnv
from .disturbance import DisturbanceEnv, TwoDisturbancesEnv
from .engine import StepEngine
from .global_order import GlobalOrderEnv
from .nematic import NematicEnv


class VertexVectorEnv(VectorEnv):
    """B copies of a task as one Gymnasium ``VectorEnv`` (see the module docstring).

    ``VertexVectorEnv(num_envs, env_cls=NematicEnv, max_episode_steps=None,
    autoreset_mode=AutoresetMode.NEXT_STEP, render_mode=None, config=None, **options)``;
    ``options`` are the task's make-time options, the same for every copy.
    """

    metadata = {"render_modes": ["rgb_array"], "autoreset_mode": AutoresetMode.NEXT_STEP}
    env_cls: type = NematicEnv

    def __init__(self, num_envs: int = 1, env_cls=None, max_episode_steps=None,
                 autoreset_mode=AutoresetMode.NEXT_STEP, render_mode=None, config=None,
                 **options):
        if "wrappers" in options:
            raise ConfigError("the native vector env builds its replicas itself, so per-env "
                              "wrappers cannot be applied; wrap the vector env with "
                              "gymnasium.wrappers.vector.* or use vectorization_mode='sync'")
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) \
                or num_envs < 1:
            raise ValueError(f"num_envs must be a whole number >= 1, got {num_envs!r}")
        if max_episode_steps is not None and (isinstance(max_episode_steps, bool) or not
                                              isinstance(max_episode_steps, (int, np.integer))
                                              or max_episode_steps < 1):
            raise ValueError(f"max_episode_steps must be None or a whole number >= 1, got "
                             f"{max_episode_steps!r}")
        if render_mode not in (None, "rgb_array"):
            raise ConfigError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.env_cls = env_cls or type(self).env_cls
        if not (isinstance(self.env_cls, type) and issubclass(self.env_cls, VertexEnv)):
            raise TypeError(f"env_cls must be a task class (a VertexEnv), got {self.env_cls!r}")
        self.autoreset_mode = AutoresetMode(autoreset_mode)
        self.metadata = {**type(self).metadata, "autoreset_mode": self.autoreset_mode}
        self.num_envs = int(num_envs)
        self.max_episode_steps = None if max_episode_steps is None else int(max_episode_steps)
        self.render_mode = render_mode
        self.config = self.env_cls.make_config(config, options)
        self.engine = StepEngine(self.env_cls, self.config, self.num_envs)
        dict_space = self.engine.dict_space
        self.single_observation_space = (spaces.flatten_space(dict_space) if self.config["flat"]
                                         else dict_space)
        self.single_action_space = spaces.Box(-1.0, 1.0, self.engine.action_shape, np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._rngs = [None] * self.num_envs
        self._autoreset = np.zeros(self.num_envs, bool)
        self._renderers = None
        self._started = False

    # ================================================================== observations
    def _observations(self, rows=None):
        obs = self.engine.obs.copy() if rows is None else self.engine.obs[rows].copy()
        if self.config["flat"]:
            return obs
        n = obs.shape[0]
        return {key: obs[:, where].reshape((n,) + tuple(shape))
                for key, (where, shape) in self.engine.layout.items()}

    def _single_observation(self, i):
        row = self.engine.obs[i].copy()
        if self.config["flat"]:
            return row
        return {key: row[where].reshape(shape) for key, (where, shape) in
                self.engine.layout.items()}

    def _infos(self, cols, replicas=None) -> dict:
        """Vector infos from info columns: every key for every replica (mask all True), or only
        ``replicas`` (then built as Gymnasium adds them, env by env)."""
        if replicas is not None:
            infos = {}
            for i in replicas:
                infos = self._add_info(infos, info_row(cols, i), i)
            return infos
        return _columns_as_infos(cols, self.num_envs)

    def _rng(self, i, seed):
        if seed is not None:
            self._rngs[i] = seeding.np_random(int(seed))[0]
        elif self._rngs[i] is None:
            self._rngs[i] = seeding.np_random()[0]
        return self._rngs[i]

    # ================================================================== reset
    def reset(self, *, seed=None, options=None):
        if seed is None:
            seeds = [None] * self.num_envs
        elif isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"If seeds are passed as a list the length must match "
                                 f"num_envs={self.num_envs} but got length={len(seeds)}.")
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if mask is not None:
            if not isinstance(mask, np.ndarray) or mask.dtype != np.bool_ \
                    or mask.shape != (self.num_envs,) or not mask.any():
                raise ValueError(f"options['reset_mask'] must be a bool array of shape "
                                 f"({self.num_envs},) with at least one True, got {mask!r}")
            replicas = np.flatnonzero(mask)
        else:
            replicas = np.arange(self.num_envs)
        episode = self._episode_options(options)
        start = episode.pop("start_index", self.config["start_index"])
        for i in replicas:
            self.engine.reset_replica(int(i), self._rng(int(i), seeds[i]), start, episode)
        self._autoreset[replicas] = False
        self._started = True
        cols = self.engine.info_columns()
        infos = self._infos(cols, None if mask is None else replicas)
        return self._observations(), infos

    def _episode_options(self, options) -> dict:
        if not options:
            return {}
        allowed = {"start_index", *self.env_cls.task_reset_keys}
        out = {}
        for key, value in options.items():
            if key not in allowed:
                raise ConfigError(f"reset options: {key!r} cannot change at reset in the envs; "
                                  f"per episode: {sorted(allowed)}")
            out[key] = self.env_cls.option_rules()[key](key, value)
        return out

    # ================================================================== step
    def step(self, actions):
        if not self._started:
            raise RuntimeError("call reset() before step()")
        eng = self.engine
        a = eng.check_actions(actions, self.env_cls.env_name)
        mode = self.autoreset_mode
        if mode == AutoresetMode.NEXT_STEP:
            resetting = self._autoreset.copy()
        else:
            if mode == AutoresetMode.DISABLED and self._autoreset.any():
                raise RuntimeError(f"autoreset_mode=DISABLED: reset the envs that ended "
                                   f"({np.flatnonzero(self._autoreset).tolist()}) with "
                                   "reset(options={'reset_mask': ...}) before stepping them")
            resetting = np.zeros(self.num_envs, bool)
        stepping = ~resetting
        eng.apply_actions(a)
        failures = eng.advance()
        if any(resetting[i] for i in failures):
            eng.forget_batch()  # a replica about to be reset failed on the way
        failures = {i: e for i, e in failures.items() if stepping[i]}
        everyone = bool(stepping.all())
        eng.measure(None if everyone else stepping)
        stepped = slice(None) if everyone else np.flatnonzero(stepping)
        rewards, terminated = eng.conclude(stepped, failures)
        terminated &= stepping
        truncated = np.zeros(self.num_envs, bool)
        if self.max_episode_steps is not None:
            truncated = stepping & (eng.step_count >= self.max_episode_steps)
        extras = {i: {"failure_message": str(e)} for i, e in failures.items()}
        if self.config["failure_dir"] is not None:
            from pathlib import Path

            for i in failures:
                name = (f"{self.env_cls.env_name.split('/')[-1]}-env{i}-"
                        f"ep{int(eng.episode[i])}-step{int(eng.step_count[i])}.npz")
                extras[i]["failure_checkpoint"] = str(eng.save_failure(
                    i, Path(self.config["failure_dir"]) / name, self.env_cls.env_name))
        finals = {}
        if mode == AutoresetMode.SAME_STEP:
            ended = np.flatnonzero(terminated | truncated)
            if len(ended):
                before = eng.info_columns()
                for i in ended:
                    info = info_row(before, i)
                    info.update(extras.get(int(i), {}))
                    finals[int(i)] = (self._single_observation(i), info)
                    eng.reset_replica(int(i), self._rng(int(i), None),
                                      self.config["start_index"], {})
        for i in np.flatnonzero(resetting):
            eng.reset_replica(int(i), self._rng(int(i), None), self.config["start_index"], {})
            rewards[i] = 0.0
        cols = eng.info_columns()
        infos = self._infos(cols)
        if mode == AutoresetMode.SAME_STEP:
            for i, (final_obs, final_info) in finals.items():
                infos = self._add_info(infos, {"final_obs": final_obs, "final_info": final_info}, i)
        else:
            for i, extra in extras.items():
                infos = self._add_info(infos, extra, i)
        if mode != AutoresetMode.SAME_STEP:
            self._autoreset = terminated | truncated
        return self._observations(), rewards, terminated, truncated, infos

    # ================================================================== the rest
    def render(self):
        if self.render_mode is None:
            return None
        from .render import TissueRenderer

        if self._renderers is None:
            width = self.config["render_width"] or int(np.clip(30 * self.engine.scene.nx,
                                                               240, 1440))
            self._renderers = [TissueRenderer(s.tissue.box, self.config["zeta_range"], width)
                               for s in self.engine.sims]
        defects = [self.engine.defect_table(i) for i in range(self.num_envs)]
        targets = [None if p is None else p.get("target") for p in self.engine.params]
        return tuple(r.frame(s, d, t) for r, s, d, t in
                     zip(self._renderers, self.engine.sims, defects, targets))

    @property
    def sims(self) -> list:
        """The simulations of the replicas (their current episodes)."""
        return list(self.engine.sims)

    def close_extras(self, **kwargs):
        self._renderers = None


def _columns_as_infos(cols, n) -> dict:
    infos = {}
    ones = np.ones(n, bool)
    for key, col in cols.items():
        infos[key] = _columns_as_infos(col, n) if isinstance(col, dict) else col
        infos[f"_{key}"] = ones.copy()
    return infos


class NematicVectorEnv(VertexVectorEnv):
    """``vertex_env/Nematic-v1`` and ``NematicDirected-v1`` as a native vector env."""

    env_cls = NematicEnv


class DefectPlacementVectorEnv(VertexVectorEnv):
    """``vertex_env/DefectPlacement-v1`` as a native vector env."""

    env_cls = DefectPlacementEnv


class GlobalOrderVectorEnv(VertexVectorEnv):
    """``vertex_env/GlobalOrder-v1`` as a native vector env."""

    env_cls = GlobalOrderEnv


class DisturbanceVectorEnv(VertexVectorEnv):
    """``vertex_env/Disturbance-v1`` as a native vector env."""

    env_cls = DisturbanceEnv


class TwoDisturbancesVectorEnv(VertexVectorEnv):
    """``vertex_env/TwoDisturbances-v1`` as a native vector env."""

    env_cls = TwoDisturbancesEnv
