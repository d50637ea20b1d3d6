"""``VertexEnv``: what the vertex-model environments share.

Owns the episode loop (reset, action -> per-cell zeta, run one control interval, observe),
the spaces, the failure path and rendering. A task (``nematic.py``, ``defect_placement.py``)
adds its config keys, its observation extras and its reward terms through the hooks at the end
of the class. Never changes the core: it drives a ``vertex_env.Simulation`` through its public
API (``set_zeta``, ``run``, ``geometry``) and the observables.

Buffers: the coarse-graining writes into arrays allocated once per env (``_obs``); ``step``
returns copies, so an observation a caller keeps is never overwritten by a later step.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..observables import nematic_order
from ..simulation import NumericalInstabilityError, Simulation
from .config import (
    COMMON_RULES,
    SPACE_KEYS,
    ConfigError,
    build_scene,
    flat_layout,
    merge_config,
    whole_steps,
)

MAX_CHARGE = 2.0  # charges in the defect table are clipped to [-2, 2]
DEFECT_COLUMNS = ("charge", "x", "y", "alignment")
KIND_CODES = {None: 0, "vortex": 1, "aster": 2}  # the codes of observables.defect_table
TABLE_DTYPE = np.dtype([("charge", "f8"), ("x", "f8"), ("y", "f8"), ("kind", "i1"),
                        ("alignment", "f8")])


def find_defects(sim) -> np.ndarray:
    """The paper's defects of ``sim`` as a structured array (``observables.defect_table``: the
    fields of ``TABLE_DTYPE`` and more). One name here so tests can replace the finder."""
    from .. import observables

    return observables.defect_table(sim)


def common_defaults() -> dict:
    """The options every vertex env has (see the env class docstrings for their meaning)."""
    return {
        "scene": {"nx": 16, "ny": 16, "p0": 3.2, "zeta": -0.18},
        "control_interval": 1.0,
        "episode_steps": 50,
        "warmup": 0.0,
        "action_mode": "regions",
        "regions": (4, 4),
        "region_update": "step",
        "zeta_range": (-0.36, 0.0),
        "grid": (8, 8),
        "max_defects": 16,
        "observe_defects": True,
        "flat": False,
        "fixed_tissue": False,
        "failure_penalty": 1.0,
        "failure_dir": None,
        "render_width": None,
        "reward_weights": {},
    }


class VertexEnv(gym.Env):
    """Base class of the vertex-model environments; see ``NematicEnv`` for the documentation."""

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 10}
    env_name = "vertex_env/Base"
    task_rules: dict = {}

    # ================================================================== construction
    def __init__(self, render_mode=None, config=None, **kwargs):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ConfigError(f"render_mode must be None or one of "
                              f"{self.metadata['render_modes']}, got {render_mode!r}")
        self.render_mode = render_mode
        cfg = merge_config(self.default_config(), config, self._rules, "config")
        cfg = merge_config(cfg, kwargs, self._rules, "make kwargs")
        self._check_config(cfg)
        self._make_config = cfg
        self.config = cfg
        self._scene = build_scene(cfg)
        self._build_spaces(cfg)
        self.sim: Simulation | None = None
        self._advanced = None  # (failure or None,) of a tissue a vector env advanced in a batch
        self._renderer = None  # render.TissueRenderer, built on the first render()
        self._failure = None
        self._episode = -1
        self._step_count = 0

    @property
    def name(self) -> str:
        """The registered id this env was made with (the class default otherwise)."""
        return self.spec.id if self.spec is not None else self.env_name

    @property
    def _rules(self) -> dict:
        """Validators of every option (class-level, so they are never pickled)."""
        return {**COMMON_RULES, **self.task_rules}

    # ================================================================== public seams
    # What the multi-agent env, the agents and vector envs read (documented, stable names).
    @classmethod
    def option_rules(cls) -> dict:
        """Validators of every option of this env, by name."""
        return {**COMMON_RULES, **cls.task_rules}

    @classmethod
    def option_names(cls) -> set:
        """Every option name ``gymnasium.make`` and ``reset(options=)`` accept (and the scene
        fields)."""
        return set(cls.option_rules()) | {"scene", "reward_weights"}

    @property
    def scene(self):
        """The scene of the current episode (the make-time scene before the first reset)."""
        return self._scene

    @property
    def zeta_map(self):
        """The map between actions and zeta of this env's ``zeta_range`` (``envs.zeta``)."""
        from .zeta import ZetaMap

        return ZetaMap(self.config["zeta_range"])

    @property
    def last_measurement(self) -> dict | None:
        """What the last step (or reset) measured: ``S``, ``director`` (per cell), ``box``,
        ``defects`` (the finder's table or None) and the task's entries."""
        return getattr(self, "_prev", None)

    @property
    def last_defects(self):
        """The defect table of the last measurement (None when the finder did not run)."""
        return getattr(self, "_last_defects", None)

    def bin_cells(self, shape) -> np.ndarray:
        """Flat bin index (row = y, column = x) of every cell's wrapped centre on a
        ``shape = (rows, cols)`` grid of the box, at the current state."""
        return self._bin_cells(shape)

    @property
    def control_steps(self) -> int:
        """Integrator steps in one control interval of the current episode."""
        return self._n_interval

    def zeta_for_step(self, action) -> np.ndarray:
        """The per-cell zeta that ``step(action)`` would apply (the action checked: a bad one
        raises ``ValueError``); nothing changes."""
        return self._cell_zeta(self._check_action(action))

    def advance_externally(self, failure=None) -> None:
        """Declare that the tissue has already been advanced through the coming step's control
        interval (by a batch of tissues, ``vector.BatchedVectorEnv``), with ``failure`` its
        ``NumericalInstabilityError`` or None: the next ``step()`` then only measures."""
        self._advanced = (failure,)

    @classmethod
    def default_config(cls) -> dict:
        """Every option with its default (a fresh dict; change it and pass it as ``config``)."""
        return common_defaults()

    def _check_config(self, cfg):
        """Rules that involve several keys (run after every merge)."""
        scene = build_scene(cfg)
        dt = scene.dt
        whole_steps("control_interval", cfg["control_interval"], dt, 1)
        whole_steps("warmup", cfg["warmup"], dt, 0)
        if cfg["action_mode"] == "regions":
            ry, rx = cfg["regions"]
            if ry > scene.ny or rx > scene.nx:
                raise ConfigError(f"regions = {cfg['regions']} (rows, cols) has more regions "
                                  f"than cells along an axis (ny, nx = {scene.ny}, {scene.nx})")
        self._check_task_config(cfg, scene)

    # ================================================================== spaces
    def _build_spaces(self, cfg):
        scene = self._scene
        if cfg["action_mode"] == "regions":
            self._action_shape = tuple(cfg["regions"])
        else:
            self._action_shape = (scene.n_cells,)
        self.action_space = spaces.Box(-1.0, 1.0, self._action_shape, np.float32)
        gy, gx = cfg["grid"]
        obs = {
            "nematic": spaces.Box(-1.0, 1.0, (2, gy, gx), np.float32),
            "elongation": spaces.Box(0.0, 1.0, (gy, gx), np.float32),
            "zeta": spaces.Box(-1.0, 1.0, (gy, gx), np.float32),
            "time": spaces.Box(0.0, 1.0, (1,), np.float32),
        }
        if cfg["observe_defects"]:
            m = cfg["max_defects"]
            low = np.tile(np.array([-MAX_CHARGE, 0.0, 0.0, -1.0], np.float32), (m, 1))
            high = np.tile(np.array([MAX_CHARGE, 1.0, 1.0, 1.0], np.float32), (m, 1))
            obs["defects"] = spaces.Box(low, high, (m, 4), np.float32)
            obs["defect_mask"] = spaces.Box(0.0, 1.0, (m,), np.float32)
        obs.update(self._task_spaces(cfg))
        self.dict_observation_space = spaces.Dict(obs)
        self._obs = {k: np.zeros(s.shape, np.float32) for k, s in obs.items()}
        if cfg["flat"]:
            self.observation_space = spaces.flatten_space(self.dict_observation_space)
        else:
            self.observation_space = self.dict_observation_space

    @property
    def flat_layout(self) -> dict:
        """Where each Dict entry sits in the flat observation: ``{key: (slice, shape)}``."""
        return flat_layout(self.dict_observation_space)

    # ================================================================== actions
    def zeta_for_action(self, action) -> np.ndarray:
        """The zeta values an action (same shape as the action space) stands for (float64)."""
        return self.zeta_map.zeta(action)

    def action_for_zeta(self, zeta) -> np.ndarray:
        """The action (float32) that applies ``zeta`` (a number or an array of the action shape)."""
        z = np.broadcast_to(np.asarray(zeta, np.float64), self._action_shape)
        return self.zeta_map.action(z).astype(np.float32)

    def _check_action(self, action) -> np.ndarray:
        if isinstance(action, (list, tuple)):
            action = np.asarray(action, np.float64)
        if not isinstance(action, np.ndarray):
            if np.isscalar(action) and self._action_shape == (1,):
                action = np.asarray([action], np.float64)
            else:
                raise ValueError(f"{self.name}: action must be an array of shape "
                                 f"{self._action_shape}, got {type(action).__name__}")
        if not np.issubdtype(action.dtype, np.floating):
            raise ValueError(f"{self.name}: action must hold floats (float32 or float64) "
                             f"in [-1, 1], got dtype {action.dtype}")
        if action.shape != self._action_shape:
            hint = ("one value per region, rows = y, columns = x" if
                    self.config["action_mode"] == "regions" else "one value per cell")
            raise ValueError(f"{self.name}: action must have shape {self._action_shape} "
                             f"({hint}), got {action.shape}")
        if not np.all(np.isfinite(action)):
            raise ValueError(f"{self.name}: action contains NaN or inf: {action!r}")
        return action

    def _cell_zeta(self, action) -> np.ndarray:
        """Per-cell zeta of a checked action (values outside [-1, 1] are clipped)."""
        z = self.zeta_for_action(action)
        if self.config["action_mode"] == "cells":
            return z
        # with region_update="step", _measure re-binned the cells at the current state
        return z.reshape(-1)[self._region_of_cell]

    def _bin_cells(self, shape, centre=None) -> np.ndarray:
        """Flat bin index (row = y, column = x) of every cell's wrapped centre on a grid."""
        ny, nx = shape
        box = self.sim.tissue.box
        c = self.sim.geometry().centre if centre is None else centre
        fx = np.mod(c[:, 0], box[0]) * (nx / box[0])
        fy = np.mod(c[:, 1], box[1]) * (ny / box[1])
        ix = np.minimum(fx.astype(np.int64), nx - 1)
        iy = np.minimum(fy.astype(np.int64), ny - 1)
        return iy * nx + ix

    # ================================================================== episode
    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        cfg = merge_config(self._make_config, options, self._rules, "reset options")
        self._check_config(cfg)
        for key in SPACE_KEYS:
            if cfg[key] != self._make_config[key]:
                raise ConfigError(f"reset options: {key!r} defines the spaces and cannot change "
                                  f"at reset ({self._make_config[key]!r} -> {cfg[key]!r}); make a "
                                  f"new env with gymnasium.make(..., {key}=...)")
        self._check_task_spaces(cfg)
        scene = build_scene(cfg)
        if cfg["action_mode"] == "cells" and scene.n_cells != self._scene.n_cells:
            raise ConfigError(f"reset options: nx, ny set the size of the per-cell action "
                              f"({self._scene.n_cells} cells) and cannot change at reset in "
                              "action_mode='cells'")
        if not cfg["fixed_tissue"]:
            scene = scene.replace(seed=int(self.np_random.integers(0, 2**31 - 1)))
        self.config = cfg
        self._scene = scene
        self._task_reset(cfg)
        self._n_interval = whole_steps("control_interval", cfg["control_interval"], scene.dt, 1)
        self.sim = Simulation(scene)
        if cfg["warmup"] > 0:
            try:
                self.sim.run(cfg["warmup"])
            except NumericalInstabilityError as exc:
                raise NumericalInstabilityError(
                    f"during the warm-up of reset(): {exc}", time=exc.time, step=exc.step,
                    reason=exc.reason, cells=exc.cells, junctions=exc.junctions) from exc
        if cfg["action_mode"] == "regions":
            self._region_of_cell = self._bin_cells(cfg["regions"])
        self._episode += 1
        self._step_count = 0
        self._failure = None
        self._advanced = None
        self._t1_start = len(self.sim.t1_events)
        self._t1_last = self._t1_start
        self._last_defects = None
        m = self._measure()
        self._prev = m
        info = self._info(m, terms={})
        if self.render_mode == "human":
            self.render()
        return self._observation(), info

    def step(self, action):
        if self.sim is None:
            raise RuntimeError(f"{self.name}: call reset() before step()")
        if self._failure is not None:
            raise RuntimeError(f"{self.name}: the episode ended with a numerical failure; "
                               "call reset()")
        action = self._check_action(action)
        zeta = self._cell_zeta(action)
        self.sim.set_zeta(zeta)
        failure = self._simulate()
        self._step_count += 1
        m = self._measure()
        if failure is None:
            terms = self._reward_terms(m, self._prev, zeta)
        else:
            terms = {"failure": -float(self.config["failure_penalty"])}
            reason = failure.reason or "numerical instability"
            self._failure = {"reason": reason, "message": str(failure),
                             "time": failure.time, "integrator_step": failure.step,
                             "env_step": self._step_count, "episode": self._episode,
                             "cells": list(failure.cells), "junctions": list(failure.junctions),
                             "action": np.asarray(action, np.float64).tolist()}
        reward = float(sum(terms.values()))
        self._prev = m
        info = self._info(m, terms)
        terminated = failure is not None
        truncated = (not terminated) and self._step_count >= self.config["episode_steps"]
        if failure is not None:
            info["failure"] = self._failure["reason"]
            info["failure_message"] = str(failure)
            if self.config["failure_dir"] is not None:
                name = (f"{self.name.split('/')[-1]}-seed{self._scene.seed}-"
                        f"ep{self._episode}-step{self._step_count}.npz")
                info["failure_checkpoint"] = str(self.save_failure(
                    Path(self.config["failure_dir"]) / name))
        if self.render_mode == "human":
            self.render()
        return self._observation(), reward, terminated, truncated, info

    def _simulate(self):
        """One control interval of the tissue; returns the failure, or None. When a vector env
        has already advanced this tissue in a batch (``vector.BatchedVectorEnv``), its outcome
        waits in ``_advanced`` and is taken instead."""
        if self._advanced is not None:
            outcome, self._advanced = self._advanced, None
            return outcome[0]
        try:
            self.sim.step(self._n_interval)
        except NumericalInstabilityError as exc:
            return exc
        return None

    # ================================================================== measuring
    @property
    def needs_defects(self) -> bool:
        """Whether the defect finder runs at each step (the observation or the reward needs it)."""
        return bool(self.config["observe_defects"]) or self._task_needs_defects()

    def _measure(self) -> dict:
        """Everything the observation, reward and info need, from the current state."""
        sim = self.sim
        geom = sim.geometry()
        box = sim.tissue.box
        gy, gx = self.config["grid"]
        n_bins = gy * gx
        idx = self._bin_cells((gy, gx), geom.centre)
        if self.config["action_mode"] == "regions" and self.config["region_update"] == "step":
            self._region_of_cell = self._bin_cells(self.config["regions"], geom.centre)
        count = np.bincount(idx, minlength=n_bins).astype(np.float64)
        denom = np.maximum(count, 1.0)
        d = geom.director
        o = self._obs
        o["nematic"][0] = (np.bincount(idx, d[:, 0], n_bins) / denom).reshape(gy, gx)
        o["nematic"][1] = (np.bincount(idx, d[:, 1], n_bins) / denom).reshape(gy, gx)
        o["elongation"][:] = (np.bincount(idx, geom.elongation, n_bins) / denom).reshape(gy, gx)
        zn = self.zeta_map.normalised(sim.tissue.zeta)
        o["zeta"][:] = (np.bincount(idx, zn, n_bins) / denom).reshape(gy, gx)
        o["time"][0] = min(1.0, self._step_count / self.config["episode_steps"])
        S = nematic_order(sim)
        m = {"S": 0.0 if not math.isfinite(S) else float(S),
             "director": d.copy(), "box": np.array(box)}
        if self.needs_defects:
            found = find_defects(sim)
            self._last_defects = found
            m["defects"] = found
        else:
            self._last_defects = None
            m["defects"] = None
        self._task_measure(m)
        if self.config["observe_defects"]:
            self._fill_defect_table(self._order_defects(m["defects"], m), box)
        self._task_observe(m)
        return m

    def _fill_defect_table(self, found, box):
        table = self._obs["defects"]
        mask = self._obs["defect_mask"]
        table[:] = 0.0
        mask[:] = 0.0
        n = min(len(found), len(mask))
        rows = found[:n]
        table[:n, 0] = np.clip(rows["charge"], -MAX_CHARGE, MAX_CHARGE)
        table[:n, 1] = np.mod(rows["x"], box[0]) / box[0]
        table[:n, 2] = np.mod(rows["y"], box[1]) / box[1]
        table[:n, 3] = np.clip(rows["alignment"], -1.0, 1.0)
        mask[:n] = 1.0

    def _order_defects(self, found, m):
        """Rows of the defect table: highest charge first, then by y, then x."""
        return found[np.lexsort((found["x"], found["y"], -found["charge"]))]

    def _observation(self):
        out = {}
        for key, sp in self.dict_observation_space.spaces.items():
            a = np.nan_to_num(self._obs[key], nan=0.0, posinf=0.0, neginf=0.0)
            out[key] = np.clip(a, sp.low, sp.high).astype(np.float32)
        if self.config["flat"]:
            return spaces.flatten(self.dict_observation_space, out)
        return out

    def _info(self, m, terms) -> dict:
        found = m["defects"]
        t1_total = len(self.sim.t1_events)
        t1_step, self._t1_last = t1_total - self._t1_last, t1_total
        info = {
            "S": m["S"],
            "reward_terms": dict(terms),
            "defect_count": -1 if found is None else len(found),
            "plus_one_count": -1 if found is None else int(np.sum(found["charge"] == 1.0)),
            "t1_count": t1_total - self._t1_start,
            "t1_step": int(t1_step),
            "t": self.sim.t,
            "step": self._step_count,
            "scene_seed": self._scene.seed,
            "failure": None,
        }
        info.update(self._task_info(m))
        return info

    # ================================================================== failures
    @property
    def failure(self) -> dict | None:
        """The failure record of the current episode (None if it did not fail)."""
        return self._failure

    def save_failure(self, path) -> Path:
        """Save the last good state of a failed episode for inspection; returns the checkpoint.

        Writes ``path`` (a ``Simulation`` checkpoint, ``.npz``; the per-cell zeta that was being
        applied is part of it) and ``path`` with suffix ``.json`` (the failure record and the
        env config). ``Simulation.load(path).step(1)`` raises the same
        ``NumericalInstabilityError`` again.
        """
        if self._failure is None:
            raise RuntimeError(f"{self.name}: no numerical failure in this episode to save")
        path = Path(path)
        saved = self.sim.save(path)
        record = {"env": self.name, "failure": self._failure,
                  "scene": self._scene.to_dict(), "config": _jsonable(self.config)}
        saved.with_suffix(".json").write_text(json.dumps(record, indent=2))
        return saved

    # ================================================================== rendering
    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode="
                            "'rgb_array' or 'human' to gymnasium.make")
            return None
        if self.sim is None:
            raise RuntimeError(f"{self.name}: call reset() before render()")
        if self._renderer is None or not np.allclose(self._renderer.box, self.sim.tissue.box):
            from .render import TissueRenderer

            width = self.config["render_width"]
            if width is None:  # 30 px per cell column, within [240, 1440]
                width = int(np.clip(30 * self._scene.nx, 240, 1440))
            self._renderer = TissueRenderer(self.sim.tissue.box, self.config["zeta_range"], width)
        frame = self._renderer.frame(self.sim, self._last_defects, self._render_target())
        if self.render_mode == "human":
            self._renderer.show(frame, self.metadata["render_fps"], self._render_text())
            return None
        return frame

    def _render_text(self):
        S = self._prev["S"] if getattr(self, "_prev", None) else float("nan")
        fail = "  FAILED" if self._failure else ""
        return f"t={self.sim.t:7.2f} step {self._step_count:4d}  S={S:+.3f}{fail}"

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # ================================================================== pickling
    def __getstate__(self):
        state = self.__dict__.copy()
        state["_renderer"] = None  # a matplotlib figure: rebuilt on the next render()
        return state

    # ================================================================== task hooks
    def _check_task_config(self, cfg, scene):
        pass

    def _check_task_spaces(self, cfg):
        pass

    def _task_spaces(self, cfg) -> dict:
        return {}

    def _task_reset(self, cfg):
        pass

    def _task_needs_defects(self) -> bool:
        return False

    def _task_measure(self, m):
        pass

    def _task_observe(self, m):
        pass

    def _task_info(self, m) -> dict:
        return {}

    def _render_target(self):
        return None

    def _reward_terms(self, m, prev, zeta) -> dict:
        raise NotImplementedError

    def _activity_cost(self, zeta) -> float:
        return self.zeta_map.cost(zeta)


def _jsonable(value):
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    return value
