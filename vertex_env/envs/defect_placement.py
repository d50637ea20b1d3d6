"""``DefectPlacementEnv``: ``vertex_env/DefectPlacement-v1``."""
from __future__ import annotations

import numpy as np
from gymnasium import spaces

from . import measure as M
from .base import VertexEnv, base_defaults
from .config import check_choice, check_float, check_pair


def _target(name, v):
    if v == "random":
        return v
    return check_pair(name, v, lambda n, x: check_float(n, x, 0.0, 1.0))


class DefectPlacementEnv(VertexEnv):
    """Place a +1 defect of the cell-director field at a target (``vertex_env/DefectPlacement-v1``).

    As ``NematicEnv`` (tissue, actions, grids, start states, episode end, arguments), with:

    ## Task

    A target drawn uniformly in the box at each reset (``target="random"``, from the env's RNG)
    or ``target=(fx, fy)`` (box fractions; also a reset option); a +1 defect of the paper's
    finder (vortex or aster, or ``target_kind``) should sit there. 24 x 24 cells by default.

    ## Observation space

    The ``NematicEnv`` grids (with ``charge``) plus ``target`` (2,) in [0, 1] (x / Lx, y / Ly)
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
    * ``activity`` (0), ``failure`` as in ``NematicEnv``.

    ## Info

    The ``NematicEnv`` keys plus ``target`` (x, y), ``target_distance`` (inf if there is no
    +1 defect), ``is_success`` (``d <= success_radius`` = 2), ``defect_count`` (defects found),
    ``charge_at_target`` (net exact charge within ``success_radius`` of the target).

    ## Version history

    * v1: as ``NematicEnv`` v1; the finder on a window around the target; the stray term
      from the exact charges.
    * v0: initial version (removed; in the git history).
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
    needs_defects = True
    task_code = M.TASK_PLACEMENT

    @classmethod
    def default_config(cls) -> dict:
        cfg = base_defaults()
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
               lay["defects"][0].start, lay["defect_mask"][0].start, lay["defect_mask"][1][0],
               engine.obs, engine.terms,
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
