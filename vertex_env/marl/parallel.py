"""``VertexParallelEnv``: the vertex-model tasks as a PettingZoo ``ParallelEnv``, one agent per
region of the zeta grid.

Owns the split of one task env into agents: the per-agent action -> the region action of the
task, the per-agent observation (windows of the task's observation grids, nearby defects, own
zeta) and the shared or local rewards. The episode itself (scene, stepping, task reward,
failures, rendering) is the Gymnasium task env of ``vertex_env.envs``, held as ``self.task``
and driven through its ``reset`` / ``step``; nothing of it is re-implemented here.
"""
from __future__ import annotations

import math
import re
import warnings

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from ..envs import factory
from ..envs.base import KIND_CODES, flat_layout
from ..envs.config import SCENE_FIELDS, ConfigError, check_bool, check_choice, check_int
from ..envs.defect_placement import DefectPlacementEnv
from ..envs.nematic import NematicEnv
from ..periodic import minimum_image
from . import local

# options of the multi-agent layer (every other option goes to the task env)
MARL_RULES = {
    "window": lambda n, v: check_int(n, v, 0, 64),
    "local_defects": lambda n, v: check_int(n, v, 0, 64),
    "reward_mode": lambda n, v: check_choice(n, v, ("shared", "local")),
    "flat": check_bool,
}
MARL_DEFAULTS = {"window": 2, "local_defects": 4, "reward_mode": "shared", "flat": True}
MARL_SPACE_KEYS = ("window", "local_defects", "flat")


def task_id(task: str) -> str:
    """The full Gymnasium id of a task name (``"Nematic-v0"`` or ``"vertex_env/Nematic-v0"``)."""
    return factory.task_id(task)


def make_task_env(task: str, render_mode=None, config=None, **options):
    """The Gymnasium task env (unwrapped) of a task id, with make-time options
    (``vertex_env.envs.factory.task_env``)."""
    return factory.task_env(task, render_mode=render_mode, config=config, **options)


def env_name(task: str) -> str:
    """PettingZoo-style name of a task: ``vertex_env/NematicDirected-v0`` -> ``nematic_directed_v0``."""
    base, version = task_id(task).split("/")[-1].rsplit("-", 1)
    return re.sub(r"(?<!^)(?=[A-Z])", "_", base).lower() + "_" + version


