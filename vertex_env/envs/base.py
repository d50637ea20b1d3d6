"""``VertexEnv``: the base of the task environments (``nematic.NematicEnv``,
``defect_placement.DefectPlacementEnv``, ``disturbance.DisturbanceEnv``); ``NematicEnv``'s
docstring documents them.

Their design, and why:

* Euler ``dt = 0.05`` by default instead of the paper's 0.01: the project's accuracy study
  (``docs/accuracy.md``) finds Euler dt = 0.05 within the ensemble error of
  the converged reference for S, <q>, the +1 defect count and the T1 rate at 16x16 (24 seeds)
  and 32x32 (6 seeds), at a fifth of the cost; dt = 0.1 is not (the T1 rate drops).
* Episodes start from a bank of warmed-up states (``bank.StartBank``): made once, cached on
  disk, reproducible from ``bank_seed``; a reset copies one in place.
* The horizon is registered (``max_episode_steps``: Gymnasium's ``TimeLimit`` truncates); the
  env itself never truncates, and terminates only on a numerical failure. Time is therefore not
  observed: the dynamics and rewards do not depend on it, and the horizon is a cut of an
  unbounded task, not part of it (observing the time would make the cut part of the state).
* One compiled measurement pass per control step (``measure``), observations written in place
  into one flat buffer (the Dict's arrays are views of one array per observation), the T1 count
  from a running tally, and a cheap defect observation: the ``charge`` grid, the exact charges
  of the three-cell loops (``observables.fine_charges``) summed per bin.
* A native vector env (``gymnasium.make_vec(id, num_envs=B,
  vectorization_mode="vector_entry_point")``, ``native_vector.VertexVectorEnv``) steps B
  tissues in a few compiled calls.

The step is ``StepEngine`` (``engine``) with one replica; the task classes add their parts as
class methods (``task_*``), which the vector env calls for all its replicas at once. The ids
carry the version (``vertex_env/Nematic-v1``); the -v0 generation was removed (git history).
"""
from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..scene import warn_if_extensile
from . import measure as M
from .config import (
    COMMON_RULES,
    ConfigError,
    build_scene,
    check_bool,
    check_choice,
    check_int,
    merge_config,
    whole_steps,
)
from .engine import StepEngine, flat_layout
from .zeta import ZetaMap

MAX_CHARGE = 2.0
# options of the removed -v0 envs, refused with their replacement
REMOVED_OPTIONS = {
    "episode_steps": "the horizon of an env is registered: gymnasium.make(id, "
                     "max_episode_steps=N) (default: the id's max_episode_steps)",
    "fixed_tissue": "use start_index=i (always bank state i) at make time or in reset(options=)",
}


def _optional_index(name, v):
    return None if v is None else check_int(name, v, 0, 2**31 - 1)


_SHARED = ("control_interval", "warmup", "action_mode", "regions", "region_update", "zeta_range",
           "grid", "observe_defects", "max_defects", "flat", "failure_penalty", "failure_dir",
           "render_width")
BASE_RULES = {
    **{key: COMMON_RULES[key] for key in _SHARED},
    "start": lambda n, v: check_choice(n, v, ("bank", "lattice")),
    "bank_size": lambda n, v: check_int(n, v, 1, 4096),
    "bank_seed": lambda n, v: check_int(n, v, 0, 2**31 - 1),
    "start_index": _optional_index,
    "observe_charge": check_bool,
}
RESET_KEYS = ("start_index",)  # what reset(options=) may change for one episode (and task keys)


def base_defaults() -> dict:
    """The options every task env has (see ``NematicEnv`` for their meaning)."""
    return {
        "scene": {"nx": 16, "ny": 16, "p0": 3.2, "zeta": -0.18, "dt": 0.05},
        "control_interval": 1.0,
        "start": "bank",
        "warmup": 300.0,
        "bank_size": 64,
        "bank_seed": 0,
        "start_index": None,
        "action_mode": "regions",
        "regions": (4, 4),
        "region_update": "step",
        "zeta_range": (-0.36, 0.0),
        "grid": (8, 8),
        "observe_charge": True,
        "observe_defects": False,
        "max_defects": 16,
        "flat": False,
        "failure_penalty": 1.0,
        "failure_dir": None,
        "render_width": None,
        "reward_weights": {},
    }


