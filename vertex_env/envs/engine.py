"""``StepEngine``: the control step of B tissues of one task, in a few compiled calls.

The single env (``base.VertexEnv``) is an engine of one replica; the native vector env
(``native_vector.VertexVectorEnv``) an engine of B. Both run the same phases with the same
kernels, so a vector env returns, bit for bit, what its envs return one by one:

1. ``apply_actions``: check every action (shape, float dtype, finite) before any tissue is
   touched, then write each cell's zeta (``measure.write_zeta``);
2. ``advance``: one control interval of every tissue (``Simulation.step``, or for B > 1 one
   ``SimulationBatch.step`` call, parallel over replicas);
3. ``measure``: one measurement pass per tissue (``measure.measure``; for B > 1
   ``measure.measure_batch``, parallel over replicas), writing the observations in place into
   ``obs`` (B, D) and the scalars into ``out`` (B, N_OUT);
4. ``conclude``: rewards, terminations and the info columns, as arrays over the replicas.

Resets restore a start state into the replica's simulation in place (``Simulation.restore``),
so the arrays a batch holds stay valid. What differs between tasks (episode draws, reward terms,
task info) comes from the env class through its documented class methods (``task_*``).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..simulation import NumericalInstabilityError, Simulation
from . import measure as M
from .bank import StartBank
from .config import build_scene, flat_layout, whole_steps
from .zeta import ZetaMap


class StepEngine:
    """B replicas of one task and config (see the module docstring)."""

    def __init__(self, env_cls, cfg: dict, num: int = 1):
        self.env_cls = env_cls
        self.cfg = cfg
        self.num = int(num)
        self.scene = build_scene(cfg)
        self.zmap = ZetaMap(cfg["zeta_range"])
        self.n_interval = whole_steps("control_interval", cfg["control_interval"],
                                      self.scene.dt, 1)
        self.dict_space = env_cls.build_dict_space(cfg)
        self.layout = flat_layout(self.dict_space)
        self.obs_size = sum(int(np.prod(s)) for _, s in self.layout.values())
        self.obs = np.zeros((self.num, self.obs_size), np.float32)
        self.per_cell = cfg["action_mode"] == "cells"
        self.action_shape = env_cls.action_shape_of(cfg, self.scene)
        ry, rx = cfg["regions"]
        self.n_regions = ry * rx
        gy, gx = cfg["grid"]
        ci = np.full(M.N_CI, -1, np.int64)
        ci[[M.CI_GY, M.CI_GX, M.CI_RY, M.CI_RX]] = (gy, gx, ry, rx)
        for key, where in (("nematic", M.CI_NEMATIC), ("elongation", M.CI_ELONGATION),
                           ("zeta", M.CI_ZETA), ("charge", M.CI_CHARGE)):
            if key in self.layout:
                ci[where] = self.layout[key][0].start
        ci[M.CI_REBIN] = int(cfg["action_mode"] == "regions" and cfg["region_update"] == "step")
        self.cfg_i = ci
        self.cfg_f = np.zeros((self.num, M.N_CF))
        self.cfg_f[:, M.CF_LO] = self.zmap.lo
        self.cfg_f[:, M.CF_HI] = self.zmap.hi
        self.cfg_f[:, M.CF_MAX_EDGE] = 0.5 * float(np.min(self.scene.box))
        self.sims: list = [None] * self.num
        self.geoms: list = [None] * self.num
        self.scratch = None
        self._bank = None
        self._batch = None
        self._lists = None
        self._active = np.ones(self.num, np.int64)
        self.episode = np.full(self.num, -1, np.int64)
        self.step_count = np.zeros(self.num, np.int64)
        self.start_index = np.zeros(self.num, np.int64)
        self.t1_start = np.zeros(self.num, np.int64)
        self.t1_last = np.zeros(self.num, np.int64)
        self.t1_step = np.zeros(self.num, np.int64)
        self.prev_out = np.zeros((self.num, M.N_OUT))
        self.failed = np.zeros(self.num, bool)
        self.failures: list = [None] * self.num
        self.params: list = [None] * self.num   # per-episode task parameters (direction, target)
        self.term_names = tuple(env_cls.task_terms()) + ("failure",)
        if len(self.term_names) != M.N_TERMS:
            raise TypeError(f"{env_cls.__name__}.task_terms() must name {M.N_TERMS - 1} terms")
        self.terms = np.zeros((self.num, M.N_TERMS))
        self.cfg_i[M.CI_TASK] = env_cls.task_code
        weights = cfg["reward_weights"]
        for k, name in enumerate(self.term_names[:-1]):
            self.cfg_f[:, M.CF_W0 + k] = weights[name]
        self.last_actions = np.zeros((self.num,) + tuple(self.action_shape), np.float64)
        self._all = np.ones(self.num, np.int64)
        self.index = np.arange(self.num)  # replica numbers (index with a slice or a mask)

    # ================================================================== start states
    @property
    def bank(self) -> StartBank | None:
        """The bank of start states (made or loaded on first use); None for lattice starts."""
        if self.cfg["start"] != "bank":
            return None
        if self._bank is None:
            self._bank = StartBank.get(self.scene, self.cfg["warmup"], self.cfg["bank_size"],
                                       self.cfg["bank_seed"])
        return self._bank

    def _start_state(self, rng, start_index):
        """(state to copy, its index): a bank state, or a fresh warmed-up lattice."""
        bank = self.bank
        if bank is not None:
            i = int(rng.integers(0, bank.size)) if start_index is None else int(start_index)
            if not 0 <= i < bank.size:
                raise ValueError(f"start_index must be in [0, {bank.size}), got {start_index}")
            return bank.state(i), i
        seed = int(rng.integers(0, 2**31 - 1)) if start_index is None else int(start_index)
        sim = Simulation(self.scene.replace(seed=seed))
        if self.cfg["warmup"] > 0:
            try:
                sim.run(self.cfg["warmup"])
            except NumericalInstabilityError as exc:
                raise NumericalInstabilityError(
                    f"during the warm-up of reset(): {exc}", time=exc.time, step=exc.step,
                    reason=exc.reason, cells=exc.cells, junctions=exc.junctions) from exc
        return sim, seed

    def reset_replica(self, i: int, rng, start_index=None, episode_options=None):
        """Start a new episode in replica ``i`` (state, task draws, first measurement)."""
        state, index = self._start_state(rng, start_index)
        if self.sims[i] is None:  # first reset: every replica gets its simulation now
            for k in range(self.num):
                if self.sims[k] is None:
                    self.sims[k] = state.copy()
                    self.geoms[k] = self.sims[k].geometry()  # its own buffers, kept live
            self._lists = None
            self._batch = None
        self.sims[i].restore(state)  # in place (a batch holds these arrays), work space too
        if self.failed[i]:
            self._batch = None  # the batch keeps a failed replica out: build it again
        if self.scratch is None:
            t = self.sims[i].tissue
            self.scratch = M.BatchScratch(self.num, len(t.pos), len(t.cell_he),
                                          int(np.prod(self.cfg["grid"])), self.n_regions)
        params = self.env_cls.task_draw(rng, self.cfg, self.scene, episode_options or {})
        self.params[i] = params
        self.env_cls.task_configure(params, self.cfg, self.scene, self.cfg_f[i])
        self.env_cls.task_observe(params, self.cfg, self.scene, self.obs[i], self.layout)
        self.episode[i] += 1
        self.step_count[i] = 0
        self.start_index[i] = index
        self.failed[i] = False
        self.failures[i] = None
        sim = self.sims[i]
        self.t1_start[i] = sim.t1_count
        self.t1_last[i] = self.t1_start[i]
        self.t1_step[i] = 0
        self._measure_one(i)
        if self.cfg["action_mode"] == "regions" and self.cfg["region_update"] == "reset":
            self.scratch.region_of_cell[i] = self.scratch.cell_region[i]

    # ================================================================== phases
    def check_actions(self, actions, name="env"):
        """float64 (B, n) of checked actions; raises ``ValueError`` on bad ones."""
        a = actions
        want = (self.num,) + tuple(self.action_shape)
        if isinstance(a, np.ndarray) and a.dtype.kind == "f" and (
                a.shape == want or (self.num == 1 and a.shape == self.action_shape)):
            pass  # the common case, checked cheaply
        else:
            if isinstance(a, (list, tuple)):
                a = np.asarray(a, np.float64)
            if not isinstance(a, np.ndarray):
                if np.isscalar(a) and self.action_shape == (1,) and self.num == 1:
                    a = np.asarray([a], np.float64)
                else:
                    raise ValueError(f"{name}: action must be an array of shape "
                                     f"{self.action_shape}, got {type(a).__name__}")
            if a.dtype.kind != "f":
                raise ValueError(f"{name}: action must hold floats (float32 or float64) in "
                                 f"[-1, 1], got dtype {a.dtype}")
            if a.shape != want and not (self.num == 1 and a.shape == self.action_shape):
                hint = ("one value per region, rows = y, columns = x" if not self.per_cell
                        else "one value per cell")
                shape = self.action_shape if self.num == 1 else want
                raise ValueError(f"{name}: action must have shape {shape} ({hint}), got "
                                 f"{a.shape}")
        flat = a.astype(np.float64).reshape(self.num, -1)
        if not np.isfinite(flat).all():
            raise ValueError(f"{name}: action contains NaN or inf: {actions!r}")
        return flat

    def apply_actions(self, actions, mask=None):
        """Write the zeta of every replica in ``mask`` (all) from checked actions (B, n)."""
        lo, hi = self.zmap.lo, self.zmap.hi
        region = self.scratch.region_of_cell
        self.last_actions.reshape(self.num, -1)[:] = actions
        if self.num == 1:
            M.write_zeta(self.sims[0].tissue.zeta, actions[0], region[0], lo, hi, self.per_cell)
            return
        active = self._active if mask is None else mask.astype(np.int64)
        M.write_zeta_batch(self._typed_lists()[0], active, actions, region, lo, hi,
                           self.per_cell)

    def advance(self, mask=None):
        """One control interval of every replica in ``mask``; returns {replica: failure}."""
        self.env_cls.task_before_advance(self)
        try:
            if self.num == 1:
                try:
                    self.sims[0].step(self.n_interval)
                except NumericalInstabilityError as exc:
                    return {0: exc}
                return {}
            batch = self._simulation_batch()
            status = batch.step(self.n_interval)
            return {int(b): batch.errors[int(b)] for b in np.flatnonzero(status != 0)}
        finally:
            self.env_cls.task_after_advance(self)

    def measure(self, mask=None):
        """The measurement pass (and the reward terms) of every replica in ``mask`` (all by
        default), after their step."""
        s = self.scratch
        tissues, geoms = self._typed_lists()
        active = self._all if mask is None else mask.astype(np.int64)
        kernel = M.measure_list if self.num == 1 else M.measure_batch
        kernel(tissues, geoms, active, self.cfg_i, self.cfg_f, self.obs, s.out, self.prev_out,
               self.terms, s.region_of_cell, s.region_acc, s.cell_region, s.bins, s.psi, s.q2)
        self.env_cls.task_measure(self, slice(None) if mask is None else np.flatnonzero(mask),
                                  True)

    def _measure_one(self, i):
        """The measurement of replica ``i`` at its reset (its terms are 0)."""
        s = self.scratch
        tissues, geoms = self._typed_lists()
        one = np.zeros(self.num, np.int64)
        one[i] = M.MEASURE_AT_RESET
        M.measure_list(tissues, geoms, one, self.cfg_i, self.cfg_f, self.obs, s.out,
                       self.prev_out, self.terms, s.region_of_cell, s.region_acc, s.cell_region,
                       s.bins, s.psi, s.q2)
        self.env_cls.task_measure(self, np.array([i]), False)

    def conclude(self, stepped, failures):
        """Rewards and terminations after ``measure``, for the replicas ``stepped`` (a slice or
        an index array). Returns (rewards (B,), terminated (B,)); for a single env without a
        failure (reward, False), the same sum in the same order."""
        if self.num == 1 and not failures:  # the single env: the same sums, in Python floats
            self.step_count[0] += 1
            total = self.sims[0].t1_count
            self.t1_step[0] = total - self.t1_last[0]
            self.t1_last[0] = total
            t0, t1, t2, t3 = self.terms[0].tolist()
            return ((t0 + t1) + t2) + t3, False
        self.step_count[stepped] += 1
        for i in self.index[stepped]:
            total = self.sims[i].t1_count
            self.t1_step[i] = total - self.t1_last[i]
            self.t1_last[i] = total
        for i, exc in failures.items():
            self.terms[i] = 0.0
            self.terms[i, -1] = -float(self.cfg["failure_penalty"])
            self.failed[i] = True
            self.failures[i] = {"reason": exc.reason or "numerical instability",
                                "message": str(exc), "time": exc.time,
                                "integrator_step": exc.step,
                                "env_step": int(self.step_count[i]),
                                "episode": int(self.episode[i]), "cells": list(exc.cells),
                                "junctions": list(exc.junctions),
                                "action": self.last_actions[i].tolist()}
        t = self.terms
        rewards = t[:, 0] + t[:, 1]
        rewards += t[:, 2]
        rewards += t[:, 3]
        return rewards, self.failed.copy()

    def defect_table(self, i):
        """Replica i's defects of the last measurement (``observables.DEFECT_DTYPE``), or None
        when no finder runs."""
        if getattr(self, "finder", None) is not None:
            return self.finder.table(i)
        found = getattr(self, "defects", None)
        return None if found is None else found[i]

    # ================================================================== infos
    def info_columns(self) -> dict:
        """The info of every replica as columns: {key: (B,) array} (``reward_terms``: a dict of
        columns); what a vector env reports. ``info_dict(i)`` is row i of it as Python values
        (the single env's info; the tests check both agree)."""
        out = self.scratch.out
        cols = {
            "S": out[:, M.OUT_S].copy(),
            "S_kappa": out[:, M.OUT_S_KAPPA].copy(),
            "t1_count": self.t1_last - self.t1_start,
            "t1_step": self.t1_step.copy(),
            "t": np.array([s.t for s in self.sims]),
            "step": self.step_count.copy(),
            "start_index": self.start_index.copy(),
            "fine_charges": out[:, M.OUT_CHARGED].astype(np.int64),
            "failure": np.array([None if f is None else f["reason"] for f in self.failures],
                                dtype=object),
            "reward_terms": {k: self.terms[:, n].copy() for n, k in enumerate(self.term_names)},
        }
        cols.update(self.env_cls.task_info_columns(self))
        return cols

    def info_dict(self, i: int) -> dict:
        """Row ``i`` of ``info_columns()`` as Python values, without building the columns."""
        out = self.scratch.out[i].tolist()
        f = self.failures[i]
        info = {
            "S": out[M.OUT_S],
            "S_kappa": out[M.OUT_S_KAPPA],
            "t1_count": int(self.t1_last[i] - self.t1_start[i]),
            "t1_step": int(self.t1_step[i]),
            "t": self.sims[i].t,
            "step": int(self.step_count[i]),
            "start_index": int(self.start_index[i]),
            "fine_charges": int(out[M.OUT_CHARGED]),
            "failure": None if f is None else f["reason"],
            "reward_terms": dict(zip(self.term_names, self.terms[i].tolist())),
        }
        info.update(self.env_cls.task_info(self, i, out))
        return info

    # ================================================================== pickling
    def __getstate__(self):
        state = self.__dict__.copy()
        state["_lists"] = None   # numba typed lists and batches: rebuilt on first use
        state["_batch"] = None
        state["_bank"] = None    # the bank is found again (in the process or on disk)
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        self.geoms = [None if s is None else s.geometry() for s in self.sims]

    # ================================================================== batches
    def forget_batch(self):
        """Build the ``SimulationBatch`` again at the next advance (it keeps a failed replica
        out until then)."""
        self._batch = None

    def typed_lists(self):
        """(tissues, geometries) of the replicas as numba typed lists (for batch kernels)."""
        return self._typed_lists()

    def _typed_lists(self):
        if self._lists is None:
            from numba.typed import List

            tissues, geoms = List(), List()
            for sim, geom in zip(self.sims, self.geoms):
                tissues.append(sim.tissue)
                geoms.append(geom)
            self._lists = (tissues, geoms)
        return self._lists

    def _simulation_batch(self):
        if self._batch is None:
            from ..batch import SimulationBatch

            self._batch = SimulationBatch(self.sims)
        return self._batch

    @property
    def batchable(self) -> bool:
        return self.scene.integrator != "adaptive"

    # ================================================================== failures
    def save_failure(self, i, path, env_name) -> Path:
        if self.failures[i] is None:
            raise RuntimeError(f"{env_name}: no numerical failure in this episode to save")
        import json

        path = Path(path)
        saved = self.sims[i].save(path)
        record = {"env": env_name, "failure": self.failures[i],
                  "scene": self.sims[i].scene.to_dict(), "config": _jsonable(self.cfg)}
        saved.with_suffix(".json").write_text(json.dumps(record, indent=2, default=str))
        return saved


def _jsonable(value):
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return value
