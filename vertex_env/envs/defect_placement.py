"""``DefectPlacementEnv`` (``vertex_env/DefectPlacement-v0``): make a +1 defect of the director
field sit at a target position, with as few other defects as possible."""
from __future__ import annotations

import math

import numpy as np
from gymnasium import spaces

from .base import KIND_CODES, VertexEnv, common_defaults
from .config import ConfigError, check_choice, check_float, check_pair


def _target(name, v):
    if v == "random":
        return v
    return check_pair(name, v, lambda n, x: check_float(n, x, 0.0, 1.0))


class DefectPlacementEnv(VertexEnv):
    """Place a +1 topological defect of the cell-director field at a target position.

    Same tissue, actions, observation grids, episode mechanics, failure handling, rendering and
    arguments as ``NematicEnv`` (see its docstring); what differs is listed here.

    ## Task

    A target point is drawn uniformly in the periodic box at each reset (``target="random"``,
    from the env's RNG) or fixed by ``target=(fx, fy)``, fractions of the box in [0, 1]. The
    agent must make a +1 defect (the paper's finder, ``vertex_env.observables.defects``; vortex
    or aster, or only one kind with ``target_kind``) sit at the target and keep the rest of the
    tissue free of defects. On a torus the total charge is zero, so some compensating negative
    charge always remains somewhere: the stray term cannot reach 0 when a +1 exists.

    ## Observation space

    The ``NematicEnv`` Dict (``nematic``, ``elongation``, ``zeta``, ``time``, ``defects``,
    ``defect_mask``; ``observe_defects`` is always True here) plus

    | key      | shape | range  | meaning                                   |
    |----------|-------|--------|-------------------------------------------|
    | `target` | (2,)  | [0, 1] | target position (x / Lx, y / Ly)          |

    The rows of ``defects`` are sorted by distance to the target (nearest first), so with
    ``max_defects`` rows the defects nearest the target are always listed.

    ## Rewards

    ``reward = sum(info["reward_terms"].values())`` (weights from ``reward_weights``):

    * ``placement`` (weight 1): ``exp(-d^2 / (2 target_sigma^2))``, ``d`` the minimum-image
      distance from the target to the nearest +1 defect (of ``target_kind``); 0 if there is none.
      ``target_sigma`` = 2.0 (about two cell diameters).
    * ``stray`` (weight 0.02): ``-sum |charge|`` over every other defect.
    * ``activity`` (weight 0): ``-<|zeta_c|> / max(|lo|, |hi|)``.
    * ``failure``: ``-failure_penalty`` on a failed step (replaces the other terms).

    ## Tissue

    24 x 24 cells by default (p0 = 3.2, zeta = -0.18): on a 16 x 16 box a few +1 defects are
    almost always within reach of any point, so uniform zeta alone "succeeds" 44% of the time;
    at 24 x 24 a chance hit is rarer and control shows.

    ## Uncontrolled baselines (24 x 24, 100 steps, random targets, mean of 8 seeds)

    | constant action (zeta)  | return        | fraction of steps with is_success |
    |-------------------------|---------------|-----------------------------------|
    | 0 (-0.18)               | -13.1 +- 10.5 | 0.24                              |
    | -1 (-0.36)              | -21.2 +- 7.6  | 0.08                              |
    | +1 (0, passive)         | -20.3 +- 9.5  | 0.17                              |

    The stray term dominates these returns (about 20-30 units of stray charge at 24 x 24). The
    hand-written disk pattern of ``examples/scripted_defect.py`` (target at the centre, seed 1)
    returns +25 with a +1 defect within 2 of the target in 55% of its steps.

    ## Episode end

    Truncation after ``episode_steps`` = 100 control steps (100 time units: a +1 defect needs
    tens of time units to form); termination only on a numerical failure. No early success
    termination; ``info["is_success"]`` is True while ``d <= success_radius`` (2.0).

    ## Info

    The ``NematicEnv`` keys plus ``target`` (x, y in box units), ``target_distance``
    (``d``, inf if no +1 defect), ``is_success``.

    ## Arguments

    The ``NematicEnv`` options (without ``direction``; defaults here: 24 x 24 cells,
    ``episode_steps`` = 100) and
    ``target`` ("random" | (fx, fy)), ``target_kind`` ("any" | "vortex" | "aster"),
    ``target_sigma`` (2.0), ``success_radius`` (2.0); ``reward_weights`` over ``placement``,
    ``stray``, ``activity``.

    ## Version history

    * v0: initial version.
    """

    env_name = "vertex_env/DefectPlacement-v0"
    task_rules = {
        "target": _target,
        "target_kind": lambda n, v: check_choice(n, v, ("any", "vortex", "aster")),
        "target_sigma": lambda n, v: check_float(n, v, 0.0, 1e3, lo_open=True),
        "success_radius": lambda n, v: check_float(n, v, 0.0, 1e3, lo_open=True),
    }

    @classmethod
    def default_config(cls) -> dict:
        cfg = common_defaults()
        cfg["scene"] = {**cfg["scene"], "nx": 24, "ny": 24}
        cfg["episode_steps"] = 100
        cfg["target"] = "random"
        cfg["target_kind"] = "any"
        cfg["target_sigma"] = 2.0
        cfg["success_radius"] = 2.0
        cfg["reward_weights"] = {"placement": 1.0, "stray": 0.02, "activity": 0.0}
        return cfg

    def _check_task_config(self, cfg, scene):
        if not cfg["observe_defects"]:
            raise ConfigError("observe_defects: DefectPlacement-v0 always observes the defects "
                              "(its reward needs the finder); it cannot be False")

    def _task_spaces(self, cfg) -> dict:
        return {"target": spaces.Box(0.0, 1.0, (2,), np.float32)}

    def _task_reset(self, cfg):
        if cfg["target"] == "random":
            self.target_fraction = self.np_random.uniform(0.0, 1.0, 2)
        else:
            self.target_fraction = np.array(cfg["target"], float)
        self.target = self.target_fraction * self._scene.box

    def _task_needs_defects(self) -> bool:
        return True

    def _distances(self, found, box):
        d = np.stack([found["x"], found["y"]], axis=1) - self.target
        d -= box * np.round(d / box)
        return np.hypot(d[:, 0], d[:, 1])

    def _task_measure(self, m):
        found, box = m["defects"], m["box"]
        dist = self._distances(found, box)
        ok = found["charge"] == 1.0
        kind = self.config["target_kind"]
        if kind != "any":
            ok &= found["kind"] == KIND_CODES[kind]
        stray = np.abs(found["charge"])
        if ok.any():
            best = int(np.flatnonzero(ok)[np.argmin(dist[ok])])
            m["target_distance"] = float(dist[best])
            stray[best] = 0.0
        else:
            m["target_distance"] = math.inf
        m["stray_charge"] = float(stray.sum())
        m["distance_to_target"] = dist

    def _order_defects(self, found, m):
        return found[np.lexsort((-found["charge"], m["distance_to_target"]))]

    def _task_observe(self, m):
        self._obs["target"][:] = self.target_fraction

    def _reward_terms(self, m, prev, zeta) -> dict:
        w = self.config["reward_weights"]
        sigma = self.config["target_sigma"]
        d = m["target_distance"]
        placement = 0.0 if not math.isfinite(d) else math.exp(-d * d / (2.0 * sigma * sigma))
        return {"placement": w["placement"] * placement + 0.0,
                "stray": -w["stray"] * m["stray_charge"] + 0.0,
                "activity": w["activity"] * self._activity_cost(zeta) + 0.0}

    def _task_info(self, m) -> dict:
        return {"target": self.target.copy(), "target_distance": m["target_distance"],
                "is_success": bool(m["target_distance"] <= self.config["success_radius"])}

    def _render_target(self):
        return self.target

    def _render_text(self):
        text = super()._render_text()
        if getattr(self, "_prev", None):
            text += f"  d={self._prev['target_distance']:.2f}"
        return text
