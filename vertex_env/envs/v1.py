"""The ``-v1`` environments: ``NematicEnvV1`` (``Nematic-v1``, ``NematicDirected-v1``) and
``DefectPlacementEnvV1`` (``DefectPlacement-v1``), on their base ``VertexEnvV1``.

What changed from v0 (the v0 classes are untouched, bit for bit), and why:

* Euler ``dt = 0.05`` by default instead of the paper's 0.01: the project's accuracy study
  (``docs/accuracy/``, README "Accuracy") finds Euler dt = 0.05 within the ensemble error of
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
class methods (``task_*``), which the vector env calls for all its replicas at once.
"""
from __future__ import annotations

import math
from pathlib import Path

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from . import measure as M
from .config import (
    COMMON_RULES,
    ConfigError,
    build_scene,
    check_bool,
    check_choice,
    check_float,
    check_int,
    check_pair,
    merge_config,
    whole_steps,
)
from .engine import StepEngine, flat_layout
from .zeta import ZetaMap

MAX_CHARGE = 2.0
V0_ONLY = {
    "episode_steps": "the horizon of a -v1 env is registered: gymnasium.make(id, "
                     "max_episode_steps=N) (default: the id's max_episode_steps)",
    "fixed_tissue": "use start_index=i (always bank state i) at make time or in reset(options=)",
}


def _optional_index(name, v):
    return None if v is None else check_int(name, v, 0, 2**31 - 1)


_SHARED = ("control_interval", "warmup", "action_mode", "regions", "region_update", "zeta_range",
           "grid", "observe_defects", "max_defects", "flat", "failure_penalty", "failure_dir",
           "render_width")
V1_RULES = {
    **{key: COMMON_RULES[key] for key in _SHARED},  # the same checks as the -v0 envs
    "start": lambda n, v: check_choice(n, v, ("bank", "lattice")),
    "bank_size": lambda n, v: check_int(n, v, 1, 4096),
    "bank_seed": lambda n, v: check_int(n, v, 0, 2**31 - 1),
    "start_index": _optional_index,
    "observe_charge": check_bool,
}
RESET_KEYS = ("start_index",)  # what reset(options=) may change for one episode (and task keys)


def v1_defaults() -> dict:
    """The options every -v1 env has (see ``NematicEnvV1`` for their meaning)."""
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


