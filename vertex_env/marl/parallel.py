"""``VertexParallelEnv``: a task as a PettingZoo ``ParallelEnv``, one agent per region.

Owns the split of one task env into agents: the per-agent action -> the region action of the
task, the per-agent observation and the shared or local rewards. The episode itself (scene,
stepping, task reward, failures, rendering) is the Gymnasium task env of ``vertex_env.envs``,
held as ``self.task`` and driven through its ``reset`` / ``step``. Every per-agent quantity is
computed for all agents at once:

* observations: one precomputed gather. The agents' observations are rows of
  ``source[index]``, ``source`` = the task's flat observation followed by the agents' own zeta
  and their offsets to the target; ``index`` (n_agents, d) is built once from the window
  geometry, so a step costs one ``numpy.take`` whatever the number of agents;
* local rewards: the per-region orders and charges the task's compiled measurement pass
  already accumulates (``VertexEnv.region_orders``), as arrays over the agents.

Uses only the task env's documented methods (``reset``, ``step``, ``region_orders``,
``observation_buffer``, ``episode_parameters``, ``zeta_map``, ``flat_layout``, ``scene``).
"""
from __future__ import annotations

import warnings

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from .. import registry
from ..envs.config import ConfigError, check_bool, check_choice, check_float, check_int
from ..envs.defect_placement import DefectPlacementEnv
from ..envs.engine import flat_layout
from ..envs.global_order import GlobalOrderEnv
from ..envs.nematic import NematicEnv
from ..periodic import minimum_image
from . import local

MARL_RULES = {
    "window": lambda n, v: check_int(n, v, 0, 64),
    "reward_mode": lambda n, v: check_choice(n, v, ("shared", "local", "mixed")),
    "local_weight": lambda n, v: check_float(n, v, 0.0, 1.0),
    "observe_position": check_bool,
    "flat": check_bool,
    "max_episode_steps": lambda n, v: check_int(n, v, 1, 10**7),
}
MARL_DEFAULTS = {"window": 2, "reward_mode": "shared", "flat": True, "max_episode_steps": None,
                 "local_weight": 0.5, "observe_position": False}
GRID_KEYS = ("charge", "elongation", "elongation_rate", "nematic", "zeta")