class VertexEnv(gym.Env):
    """Base of the task environments; ``NematicEnv`` documents them."""

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 10}
    env_name = "vertex_env/Base"
    task_rules: dict = {}
    task_reset_keys: tuple = ()

    # ================================================================== construction
    def __init__(self, render_mode=None, config=None, **kwargs):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ConfigError(f"render_mode must be None or one of "
                              f"{self.metadata['render_modes']}, got {render_mode!r}")
        for key in list(kwargs) + list(config or {}):
            if key in REMOVED_OPTIONS:
                raise ConfigError(f"{key!r} was an option of the removed -v0 envs: "
                                  f"{REMOVED_OPTIONS[key]}")
        self.render_mode = render_mode
        self.config = self.make_config(config, kwargs)
        self.engine = StepEngine(type(self), self.config, 1)
        self.dict_observation_space = self.engine.dict_space
        self.observation_space = (spaces.flatten_space(self.dict_observation_space)
                                  if self.config["flat"] else self.dict_observation_space)
        self.action_space = spaces.Box(-1.0, 1.0, self.engine.action_shape, np.float32)
        self._renderer = None
        self._views = None

    @classmethod
    def option_rules(cls) -> dict:
        """Validators of every option of this env, by name."""
        return {**BASE_RULES, **cls.task_rules}

    @classmethod
    def option_names(cls) -> set:
        """Every option name ``gymnasium.make`` accepts (plus the scene fields)."""
        return set(cls.option_rules()) | {"scene", "reward_weights"}

    @classmethod
    def make_config(cls, config=None, kwargs=None) -> dict:
        """The checked config of make-time ``config`` and ``kwargs`` over ``default_config()``."""
        cfg = merge_config(cls.default_config(), config, cls.option_rules(), "config")
        cfg = merge_config(cfg, kwargs, cls.option_rules(), "make kwargs")
        cls.check_config(cfg)
        return cfg

    @classmethod
    def default_config(cls) -> dict:
        """Every option with its default (a fresh dict)."""
        return base_defaults()

    @classmethod
    def check_config(cls, cfg):
        """Rules that involve several options."""
        scene = build_scene(cfg)
        if scene.integrator == "adaptive":
            raise ConfigError("integrator: the envs take fixed-step schemes (a control "
                              "interval is a whole number of steps)")
        whole_steps("control_interval", cfg["control_interval"], scene.dt, 1)
        whole_steps("warmup", cfg["warmup"], scene.dt, 0)
        if cfg["action_mode"] == "regions":
            ry, rx = cfg["regions"]
            if ry > scene.ny or rx > scene.nx:
                raise ConfigError(f"regions = {cfg['regions']} (rows, cols) has more regions "
                                  f"than cells along an axis (ny, nx = {scene.ny}, {scene.nx})")
        if cfg["start"] == "bank" and cfg["start_index"] is not None \
                and cfg["start_index"] >= cfg["bank_size"]:
            raise ConfigError(f"start_index = {cfg['start_index']} must be below bank_size = "
                              f"{cfg['bank_size']}")
        if cls.needs_defects and not cfg["observe_defects"]:
            raise ConfigError(f"observe_defects: {cls.env_name.split('/')[-1]} always runs the "
                              "defect finder (its reward needs it); it cannot be False")
        cls.task_check_config(cfg, scene)
        warn_if_extensile(cfg["zeta_range"][1], scene.k_p, scene.p0, "zeta_range's upper end",
                          stacklevel=5)

    @classmethod
    def build_dict_space(cls, cfg) -> spaces.Dict:
        """The Dict observation space of a config (keys sorted, as ``spaces.Dict`` keeps them)."""
        gy, gx = cfg["grid"]
        obs = {
            "nematic": spaces.Box(-1.0, 1.0, (2, gy, gx), np.float32),
            "elongation": spaces.Box(0.0, 1.0, (gy, gx), np.float32),
            "zeta": spaces.Box(-1.0, 1.0, (gy, gx), np.float32),
        }
        if cfg["observe_charge"]:
            obs["charge"] = spaces.Box(-MAX_CHARGE, MAX_CHARGE, (gy, gx), np.float32)
        if cfg["observe_defects"]:
            m = cfg["max_defects"]
            low = np.tile(np.array([-MAX_CHARGE, 0.0, 0.0, -1.0], np.float32), (m, 1))
            high = np.tile(np.array([MAX_CHARGE, 1.0, 1.0, 1.0], np.float32), (m, 1))
            obs["defects"] = spaces.Box(low, high, (m, 4), np.float32)
            obs["defect_mask"] = spaces.Box(0.0, 1.0, (m,), np.float32)
        obs.update(cls.task_spaces(cfg))
        return spaces.Dict(obs)

    @classmethod
    def action_shape_of(cls, cfg, scene) -> tuple:
        if cfg["action_mode"] == "cells":
            return (scene.n_cells,)
        return tuple(cfg["regions"])

    # ================================================================== public face
    @property
    def name(self) -> str:
        """The registered id this env was made with (the class default otherwise)."""
        return self.spec.id if self.spec is not None else self.env_name

    @property
    def sim(self):
        """The ``Simulation`` of the current episode (None before the first reset)."""
        return self.engine.sims[0]

    @property
    def scene(self):
        """The scene of the current episode's tissue (the make-time scene before a reset)."""
        sim = self.engine.sims[0]
        return self.engine.scene if sim is None else sim.scene

    @property
    def zeta_map(self) -> ZetaMap:
        """The map between actions and zeta (``zeta_range``)."""
        return self.engine.zmap

    @property
    def flat_layout(self) -> dict:
        """Where each Dict entry sits in the flat observation: ``{key: (slice, shape)}``."""
        return flat_layout(self.dict_observation_space)

    @property
    def failure(self) -> dict | None:
        """The failure record of the current episode (None if it did not fail)."""
        return self.engine.failures[0]

    @property
    def bank(self):
        """The bank of start states (``bank.StartBank``; None with ``start="lattice"``)."""
        return self.engine.bank

    @property
    def region_of_cell(self) -> np.ndarray:
        """The region (row-major index) whose action each cell takes at the next step."""
        return self.engine.scratch.region_of_cell[0].copy()

    def region_orders(self) -> dict:
        """Per region of the action grid (cells by their centre now), from the last measurement:
        ``pair`` = <n_c . n_c'> over the adjacent pairs with a cell in the region (0 if none),
        ``direction`` = <cos 2(psi_c - phi)> over its cells (0 if none or no direction),
        ``charge_away`` = sum |q| of the exact charges of its vertices (by position) farther
        than ``success_radius`` from the target (DefectPlacement; 0 otherwise)."""
        acc = self.engine.scratch.region_acc[0]
        pair = np.where(acc[:, M.R_PAIR_COUNT] > 0,
                        acc[:, M.R_PAIR_SUM] / np.maximum(acc[:, M.R_PAIR_COUNT], 1), 0.0)
        direction = np.where(acc[:, M.R_DIRECTION_COUNT] > 0, acc[:, M.R_DIRECTION_SUM]
                             / np.maximum(acc[:, M.R_DIRECTION_COUNT], 1), 0.0)
        return {"pair": pair, "direction": direction,
                "charge_away": acc[:, M.R_CHARGE_AWAY].copy()}

    @property
    def last_defects(self):
        """The defects of the last measurement (the finder's table), or None if not found."""
        return self.engine.defect_table(0)

    @property
    def episode_parameters(self) -> dict:
        """The task's draws of the current episode (``phi`` of NematicDirected; ``target`` and
        ``target_fraction`` of DefectPlacement)."""
        p = self.engine.params[0]
        return {} if p is None else dict(p)

    @property
    def horizon(self):
        """The registered ``max_episode_steps`` of this env's id (None if unregistered)."""
        return None if self.spec is None else self.spec.max_episode_steps

    def observation_buffer(self) -> np.ndarray:
        """The flat float32 buffer the last observation was written into (do not modify)."""
        return self.engine.obs[0]

    # ================================================================== episode
    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        episode = self._episode_options(options)
        start = episode.pop("start_index", self.config["start_index"])
        self.engine.reset_replica(0, self.np_random, start, episode)
        if self.render_mode == "human":
            self.render()
        return self._observation(), self._info()

    def _episode_options(self, options) -> dict:
        if not options:
            return {}
        if not isinstance(options, dict):
            raise ConfigError(f"reset options must be a dict, got {type(options).__name__}")
        allowed = set(RESET_KEYS) | set(self.task_reset_keys)
        out = {}
        for key, value in options.items():
            if key not in allowed:
                raise ConfigError(f"reset options: {key!r} cannot change at reset in the envs "
                                  f"(options are fixed at make time, so vectorised copies stay "
                                  f"alike); per episode: {sorted(allowed)}")
            out[key] = self.option_rules()[key](key, value)
        return out

    def step(self, action):
        eng = self.engine
        if eng.sims[0] is None:
            raise RuntimeError(f"{self.name}: call reset() before step()")
        if eng.failed[0]:
            raise RuntimeError(f"{self.name}: the episode ended with a numerical failure; "
                               "call reset()")
        actions = eng.check_actions(action, self.name)
        eng.apply_actions(actions)
        failures = eng.advance()
        eng.measure()
        rewards, terminated = eng.conclude(slice(None), failures)
        if failures:
            rewards, terminated = rewards[0], terminated[0]
        info = self._info()
        if failures:
            exc = failures[0]
            info["failure_message"] = str(exc)
            if self.config["failure_dir"] is not None:
                info["failure_checkpoint"] = str(self.save_failure(
                    Path(self.config["failure_dir"]) / self._failure_name()))
        if self.render_mode == "human":
            self.render()
        return self._observation(), float(rewards), bool(terminated), False, info

    def _failure_name(self):
        eng = self.engine
        return (f"{self.name.split('/')[-1]}-start{int(eng.start_index[0])}-"
                f"ep{int(eng.episode[0])}-step{int(eng.step_count[0])}.npz")

    def _observation(self):
        row = self.engine.obs[0].copy()
        if self.config["flat"]:
            return row
        return {key: row[where].reshape(shape) for key, (where, shape) in
                self.engine.layout.items()}

    def _info(self) -> dict:
        return self.engine.info_dict(0)

    def save_failure(self, path) -> Path:
        """Save the last good state of a failed episode (``path``, a ``Simulation`` checkpoint,
        and ``path.json``: the failure record and the config); ``Simulation.load(path).step(1)``
        raises the same ``NumericalInstabilityError`` again."""
        return self.engine.save_failure(0, path, self.name)

    # ================================================================== rendering
    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode="
                            "'rgb_array' or 'human' to gymnasium.make")
            return None
        sim = self.sim
        if sim is None:
            raise RuntimeError(f"{self.name}: call reset() before render()")
        if self._renderer is None:
            from .render import TissueRenderer

            width = self.config["render_width"]
            if width is None:
                width = int(np.clip(30 * self.engine.scene.nx, 240, 1440))
            self._renderer = TissueRenderer(sim.tissue.box, self.config["zeta_range"], width)
        frame = self._renderer.frame(sim, self.last_defects, self.render_target())
        if self.render_mode == "human":
            out = self.engine.scratch.out[0]
            text = (f"t={sim.t:7.2f} step {int(self.engine.step_count[0]):4d}  "
                    f"S={out[M.OUT_S]:+.3f}{'  FAILED' if self.engine.failed[0] else ''}")
            self._renderer.show(frame, self.metadata["render_fps"], text)
            return None
        return frame

    def render_target(self):
        """The point the render marks (the target of DefectPlacement), or None."""
        return None

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_renderer"] = None
        return state

    # ================================================================== task hooks
    # Class methods, so a vector env calls them once for all its replicas (engine.num of them).
    @classmethod
    def task_check_config(cls, cfg, scene):
        pass

    @classmethod
    def task_spaces(cls, cfg) -> dict:
        return {}

    @classmethod
    def task_terms(cls) -> tuple:
        """The names of the three reward terms (``info["reward_terms"]``, with ``failure``);
        ``measure.reward_terms`` computes them (``task_code``)."""
        return ()

    task_code = M.TASK_ORDER
    needs_defects = False  # the task's reward or success reads the finder's defects

    @classmethod
    def task_draw(cls, rng, cfg, scene, options) -> dict:
        """The task's parameters of one episode (drawn from the env's RNG at reset)."""
        return {}

    @classmethod
    def task_configure(cls, params, cfg, scene, cfg_f):
        """Write an episode's parameters into the measurement config row ``cfg_f``."""

    @classmethod
    def task_observe(cls, params, cfg, scene, obs_row, layout):
        """Write the entries of the observation that stay fixed during an episode."""

    @classmethod
    def task_measure(cls, engine, replicas, stepped):
        """What the measurement kernel leaves to the task, for ``replicas`` (a slice or an
        index array), after their step (``stepped``) or at their reset."""


    @classmethod
    def task_before_advance(cls, engine):
        """Called just before every replica's control interval (after the actions' zeta is
        written): a task may change the tissues here (a hidden disturbance)."""

    @classmethod
    def task_after_advance(cls, engine):
        """Called just after the control interval, before the measurement (undo what
        ``task_before_advance`` changed that the observation must not see)."""

    @classmethod
    def task_info_columns(cls, engine) -> dict:
        """The task's info keys as columns over every replica."""
        return {}

    @classmethod
    def task_info(cls, engine, i, out) -> dict:
        """Row ``i`` of ``task_info_columns`` as Python values (``out``: that replica's
        measurement as a list)."""
        return {}


def info_row(cols: dict, i: int) -> dict:
    """Row ``i`` of info columns as Python values (the single env's info)."""
    out = {}
    for key, col in cols.items():
        if isinstance(col, dict):
            out[key] = info_row(col, i)
        elif col.dtype == object:
            out[key] = col[i]
        elif col.ndim > 1:
            out[key] = col[i].copy()
        else:
            out[key] = col[i].item()
    return out