class VertexEnvV1(gym.Env):
    """Base of the -v1 environments; ``NematicEnvV1`` documents them."""

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 10}
    env_name = "vertex_env/Base-v1"
    task_rules: dict = {}
    task_reset_keys: tuple = ()

    # ================================================================== construction
    def __init__(self, render_mode=None, config=None, **kwargs):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ConfigError(f"render_mode must be None or one of "
                              f"{self.metadata['render_modes']}, got {render_mode!r}")
        for key in list(kwargs) + list(config or {}):
            if key in V0_ONLY:
                raise ConfigError(f"{key!r} is an option of the -v0 envs only: {V0_ONLY[key]}")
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
        return {**V1_RULES, **cls.task_rules}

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
        return v1_defaults()

    @classmethod
    def check_config(cls, cfg):
        """Rules that involve several options."""
        scene = build_scene(cfg)
        if scene.integrator == "adaptive":
            raise ConfigError("integrator: the -v1 envs take fixed-step schemes (a control "
                              "interval is a whole number of steps); use the -v0 envs for "
                              "the adaptive scheme")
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
        cls.task_check_config(cfg, scene)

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
                raise ConfigError(f"reset options: {key!r} cannot change at reset in the -v1 envs "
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


# ====================================================================== Nematic-v1
def _direction(name, v):
    if v is None or v == "random":
        return v
    return check_float(name, v, -1e6, 1e6)


def _weighted(w, x):
    return w * x + 0.0  # + 0.0: no negative zeros in the rewards


class NematicEnvV1(VertexEnvV1):
    """Drive a vertex-model epithelium to nematic order by modulating the activity zeta locally
    (``vertex_env/Nematic-v1``; ``vertex_env/NematicDirected-v1`` with a direction drawn at
    each reset).

    The tissue is the shape-tension vertex model of Rozman, Sknepnek and Yeomans (PRL 2023), as in
    ``Nematic-v0`` (whose docstring explains the model in a few lines); the agent sets zeta
    region by region (or cell by cell) every control step and is paid the order of the cell
    directors.

    ## Action space

    ``Box(-1, 1, shape, float32)``: ``zeta = lo + (a + 1) / 2 (hi - lo)`` in ``zeta_range`` =
    (-0.36, 0) (``envs.zeta.ZetaMap``; ``a = 0`` is the paper's -0.18). Regions (default 4 x 4,
    row 0 at the bottom; ``region_update="step"`` re-bins the cells by their centre at every
    step) or one value per cell (``action_mode="cells"``). Values outside [-1, 1] are clipped;
    NaN, inf, a non-float dtype or a wrong shape raise ``ValueError``.

    ## Observation space

    A ``Dict`` (or with ``flat=True`` its flattening, slices in ``env.unwrapped.flat_layout``);
    grids have shape ``grid`` = (gy, gx) = (8, 8), row = y bin (row 0 at the bottom), cells
    binned by their wrapped centre, vertices by their wrapped position, an empty bin reads 0.
    Every entry is a view of one float32 array (one copy of the env's buffer per step).

    | key           | shape        | range   | meaning                                                  |
    |---------------|--------------|---------|----------------------------------------------------------|
    | `charge`      | (gy, gx)     | [-2, 2] | sum of the exact charges of the three-cell loops of the vertices in the bin (``observables.fine_charges``: +-1/2 per vertex, +-1 at a four-fold vertex; they sum to 0 over the box); ``observe_charge=False`` drops it |
    | `elongation`  | (gy, gx)     | [0, 1]  | bin mean of the elongation kappa = (g1 - g2) / (g1 + g2)   |
    | `nematic`     | (2, gy, gx)  | [-1, 1] | bin mean of (cos 2psi, sin 2psi) of the cell directors (Qxx, Qxy) |
    | `zeta`        | (gy, gx)     | [-1, 1] | bin mean of the cells' zeta, in action units              |
    | `direction`   | (2,)         | [-1, 1] | (cos 2phi, sin 2phi) of the requested direction (NematicDirected) |
    | `defects`, `defect_mask` | (max_defects, 4), (max_defects,) | | the paper's finder, as in v0 (only with ``observe_defects=True``, which runs the finder every step and costs about four control steps of simulation at 16 x 16) |

    Time is not observed: the horizon is a truncation (see "Episode end").

    ## Rewards

    ``reward = sum(info["reward_terms"].values())``; every term is weighted by
    ``reward_weights`` and every term is present at every step (0 when not paid):

    * ``order`` (weight 1): S = <cos 2 beta> over adjacent cell pairs (as
      ``observables.nematic_order``) after the step, or with a direction phi
      S_phi = <cos 2(psi_c - phi)> over the cells with a director;
    * ``gain`` (0): its change over the step; ``activity`` (0): ``-<|zeta_c|> / max(|lo|, |hi|)``;
    * ``failure``: ``-failure_penalty`` (1) on the step where the simulation failed (the other
      terms are 0 then).

    ## Starting state

    A state of the bank of warmed-up tissues (``bank.StartBank``): ``bank_size`` = 64 tissues,
    each the paper's perturbed lattice (lattice seeds from ``bank_seed`` = 0) run for ``warmup``
    = 300 time units at the scene's zeta; the bank is made on first use (at 16 x 16 about 12 s
    of CPU on an idle machine, on both cores) and cached on disk. A reset draws one from the env's RNG (``reset(seed=s)``
    reproduces the episode) or takes ``start_index``. Use another ``bank_seed`` for
    evaluation to start from states never seen in training. ``start="lattice"``: a fresh
    perturbed lattice at every reset instead (warmed up for ``warmup`` at every reset).

    ## Episode end

    * Truncation after ``max_episode_steps`` control steps (registered: 50 for Nematic, 100
      for DefectPlacement; ``gymnasium.make(id, max_episode_steps=N)`` changes it, and the
      native vector env takes the same argument). The env itself never truncates.
    * Termination only on a numerical failure (``NumericalInstabilityError`` in the core): the
      observation is that of the last good state, ``info["failure"]`` the reason,
      ``info["failure_message"]`` the message; ``save_failure(path)`` or ``failure_dir`` keep
      the state.

    ## Info

    ``S``, ``S_kappa`` (|<kappa e^{2i psi}>| over the cells: the order weighted by elongation),
    ``reward_terms``, ``t1_count`` (T1s since the episode start), ``t1_step`` (in the last
    step), ``t``, ``step``, ``start_index`` (the bank state, or the lattice seed),
    ``fine_charges`` (vertices with a non-zero three-cell-loop charge), ``failure``;
    NematicDirected: ``S_direction``, ``S_kappa_direction`` (<kappa cos 2(psi - phi)>),
    ``direction`` (phi).

    ## Arguments

    ``gymnasium.make("vertex_env/Nematic-v1", render_mode=None, config=None,
    max_episode_steps=50, **options)``; options are fixed at make time (so vectorised copies
    stay alike); ``reset(options=...)`` takes only ``start_index`` and, here, ``direction``.

    * ``scene`` or any scene field (``nx``, ``ny``, ``p0``, ``zeta``, ``dt``, ...): default
      16 x 16, p0 = 3.2, zeta = -0.18, dt = 0.05 (fixed-step schemes only);
    * ``control_interval`` (1.0; a whole number of steps), ``start`` ("bank" | "lattice"),
      ``warmup`` (300.0), ``bank_size`` (64), ``bank_seed`` (0), ``start_index`` (None);
    * ``action_mode``, ``regions``, ``region_update``, ``zeta_range``, ``grid``,
      ``observe_charge`` (True), ``observe_defects`` (False), ``max_defects`` (16),
      ``flat`` (False), ``reward_weights``, ``failure_penalty``, ``failure_dir``,
      ``render_width``;
    * ``direction``: None (Nematic-v1), an angle in radians, or "random" (NematicDirected-v1).

    The -v0 options ``episode_steps`` and ``fixed_tissue`` raise ``ConfigError`` naming their
    replacement.

    ## Version history

    * v1: Euler dt = 0.05, warmed-up start states, registered horizon, no time in the
      observation, the charge grid, one compiled measurement pass, native vector env.
    * v0: initial version (``NematicEnv``).
    """

    env_name = "vertex_env/Nematic-v1"
    task_rules = {"direction": _direction}
    task_reset_keys = ("direction",)

    @classmethod
    def default_config(cls) -> dict:
        cfg = v1_defaults()
        cfg["direction"] = None
        cfg["reward_weights"] = {"order": 1.0, "gain": 0.0, "activity": 0.0}
        return cfg

    @classmethod
    def task_spaces(cls, cfg) -> dict:
        if cfg["direction"] is None:
            return {}
        return {"direction": spaces.Box(-1.0, 1.0, (2,), np.float32)}

    @classmethod
    def task_terms(cls) -> tuple:
        return ("order", "gain", "activity")

    @classmethod
    def task_draw(cls, rng, cfg, scene, options) -> dict:
        d = options.get("direction", cfg["direction"])
        if (d is None) != (cfg["direction"] is None):
            raise ConfigError("reset options: 'direction' cannot switch between None and a "
                              "direction (it adds or removes an observation entry)")
        if d is None:
            return {"phi": None}
        if d == "random":
            return {"phi": float(rng.uniform(0.0, math.pi))}
        return {"phi": float(np.mod(d, math.pi))}

    @classmethod
    def task_configure(cls, params, cfg, scene, cfg_f):
        phi = params["phi"]
        cfg_f[M.CF_HAS_DIRECTION] = 0.0 if phi is None else 1.0
        if phi is not None:
            cfg_f[M.CF_UX] = math.cos(2.0 * phi)
            cfg_f[M.CF_UY] = math.sin(2.0 * phi)

    @classmethod
    def task_observe(cls, params, cfg, scene, obs_row, layout):
        if params["phi"] is not None:
            where, _ = layout["direction"]
            obs_row[where] = (math.cos(2.0 * params["phi"]), math.sin(2.0 * params["phi"]))

    @classmethod
    def task_info_columns(cls, engine) -> dict:
        if engine.cfg["direction"] is None:
            return {}
        out = engine.scratch.out
        return {"S_direction": out[:, M.OUT_S_DIRECTION].copy(),
                "S_kappa_direction": out[:, M.OUT_S_KAPPA_DIRECTION].copy(),
                "direction": np.array([p["phi"] for p in engine.params])}

    @classmethod
    def task_info(cls, engine, i, out) -> dict:
        if engine.cfg["direction"] is None:
            return {}
        return {"S_direction": out[M.OUT_S_DIRECTION],
                "S_kappa_direction": out[M.OUT_S_KAPPA_DIRECTION],
                "direction": engine.params[i]["phi"]}

    @classmethod
    def task_measure(cls, engine, replicas, stepped):
        if engine.cfg["observe_defects"]:
            find_defects_into(engine, engine.index[replicas], None)


# ====================================================================== defects
def find_defects_into(engine, replicas, target):
    """The paper's finder on each replica; its table into the observation (rows sorted by
    charge then y then x, or by distance to ``target`` (B, 2) when given) and
    ``engine.defects``; returns the distances to the targets (or None)."""
    from ..observables import defect_table

    if not hasattr(engine, "defects"):
        engine.defects = [None] * engine.num
    layout = engine.layout
    dist_out = []
    for i in replicas:
        sim = engine.sims[i]
        found = defect_table(sim)
        box = sim.tissue.box
        if target is None:
            order = np.lexsort((found["x"], found["y"], -found["charge"]))
            dist = None
        else:
            d = np.stack([found["x"], found["y"]], axis=1) - target[i]
            d -= box * np.round(d / box)
            dist = np.hypot(d[:, 0], d[:, 1])
            order = np.lexsort((-found["charge"], dist))
            dist = dist[order]
        found = found[order]
        engine.defects[i] = found
        dist_out.append(dist)
        if "defects" in layout:
            row = engine.obs[i]
            (tw, tshape), (mw, _) = layout["defects"], layout["defect_mask"]
            table = np.zeros(tshape, np.float32)
            mask = np.zeros(tshape[0], np.float32)
            n = min(len(found), tshape[0])
            table[:n, 0] = np.clip(found["charge"][:n], -MAX_CHARGE, MAX_CHARGE)
            table[:n, 1] = np.mod(found["x"][:n], box[0]) / box[0]
            table[:n, 2] = np.mod(found["y"][:n], box[1]) / box[1]
            table[:n, 3] = np.clip(found["alignment"][:n], -1.0, 1.0)
            np.clip(table[:, 1:3], 0.0, 1.0, out=table[:, 1:3])
            mask[:n] = 1.0
            row[tw] = table.reshape(-1)
            row[mw] = mask
    return dist_out


# ====================================================================== DefectPlacement-v1
def _target(name, v):
    if v == "random":
        return v
    return check_pair(name, v, lambda n, x: check_float(n, x, 0.0, 1.0))


class DefectPlacementEnvV1(VertexEnvV1):
    """Place a +1 defect of the cell-director field at a target (``vertex_env/DefectPlacement-v1``).

    As ``NematicEnvV1`` (tissue, actions, grids, start states, episode end, arguments), with:

    ## Task

    A target drawn uniformly in the box at each reset (``target="random"``, from the env's RNG)
    or ``target=(fx, fy)`` (box fractions; also a reset option); a +1 defect of the paper's
    finder (vortex or aster, or ``target_kind``) should sit there. 24 x 24 cells by default.

    ## Observation space

    The ``NematicEnvV1`` grids (with ``charge``) plus ``target`` (2,) in [0, 1] (x / Lx, y / Ly)
    and the finder's table (``defects`` (max_defects, 4): charge, x / Lx, y / Ly, alignment;
    ``defect_mask``) of the defects within ``finder_radius`` of the target, nearest first
    (``observe_defects`` is True here).

    ## Rewards

    * ``placement`` (1): ``exp(-d^2 / (2 target_sigma^2))``, ``d`` the minimum-image distance
      from the target to the nearest +1 defect (of ``target_kind``) that the paper's finder
      finds among the vertices within ``finder_radius`` = 4 of the target (``envs.finder``: the
      same algorithm on that window, in one compiled pass); 0 if none (beyond 4 the term is
      below exp(-2) = 0.14 anyway); ``target_sigma`` = 2. The window keeps the finder at about a
      sixth of the simulation step at 24 x 24 (the whole-tissue finder costs about twice the
      step). Against the whole-tissue finder on warmed-up 24 x 24 tissues (155 targets, half of
      them next to a +1 defect): ``is_success`` agrees on every one, the placement term differs
      by 0.034 on average (0.016 with ``finder_radius=5``, 0.005 with 6, 0.0003 with 8, at
      about 1.6, 2.2 and 3.5 times the cost);
    * ``stray`` (0.02): ``-sum |q|`` of the exact three-cell-loop charges of the vertices
      farther than ``success_radius`` from the target (the v0 term counted the finder's other
      defects; the exact charges cost nothing more and sum to zero over the box, so a +1 at
      the target leaves at least its compensating charge outside);
    * ``activity`` (0), ``failure`` as in ``NematicEnvV1``.

    ## Info

    The ``NematicEnvV1`` keys plus ``target`` (x, y), ``target_distance`` (inf if there is no
    +1 defect), ``is_success`` (``d <= success_radius`` = 2), ``defect_count`` (defects found),
    ``charge_at_target`` (net exact charge within ``success_radius`` of the target).

    ## Version history

    * v1: as ``NematicEnvV1`` v1; the finder on a window around the target; the stray term
      from the exact charges.
    * v0: initial version (``DefectPlacementEnv``).
    """

    env_name = "vertex_env/DefectPlacement-v1"
    task_rules = {
        "target": _target,
        "target_kind": lambda n, v: check_choice(n, v, ("any", "vortex", "aster")),
        "target_sigma": lambda n, v: check_float(n, v, 0.0, 1e3, lo_open=True),
        "success_radius": lambda n, v: check_float(n, v, 0.0, 1e3, lo_open=True),
        "finder_radius": lambda n, v: check_float(n, v, 0.0, 1e3, lo_open=True),
    }
    task_reset_keys = ("target",)
    task_code = M.TASK_PLACEMENT

    @classmethod
    def default_config(cls) -> dict:
        cfg = v1_defaults()
        cfg["scene"] = {**cfg["scene"], "nx": 24, "ny": 24}
        cfg["observe_defects"] = True
        cfg["target"] = "random"
        cfg["target_kind"] = "any"
        cfg["target_sigma"] = 2.0
        cfg["success_radius"] = 2.0
        cfg["finder_radius"] = 4.0
        cfg["reward_weights"] = {"placement": 1.0, "stray": 0.02, "activity": 0.0}
        return cfg

    @classmethod
    def task_check_config(cls, cfg, scene):
        if not cfg["observe_defects"]:
            raise ConfigError("observe_defects: DefectPlacement-v1 always runs the defect "
                              "finder (its reward needs it); it cannot be False")

    @classmethod
    def task_spaces(cls, cfg) -> dict:
        return {"target": spaces.Box(0.0, 1.0, (2,), np.float32)}

    @classmethod
    def task_terms(cls) -> tuple:
        return ("placement", "stray", "activity")

    @classmethod
    def task_draw(cls, rng, cfg, scene, options) -> dict:
        t = options.get("target", cfg["target"])
        fraction = rng.uniform(0.0, 1.0, 2) if t == "random" else np.array(t, float)
        return {"target_fraction": fraction, "target": fraction * scene.box}

    @classmethod
    def task_configure(cls, params, cfg, scene, cfg_f):
        cfg_f[M.CF_HAS_TARGET] = 1.0
        cfg_f[M.CF_TX], cfg_f[M.CF_TY] = params["target"]
        cfg_f[M.CF_RADIUS] = cfg["success_radius"]

    @classmethod
    def task_observe(cls, params, cfg, scene, obs_row, layout):
        where, _ = layout["target"]
        obs_row[where] = params["target_fraction"]

    @classmethod
    def task_measure(cls, engine, replicas, stepped):
        from . import finder as F

        if getattr(engine, "finder", None) is None:
            t = engine.sims[0].tissue
            engine.finder = F.FinderScratch(engine.num, len(t.pos), len(t.cell_he))
        active = np.zeros(engine.num, np.int64)
        active[replicas] = M.MEASURE_AFTER_STEP if stepped else M.MEASURE_AT_RESET
        tissues, geoms = engine.typed_lists()
        fs = engine.finder
        targets = np.ascontiguousarray(engine.cfg_f[:, [M.CF_TX, M.CF_TY]])
        weights = np.ascontiguousarray(engine.cfg_f[:, M.CF_W0])
        kind = {"any": 0, "vortex": 1, "aster": 2}[engine.cfg["target_kind"]]
        lay = engine.layout
        kernel = F.placement_batch if (engine.num > 1 and stepped) else F.placement_list
        kernel(tissues, geoms, active, targets, float(engine.cfg["finder_radius"]), kind,
               float(engine.cfg["target_sigma"]), weights, True, True,
               lay["defects"][0].start, lay["defect_mask"][0].start, engine.obs, engine.terms,
               fs.found, fs.scratch_i, fs.scratch_f, fs.q2, fs.x, fs.y, fs.align, fs.core)
        if fs.found[replicas, 2].any():
            import warnings

            warnings.warn("DefectPlacement-v1: a distance-3 ring had more than "
                          f"{F.RING_CAPACITY} cells; no defect reported this step", RuntimeWarning)

    @classmethod
    def task_info_columns(cls, engine) -> dict:
        d = engine.finder.found[:, 0].copy()
        return {"target": np.array([p["target"] for p in engine.params], float),
                "target_distance": d,
                "is_success": d <= engine.cfg["success_radius"],
                "defect_count": engine.finder.found[:, 1].astype(np.int64),
                "charge_at_target": engine.scratch.out[:, M.OUT_CHARGE_NEAR_TARGET].copy()}

    @classmethod
    def task_info(cls, engine, i, out) -> dict:
        d = float(engine.finder.found[i, 0])
        return {"target": np.array(engine.params[i]["target"], float), "target_distance": d,
                "is_success": bool(d <= engine.cfg["success_radius"]),
                "defect_count": int(engine.finder.found[i, 1]),
                "charge_at_target": out[M.OUT_CHARGE_NEAR_TARGET]}

    def render_target(self):
        p = self.engine.params[0]
        return None if p is None else p["target"]