class VertexParallelEnv(ParallelEnv):
    """Many local controllers of a vertex-model epithelium (any task id): one agent per
    region of the task's ``regions`` action grid.

    ## Agents

    ``"region_{i}_{j}"`` (region row i = y, row 0 at the bottom; column j = x), row-major in
    ``possible_agents``. All act at once; all are truncated together after
    ``max_episode_steps`` (default: the id's registered horizon) or terminated together on a
    numerical failure.

    ## Action space (per agent)

    ``Box(-1, 1, (1,), float32)``: its region's zeta through the task's ``zeta_map``.

    ## Observation space (per agent)

    The agent's region covers ``by x bx`` bins of the task grid (``grid`` must be a multiple of
    ``regions``); its window adds ``window`` (2) bins on every side, periodically
    (``wy x wx``). A Dict (``flat=False``) or its flattening (``flat=True``, default; slices in
    ``env.layout``), each a row of one gather:

    * ``charge`` (wy, wx): the task's exact-charge grid in the window (with
      ``observe_charge``);
    * ``elongation`` (wy, wx): the task's elongation grid in the window;
    * ``nematic`` (2, wy, wx): the task's (Qxx, Qxy) grid in the window;
    * ``zeta`` (wy, wx): the task's zeta grid (action units) in the window;
    * ``own_zeta`` (1,): the agent's zeta now, in action units;
    * ``direction`` (2,): NematicDirected: (cos 2phi, sin 2phi);
    * ``target_offset`` (2,): DefectPlacement: minimum-image offset from the region centre to
      the target over half the box, in [-1, 1];
    * ``elongation_rate`` (wy, wx): Disturbance: the task's elongation-rate grid in the window;
    * ``position`` (2,): with ``observe_position=True``: the region centre (x, y) over the
      box, in [0, 1].

    ``env.state()`` is the task's flat observation (``state_space``).

    ## Rewards

    ``reward_mode="shared"`` (default): the task reward for every agent; ``"mixed"``:
    ``(1 - local_weight)`` times it plus ``local_weight`` (0.5) times the local one.
    ``"local"``: the task's terms on the agent's region: Nematic ``order`` = pair order over the
    adjacent pairs with a cell in the region (NematicDirected: <cos 2(psi - phi)> over its cells),
    ``gain`` its change, ``activity`` = -|zeta_region| / max(|lo|, |hi|); DefectPlacement
    ``placement`` shared, ``stray`` = -sum |q| of the exact charges in the region away from the
    target, ``activity``; GlobalOrder ``shaping`` and ``order`` shared (the potential is the
    whole tissue's), ``activity``; ``failure`` for everyone. ``info[agent]["task_reward"]`` is
    always the global task reward.

    ## Info (per agent)

    The task's info, with the agent's ``reward_terms``, ``task_reward`` and ``region`` (i, j).

    ## Arguments

    ``parallel_env("vertex_env/Nematic-v1", render_mode=None, config=None, window=2,
    reward_mode="shared", flat=True, max_episode_steps=None, **options)``; ``options`` are the
    task's (``action_mode`` must stay "regions", ``flat`` is this layer's).
    ``reset(seed, options)`` takes the task's per-episode options and ``reward_mode``.

    ## Version history

    * v1: on the -v1 tasks; one gather for the observations, the kernel's per-region sums for
      the local rewards; the defect table of an agent's window is replaced by the charge grid.
    * v0: on the -v0 tasks (removed; in the git history).
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 10,
                "is_parallelizable": True, "name": "vertex_env_v1"}

    def __init__(self, task="vertex_env/Nematic-v1", render_mode=None, config=None, **options):
        marl = dict(MARL_DEFAULTS)
        for key in list(options):
            if key in MARL_RULES:
                marl[key] = MARL_RULES[key](key, options.pop(key))
        self.task_name = registry.task_id(task)
        self.task = registry.task_env(self.task_name, render_mode=render_mode, config=config,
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
        if marl["max_episode_steps"] is None:
            marl["max_episode_steps"] = registry.max_episode_steps(self.task_name)
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "name": registry.env_name(self.task_name)}
        self.marl_config = marl
        self.regions = (ry, rx)
        self.possible_agents = [f"region_{i}_{j}" for i in range(ry) for j in range(rx)]
        self.agents = []
        self._index = {a: k for k, a in enumerate(self.possible_agents)}
        self._bins = (gy // ry, gx // rx)
        self._build()
        self._own = np.zeros(len(self.possible_agents))
        self._prev_local = None
        self._steps = 0

    # ================================================================== spaces and the gather
    def _build(self):
        w = self.marl_config["window"]
        by, bx = self._bins
        wy, wx = by + 2 * w, bx + 2 * w
        task_spaces = self.task.dict_observation_space.spaces
        obs = {}
        for key in GRID_KEYS:
            if key in task_spaces:
                sp = task_spaces[key]
                shape = (2, wy, wx) if key == "nematic" else (wy, wx)
                obs[key] = spaces.Box(float(sp.low.min()), float(sp.high.max()), shape,
                                      np.float32)
        obs["own_zeta"] = spaces.Box(-1.0, 1.0, (1,), np.float32)
        if "direction" in task_spaces:
            obs["direction"] = spaces.Box(-1.0, 1.0, (2,), np.float32)
        if "target" in task_spaces:
            obs["target_offset"] = spaces.Box(-1.0, 1.0, (2,), np.float32)
        if self.marl_config["observe_position"]:
            obs["position"] = spaces.Box(0.0, 1.0, (2,), np.float32)
        self.dict_observation_space = spaces.Dict(obs)
        agent_obs = (spaces.flatten_space(self.dict_observation_space)
                     if self.marl_config["flat"] else self.dict_observation_space)
        agent_act = spaces.Box(-1.0, 1.0, (1,), np.float32)
        self.observation_spaces = {a: agent_obs for a in self.possible_agents}
        self.action_spaces = {a: agent_act for a in self.possible_agents}
        self.state_space = spaces.flatten_space(self.task.dict_observation_space)
        # the gather: source = [task flat obs (D) | own zeta (n) | target offsets (n, 2) |
        # region centres (n, 2)]
        n = len(self.possible_agents)
        task_layout = self.task.flat_layout
        D = self.state_space.shape[0]
        gy, gx = self.task.config["grid"]
        rows, cols = local.window_indices((gy, gx), self.regions, w)
        cells = rows[:, :, None] * gx + cols[:, None, :]  # (n, wy, wx) flat bin index
        parts = []
        for key in self.dict_observation_space.spaces:  # the Dict's (sorted) key order
            if key in GRID_KEYS:
                start = task_layout[key][0].start
                channels = 2 if key == "nematic" else 1
                idx = start + np.arange(channels)[None, :, None, None] * (gy * gx) \
                    + cells[:, None, :, :]
                parts.append(idx.reshape(n, -1))
            elif key == "own_zeta":
                parts.append(D + np.arange(n)[:, None])
            elif key == "direction":
                start = task_layout["direction"][0].start
                parts.append(np.broadcast_to(start + np.arange(2), (n, 2)))
            elif key == "target_offset":
                parts.append(D + n + 2 * np.arange(n)[:, None] + np.arange(2)[None, :])
            elif key == "position":
                parts.append(D + 3 * n + 2 * np.arange(n)[:, None] + np.arange(2)[None, :])
        self._gather = np.ascontiguousarray(np.concatenate(parts, axis=1), np.int64)
        self._source = np.zeros(D + 5 * n, np.float32)
        ry, rx = self.regions
        i, j = np.divmod(np.arange(n), rx)  # row-major: region (i = y, j = x)
        self._source[D + 3 * n:] = np.stack([(j + 0.5) / rx, (i + 0.5) / ry], 1).reshape(-1)
        self._D = D

    def observation_space(self, agent):
        return self.observation_spaces[agent]

    def action_space(self, agent):
        return self.action_spaces[agent]

    @property
    def layout(self) -> dict:
        """Where each Dict entry of an agent's observation sits in the flat one."""
        return flat_layout(self.dict_observation_space)

    @property
    def bins(self) -> tuple:
        """Bins of the task's observation grid per region: (rows, cols)."""
        return self._bins

    @property
    def window(self) -> int:
        return self.marl_config["window"]

    # ================================================================== episode
    def reset(self, seed=None, options=None):
        task_options = {}
        if options:
            if not isinstance(options, dict):
                raise ConfigError(f"reset options must be a dict, got {type(options).__name__}")
            for key, value in options.items():
                if key == "reward_mode":
                    self.marl_config["reward_mode"] = MARL_RULES[key](key, value)
                elif key in ("start_index", *self.task.task_reset_keys):
                    task_options[key] = value
                else:
                    warnings.warn(f"{self.metadata['name']}: reset option {key!r} is not an "
                                  "option of this env; ignored", stacklevel=2)
        _, info = self.task.reset(seed=seed, options=task_options or None)
        self.agents = list(self.possible_agents)
        self._steps = 0
        n = len(self.agents)
        self._own[:] = self.task.zeta_map.normalised(float(self.task.scene.zeta))
        box = np.asarray(self.task.scene.box, float)
        self._centres = local.region_centres(box, self.regions)
        params = self.task.episode_parameters
        offsets = self._source[self._D + n:self._D + 3 * n].reshape(n, 2)
        if "target" in params:
            d = minimum_image(np.asarray(params["target"])[None, :] - self._centres, box)
            offsets[:] = np.clip(d / (box / 2.0), -1.0, 1.0)
        self._prev_local = self._local_order() if self._is_nematic else None
        obs = self._observations()
        zero = {k: 0.0 for k in info["reward_terms"]}
        infos = {a: self._agent_info(info, k, zero, 0.0) for k, a in enumerate(self.agents)}
        return obs, infos

    def step(self, actions):
        if not self.agents:
            raise RuntimeError(f"{self.metadata['name']}: the episode is over (no live agents); "
                               "call reset()")
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise ValueError(f"{self.metadata['name']}: every live agent must act; no action for "
                             f"{missing}")
        try:
            a = np.array([actions[agent] for agent in self.possible_agents],
                         np.float64).reshape(len(self.possible_agents), -1)
        except ValueError:
            a = None
        if a is None or a.shape[1] != 1:
            bad = [ag for ag in self.possible_agents if np.size(actions[ag]) != 1]
            raise ValueError(f"{self.metadata['name']}: the action of every agent must be one "
                             f"number (shape (1,)); not so for {bad}")
        a = a[:, 0]
        _, reward, terminated, _, info = self.task.step(a.reshape(self.regions).astype(np.float32))
        self._steps += 1
        truncated = self._steps >= self.marl_config["max_episode_steps"]
        self._own[:] = np.clip(a, -1.0, 1.0)
        n = len(self.agents)
        if self.marl_config["reward_mode"] == "shared" or info["failure"] is not None:
            rewards = np.full(n, reward)
            terms = None
        else:
            terms = self._local_terms(info)
            rewards = np.zeros(n)
            for v in terms.values():
                rewards += v
            if self.marl_config["reward_mode"] == "mixed":
                lam = self.marl_config["local_weight"]
                rewards = (1.0 - lam) * reward + lam * rewards
                terms = {t: (1.0 - lam) * info["reward_terms"][t] + lam * v
                         for t, v in terms.items()}
        obs = self._observations()
        names = list(info["reward_terms"])
        infos = {}
        for k, agent in enumerate(self.agents):
            own = info["reward_terms"] if terms is None else \
                {t: float(terms[t][k]) for t in names}
            infos[agent] = self._agent_info(info, k, own, reward)
        rew = dict(zip(self.agents, rewards.tolist()))
        term = {agent: bool(terminated) for agent in self.agents}
        trunc = {agent: bool(truncated) for agent in self.agents}
        if terminated or truncated:
            self.agents = []
        return obs, rew, term, trunc, infos

    def _agent_info(self, info, k, terms, task_reward):
        return local.agent_info(info, k, terms, task_reward, self.regions)

    # ================================================================== observations
    def observations_array(self) -> np.ndarray:
        """Every agent's flat observation, ``(n_agents, d)`` (one gather)."""
        src = self._source
        n = len(self.possible_agents)
        src[:self._D] = self.task.observation_buffer()
        src[self._D:self._D + n] = self._own
        return np.take(src, self._gather)

    def _observations(self) -> dict:
        rows = self.observations_array()
        if self.marl_config["flat"]:
            return dict(zip(self.agents, rows))
        lay = self.layout
        return {agent: {key: rows[k, where].reshape(shape) for key, (where, shape) in lay.items()}
                for k, agent in enumerate(self.agents)}

    def state(self) -> np.ndarray:
        """The task env's observation of the whole tissue, flattened (a global state)."""
        return self.task.observation_buffer().copy()

    # ================================================================== local rewards
    @property
    def _is_nematic(self) -> bool:
        return isinstance(self.task, NematicEnv)

    def _local_order(self) -> np.ndarray:
        orders = self.task.region_orders()
        return orders["pair"] if self.task.config["direction"] is None else orders["direction"]

    def _local_terms(self, info) -> dict:
        w = self.task.config["reward_weights"]
        zmap = self.task.zeta_map
        activity = w["activity"] * (-np.abs(zmap.zeta(self._own)) / max(abs(zmap.lo),
                                                                       abs(zmap.hi))) + 0.0
        n = len(self.possible_agents)
        failure = np.zeros(n)
        if self._is_nematic:
            order = self._local_order()
            gain = order - self._prev_local
            self._prev_local = order
            return {"order": w["order"] * order + 0.0, "gain": w["gain"] * gain + 0.0,
                    "activity": activity, "failure": failure}
        if isinstance(self.task, DefectPlacementEnv):
            stray = -w["stray"] * self.task.region_orders()["charge_away"] + 0.0
            return {"placement": np.full(n, info["reward_terms"]["placement"]), "stray": stray,
                    "activity": activity, "failure": failure}
        if isinstance(self.task, GlobalOrderEnv):  # a global potential: shared, own activity
            terms = info["reward_terms"]
            return {"shaping": np.full(n, terms["shaping"]), "order": np.full(n, terms["order"]),
                    "activity": activity, "failure": failure}
        raise ConfigError(f"reward_mode='local' is not defined for {self.task_name}")

    # ================================================================== rendering
    def render(self):
        return self.task.render()

    def close(self):
        self.task.close()