class VertexParallelEnv(ParallelEnv):
    """Many local controllers of a vertex-model epithelium: one agent per region of zeta.

    The task env (``vertex_env/Nematic-v0``, ``NematicDirected-v0`` or ``DefectPlacement-v0``,
    see their class docstrings for the tissue, the tasks and every task option) is split into
    ``ry x rx`` agents, one per region of its ``regions = (ry, rx)`` action grid. All agents act
    at once (a parallel env); the AEC version is ``vertex_env.marl.env(...)``.

    ## Agents

    ``"region_{i}_{j}"`` for region row ``i`` (y, row 0 at the bottom) and column ``j`` (x),
    listed row-major in ``possible_agents``. Nobody leaves before the end: every agent is
    truncated together after ``episode_steps``, or terminated together on a numerical failure.

    ## Action space (per agent)

    ``Box(-1, 1, (1,), float32)``: the zeta of the agent's region, mapped to ``zeta_range`` as
    in the task env (``a = 0`` is the paper's -0.18 with the default range). Every live agent
    must act at each step (a missing agent raises ``ValueError``).

    ## Observation space (per agent)

    The agent's region covers ``by x bx`` bins of the task's observation ``grid = (gy, gx)``
    (``gy, gx`` must be multiples of ``ry, rx``; default 8 x 8 bins over 4 x 4 regions, 2 x 2
    bins each). Its window adds ``window`` (2) bins on every side, periodically: ``wy x wx`` =
    ``(by + 2 window) x (bx + 2 window)`` bins centred on the region (6 x 6 by default). A
    ``Dict``, or with ``flat=True`` (default) its ``gymnasium.spaces.flatten``; the slices are in
    ``env.layout``:

    | key             | shape                | meaning                                          |
    |-----------------|----------------------|--------------------------------------------------|
    | `nematic`       | (2, wy, wx)          | the task's `nematic` grid (Qxx, Qxy) in the window |
    | `elongation`    | (wy, wx)             | the task's `elongation` grid in the window       |
    | `zeta`          | (wy, wx)             | the task's `zeta` grid (action units) in the window |
    | `own_zeta`      | (1,)                 | the agent's own zeta now, in action units [-1, 1] |
    | `time`          | (1,)                 | step / episode_steps                             |
    | `defects`       | (local_defects, 4)   | defects inside the window, nearest to the region centre first: charge in [-2, 2], dx / hx, dy / hy in [-1, 1] (offset from the region centre over the window's half size), alignment |
    | `defect_mask`   | (local_defects,)     | 1 for rows holding a defect                      |
    | `direction`     | (2,)                 | NematicDirected: (cos 2phi, sin 2phi) of the requested direction |
    | `target_offset` | (2,)                 | DefectPlacement: minimum-image offset from the region centre to the target over half the box, in [-1, 1] |

    ``defects`` / ``defect_mask`` only with ``observe_defects=True`` and ``local_defects > 0``.
    ``env.state()`` is the task env's whole (flattened) observation, ``env.state_space`` its space.

    ## Rewards

    ``reward_mode="shared"`` (default): every agent gets the task env's reward (the global
    task reward and its terms). ``"local"``: each agent gets the task's terms measured on its
    own region (each term keeps its ``reward_weights`` weight):

    * Nematic: ``order`` = pair order ``<cos 2 beta>`` over the adjacent cell pairs with a cell
      in the region (cells assigned by their wrapped centre after the step); NematicDirected:
      ``<cos 2(psi_c - phi)>`` over the region's cells; ``gain`` its change over the step;
      ``activity`` = ``-|zeta_region| / max(|lo|, |hi|)``.
    * DefectPlacement: ``placement`` stays shared (there is one target); ``stray`` counts the
      charges of the stray defects lying in the agent's region; ``activity`` as above.
    * ``failure``: ``-failure_penalty`` for every agent.

    ``info[agent]["task_reward"]`` is always the global task reward (what the evaluation reports).

    ## Info (per agent)

    The task env's info (``S``, ``defect_count``, ``t``, ``step``, ``failure``,
    ``target_distance`` ...), ``reward_terms`` of the agent, ``task_reward``, ``region`` (i, j).

    ## Arguments

    ``parallel_env(task="vertex_env/Nematic-v0", render_mode=None, config=None, window=2,
    local_defects=4, reward_mode="shared", flat=True, **options)``: ``options`` (and
    ``config``) are the task env's options (``nx``, ``regions``, ``grid``, ``episode_steps``,
    ...); ``action_mode`` must stay "regions". ``reset(seed=..., options={...})`` takes the task
    env's reset options and ``reward_mode``; keys it does not know are ignored with a warning
    (PettingZoo's API test passes ``{"options": 1}``); wrong values raise ``ConfigError``.

    ## Version history

    * v0: initial version.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 10,
                "is_parallelizable": True, "name": "vertex_env_v0"}

    def __init__(self, task="vertex_env/Nematic-v0", render_mode=None, config=None, **options):
        marl = dict(MARL_DEFAULTS)
        for key in list(options):
            if key in MARL_RULES:
                marl[key] = MARL_RULES[key](key, options.pop(key))
        if isinstance(config, dict):
            config = dict(config)
            for key in list(config):
                if key in MARL_RULES:
                    marl[key] = MARL_RULES[key](key, config.pop(key))
        self.task_name = task_id(task)
        self.task = make_task_env(self.task_name, render_mode=render_mode, config=config,
                                  **options)
        cfg = self.task.config
        if cfg["action_mode"] != "regions":
            raise ConfigError("action_mode must be 'regions' in the multi-agent env (one agent "
                              f"per region), got {cfg['action_mode']!r}")
        if cfg["flat"]:
            raise ConfigError("flat belongs to the multi-agent layer here; pass flat=... "
                              "(it flattens each agent's observation), not config['flat']")
        (gy, gx), (ry, rx) = cfg["grid"], cfg["regions"]
        if gy % ry or gx % rx:
            raise ConfigError(f"grid = {cfg['grid']} must be a multiple of regions = "
                              f"{cfg['regions']} along each axis (each region covers whole bins)")
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "name": env_name(self.task_name)}
        self.marl_config = marl
        self.regions = (ry, rx)
        self.possible_agents = [f"region_{i}_{j}" for i in range(ry) for j in range(rx)]
        self.agents = []
        self._index = {a: k for k, a in enumerate(self.possible_agents)}
        self._rows, self._cols = local.window_indices((gy, gx), (ry, rx), marl["window"])
        self._bins = (gy // ry, gx // rx)
        self._build_spaces()
        self._task_obs = None

    # ================================================================== spaces
    def _build_spaces(self):
        w = self.marl_config["window"]
        by, bx = self._bins
        wy, wx = by + 2 * w, bx + 2 * w
        task_spaces = self.task.dict_observation_space.spaces
        obs = {
            "nematic": spaces.Box(-1.0, 1.0, (2, wy, wx), np.float32),
            "elongation": spaces.Box(0.0, 1.0, (wy, wx), np.float32),
            "zeta": spaces.Box(-1.0, 1.0, (wy, wx), np.float32),
            "own_zeta": spaces.Box(-1.0, 1.0, (1,), np.float32),
            "time": spaces.Box(0.0, 1.0, (1,), np.float32),
        }
        m = self.marl_config["local_defects"]
        if "defects" in task_spaces and m > 0:
            low = np.tile(np.array([-2.0, -1.0, -1.0, -1.0], np.float32), (m, 1))
            obs["defects"] = spaces.Box(low, -low, (m, 4), np.float32)
            obs["defect_mask"] = spaces.Box(0.0, 1.0, (m,), np.float32)
        if "direction" in task_spaces:
            obs["direction"] = spaces.Box(-1.0, 1.0, (2,), np.float32)
        if "target" in task_spaces:
            obs["target_offset"] = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.dict_observation_space = spaces.Dict(obs)
        agent_obs = (spaces.flatten_space(self.dict_observation_space)
                     if self.marl_config["flat"] else self.dict_observation_space)
        agent_act = spaces.Box(-1.0, 1.0, (1,), np.float32)
        # one space object per agent, returned as is (PettingZoo's API test checks identity)
        self.observation_spaces = {a: agent_obs for a in self.possible_agents}
        self.action_spaces = {a: agent_act for a in self.possible_agents}
        self.state_space = spaces.flatten_space(self.task.dict_observation_space)

    def observation_space(self, agent):
        return self.observation_spaces[agent]

    def action_space(self, agent):
        return self.action_spaces[agent]

    @property
    def bins(self) -> tuple:
        """Bins of the task's observation grid per region: (rows, cols)."""
        return self._bins

    @property
    def window(self) -> int:
        """Bins an agent's window adds around its region on every side."""
        return self.marl_config["window"]

    @property
    def layout(self) -> dict:
        """Where each Dict entry of an agent's observation sits in the flat one: key -> (slice,
        shape)."""
        return flat_layout(self.dict_observation_space)

    # ================================================================== episode
    def reset(self, seed=None, options=None):
        task_options = None
        if options:
            if not isinstance(options, dict):
                raise ConfigError(f"reset options must be a dict, got {type(options).__name__}")
            known = self.task.option_names() | set(SCENE_FIELDS)
            task_options = {}
            for key, value in options.items():
                if key == "reward_mode":
                    self.marl_config["reward_mode"] = MARL_RULES[key](key, value)
                elif key in MARL_SPACE_KEYS:
                    if value != self.marl_config[key]:
                        raise ConfigError(f"reset options: {key!r} defines the observation space "
                                          "and cannot change at reset; make a new env")
                elif key in known:
                    task_options[key] = value
                else:
                    warnings.warn(f"{self.metadata['name']}: reset option {key!r} is not an option "
                                  "of this env; ignored", stacklevel=2)
        obs, info = self.task.reset(seed=seed, options=task_options)  # refuses new regions/grid
        cfg = self.task.config
        self.agents = list(self.possible_agents)
        box = np.asarray(self.task.sim.tissue.box, float)
        self._box = box
        self._centres = local.region_centres(box, self.regions)
        gy, gx = cfg["grid"]
        w = self.marl_config["window"]
        self._half = np.array([(self._bins[1] / 2 + w) * box[0] / gx,
                               (self._bins[0] / 2 + w) * box[1] / gy])
        z0 = float(self.task.scene.zeta)
        self._own = np.full(len(self.agents), self.task.zeta_map.normalised(z0), np.float64)
        self._task_obs = obs
        local_nematic = self.marl_config["reward_mode"] == "local" and self._is_nematic
        self._prev_local = self._local_order() if local_nematic else None
        obs_out = self._observations(obs)
        infos = {a: self._agent_info(info, k, info["reward_terms"], 0.0)
                 for k, a in enumerate(self.agents)}
        return obs_out, infos

    def step(self, actions):
        if not self.agents:
            raise RuntimeError(f"{self.metadata['name']}: the episode is over (no live agents); "
                               "call reset()")
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise ValueError(f"{self.metadata['name']}: every live agent must act; no action for "
                             f"{missing}")
        a = np.empty(len(self.possible_agents), np.float64)
        for agent in self.agents:
            v = np.asarray(actions[agent], np.float64).reshape(-1)
            if v.shape != (1,):
                raise ValueError(f"{self.metadata['name']}: the action of {agent} must be one "
                                 f"number (shape (1,)), got shape {np.shape(actions[agent])}")
            a[self._index[agent]] = v[0]
        region_action = a.reshape(self.regions).astype(np.float32)
        obs, reward, terminated, truncated, info = self.task.step(region_action)
        self._own = np.clip(a, -1.0, 1.0)
        self._task_obs = obs
        if self.marl_config["reward_mode"] == "shared" or info["failure"] is not None:
            terms = [info["reward_terms"]] * len(self.agents)
        else:
            terms = self._local_terms()
        obs_out = self._observations(obs)
        rewards, infos = {}, {}
        for k, agent in enumerate(self.agents):
            rewards[agent] = float(sum(terms[k].values()))
            infos[agent] = self._agent_info(info, k, terms[k], reward)
        terms_d = {agent: bool(terminated) for agent in self.agents}
        truncs_d = {agent: bool(truncated) for agent in self.agents}
        if terminated or truncated:
            self.agents = []
        return obs_out, rewards, terms_d, truncs_d, infos

    def _agent_info(self, info, k, terms, task_reward):
        return local.agent_info(info, k, terms, task_reward, self.regions)

    # ================================================================== observations
    def _observations(self, task_obs) -> dict:
        rows, cols = self._rows, self._cols
        n = len(self.possible_agents)
        per = {
            "nematic": local.take_windows(task_obs["nematic"], rows, cols),
            "elongation": local.take_windows(task_obs["elongation"], rows, cols),
            "zeta": local.take_windows(task_obs["zeta"], rows, cols),
            "own_zeta": self._own[:, None],
            "time": np.broadcast_to(task_obs["time"], (n, 1)),
        }
        sp = self.dict_observation_space.spaces
        if "defects" in sp:
            per["defects"], per["defect_mask"] = local.local_defect_tables(
                self.task.last_defects, self._centres, self._half, self._box,
                sp["defect_mask"].shape[0])
        if "direction" in sp:
            per["direction"] = np.broadcast_to(task_obs["direction"], (n, 2))
        if "target_offset" in sp:
            d = minimum_image(self.task.target[None, :] - self._centres, self._box)
            per["target_offset"] = np.clip(d / (self._box / 2.0), -1.0, 1.0)
        flat = self.marl_config["flat"]
        out = {}
        for agent in self.agents:
            k = self._index[agent]
            o = {key: np.asarray(per[key][k], np.float32).copy() for key in sp}
            out[agent] = spaces.flatten(self.dict_observation_space, o) if flat else o
        return out

    def state(self) -> np.ndarray:
        """The task env's observation of the whole tissue, flattened (a global state)."""
        if self._task_obs is None:
            raise RuntimeError("call reset() before state()")
        return spaces.flatten(self.task.dict_observation_space, self._task_obs)

    # ================================================================== local rewards
    @property
    def _is_nematic(self) -> bool:
        return isinstance(self.task, NematicEnv)

    def _region_of_cell(self):
        return self.task.bin_cells(self.regions)

    def _local_order(self) -> np.ndarray:
        m = self.task.last_measurement
        n = len(self.possible_agents)
        if getattr(self.task, "phi", None) is None:
            return local.region_pair_order(self.task.sim, m["director"], self._region_of_cell(),
                                           n)
        return local.region_direction_order(m["director"], self.task.phi,
                                            self._region_of_cell(), n)

    def _activity(self) -> np.ndarray:
        zmap = self.task.zeta_map
        return -np.abs(zmap.zeta(self._own)) / max(abs(zmap.lo), abs(zmap.hi))

    def _local_terms(self) -> list:
        w = self.task.config["reward_weights"]
        activity = w["activity"] * self._activity()
        if isinstance(self.task, NematicEnv):
            order = self._local_order()
            gain = order - (order if self._prev_local is None else self._prev_local)
            self._prev_local = order
            return [{"order": float(w["order"] * order[k]), "gain": float(w["gain"] * gain[k]),
                     "activity": float(activity[k])} for k in range(len(order))]
        if isinstance(self.task, DefectPlacementEnv):
            m = self.task.last_measurement
            found = m["defects"]
            d = m["target_distance"]
            sigma = self.task.config["target_sigma"]
            placement = 0.0 if not math.isfinite(d) else math.exp(-d * d / (2 * sigma * sigma))
            matched = -1
            if math.isfinite(d):
                ok = found["charge"] == 1.0
                kind = self.task.config["target_kind"]
                if kind != "any":
                    ok &= found["kind"] == KIND_CODES[kind]
                idx = np.flatnonzero(ok)
                matched = int(idx[np.argmin(m["distance_to_target"][idx])])
            stray = local.region_stray_charge(found, self._box, self.regions, matched)
            return [{"placement": float(w["placement"] * placement),
                     "stray": float(-w["stray"] * stray[k]), "activity": float(activity[k])}
                    for k in range(len(stray))]
        raise ConfigError(f"reward_mode='local' is not defined for {self.task_name}")

    # ================================================================== rendering
    def render(self):
        return self.task.render()

    def close(self):
        self.task.close()
