"""``DisturbanceEnvV1`` (``vertex_env/Disturbance-v1``): keep an ordered tissue intact when a
hidden patch of its cells turns extensile, at the least activity.

A control task that needs feedback by construction: where and when the patch appears is drawn
at reset and never observed, so a schedule fixed at reset cannot aim at it; the tissue's own
response (the patch's cells stretch, about +0.03-0.08 in elongation per control step) is what
a controller can see.
"""
from __future__ import annotations

import numpy as np
from gymnasium import spaces

from .config import ConfigError, check_bool, check_float, check_int, check_pair
from .v1 import NematicEnvV1


def _onset(name, v):
    lo, hi = check_pair(name, v, lambda n, x: check_int(n, x, 0, 10**6))
    if not lo < hi:
        raise ConfigError(f"{name} must be (first, last + 1) with first < last + 1, got {v!r}")
    return (lo, hi)


def patch_cells(sim, geom, centre, radius) -> np.ndarray:
    """The cells whose centre (``geom``, the last measurement) lies within ``radius`` of
    ``centre`` (minimum image)."""
    box = np.asarray(sim.tissue.box, float)
    d = np.asarray(geom.centre)[:len(sim.tissue.zeta)] - centre
    d -= box * np.round(d / box)
    return np.flatnonzero(np.hypot(d[:, 0], d[:, 1]) < radius)


class DisturbanceEnvV1(NematicEnvV1):
    """Reject a hidden disturbance (``vertex_env/Disturbance-v1``).

    As ``NematicEnvV1`` (16 x 16 warmed-up paper tissue, 4 x 4 regions of zeta in
    [-0.36, 0], the grids of directors, elongation, commanded zeta and charge), with:

    ## Disturbance

    At a control step drawn uniformly in ``onset`` = [5, 25) the cells whose centre lies within
    ``patch_radius`` = 3 of a point drawn uniformly in the box (about 27 of the 256 cells) take
    ``patch_offset`` = +0.3 on top of the zeta the action gives them, for the rest of the
    episode (the patch is material: the same cells however they move). With the commanded
    zeta = 0 such a patch is extensile (+0.3); its cells stretch and within 3-6 control steps a
    cell boundary folds over itself, which the model's T1 rule cannot undo: the episode ends
    (``failure``). Commanding zeta = -0.36 over the patch leaves it contractile (-0.06) and
    intact. Nothing of the disturbance is observed: the ``zeta`` grid shows the commanded
    zeta; only the tissue's response (its elongation and directors) shows where it is.

    ## Rewards

    ``order`` (weight 1): the nematic order S after the step; ``activity`` (weight 0.5):
    ``-<|zeta_c|> / 0.36`` of the commanded zeta; ``gain`` (0); ``failure`` (-1 on the step
    the tissue folds; the episode then ends, forfeiting the order still to come). Spending
    zeta = -0.36 everywhere costs 0.5 per step against S ~ 0.62, so a controller gains by
    guarding only where the patch is.

    ## Options

    ``patch_offset`` (0.3), ``patch_radius`` (3.0), ``onset`` ((5, 25): first step, last + 1),
    ``disturbance`` (True; False: the same task without the patch), ``patch_speed`` (0: the
    patch is material; v > 0: its centre drifts at v length units per control step in a
    direction drawn at reset, wrapping around the box, and the patch is whichever cells lie
    within ``patch_radius`` of it at each step; with v = 0.5 the task fails the test of a task,
    docs/control.md, so no id is registered for it), ``observe_rate`` (True: the
    observation has ``elongation_rate`` (gy, gx), the change of the ``elongation`` grid over the
    last control step, 0 at reset: the patch shows as a local rise). The scene uses
    ``crossings="collapse"`` (every -v1 scene may; without the patch the folds it collapses
    are rare). ``info``: ``disturbance_on``, ``onset_step``, ``patch_centre``, ``patch_cells``.
    """

    env_name = "vertex_env/Disturbance-v1"
    task_rules = {
        **NematicEnvV1.task_rules,
        "patch_offset": lambda n, v: check_float(n, v, -2.0, 2.0),
        "patch_radius": lambda n, v: check_float(n, v, 0.0, 1e3, lo_open=True),
        "onset": _onset,
        "disturbance": check_bool,
        "patch_speed": lambda n, v: check_float(n, v, 0.0, 10.0),
        "observe_rate": check_bool,
    }
    task_reset_keys = ()

    @classmethod
    def default_config(cls) -> dict:
        cfg = NematicEnvV1.default_config()
        cfg["scene"] = {**cfg["scene"], "crossings": "collapse"}
        cfg["reward_weights"] = {"order": 1.0, "gain": 0.0, "activity": 0.5}
        cfg.update(patch_offset=0.3, patch_radius=3.0, onset=(5, 25), disturbance=True,
                   patch_speed=0.0, observe_rate=True)
        return cfg

    @classmethod
    def task_spaces(cls, cfg) -> dict:
        if not cfg["observe_rate"]:
            return {}
        return {"elongation_rate": spaces.Box(-1.0, 1.0, tuple(cfg["grid"]), np.float32)}

    @classmethod
    def task_measure(cls, engine, replicas, stepped):
        super().task_measure(engine, replicas, stepped)
        if not engine.cfg["observe_rate"]:
            return
        now = engine.obs[replicas, engine.layout["elongation"][0]]
        if getattr(engine, "prev_elongation", None) is None:
            engine.prev_elongation = np.zeros((engine.num, now.shape[-1]), np.float32)
        rate = np.clip(now - engine.prev_elongation[replicas], -1.0, 1.0) if stepped else 0.0
        engine.obs[replicas, engine.layout["elongation_rate"][0]] = rate
        engine.prev_elongation[replicas] = now

    @classmethod
    def task_check_config(cls, cfg, scene):
        if cfg["direction"] is not None:
            raise ConfigError("direction: Disturbance-v1 pays the order S without a direction")

    @classmethod
    def task_draw(cls, rng, cfg, scene, options) -> dict:
        params = super().task_draw(rng, cfg, scene, options)
        lo, hi = cfg["onset"]
        params.update(onset=int(rng.integers(lo, hi)),
                      centre=rng.uniform(0.0, 1.0, 2) * np.asarray(scene.box, float),
                      cells=None, saved=None, now=None)
        if cfg["patch_speed"] > 0:  # drawn only then: the material task's draws stay as they were
            angle = rng.uniform(0.0, 2.0 * np.pi)
            params["heading"] = np.array([np.cos(angle), np.sin(angle)])
        return params

    @classmethod
    def task_before_advance(cls, engine):
        cfg = engine.cfg
        if not cfg["disturbance"]:
            return
        for i, p in enumerate(engine.params):
            if p is None or engine.step_count[i] < p["onset"]:
                continue
            sim = engine.sims[i]
            zeta = sim.tissue.zeta
            speed = cfg["patch_speed"]
            if p["cells"] is None or speed > 0:  # the cells near the patch's centre now
                box = np.asarray(sim.tissue.box, float)
                travelled = speed * (engine.step_count[i] - p["onset"])
                p["now"] = (p["centre"] + travelled * p["heading"]) % box if speed > 0 \
                    else p["centre"]
                p["cells"] = patch_cells(sim, engine.geoms[i], p["now"], cfg["patch_radius"])
            p["saved"] = zeta[p["cells"]].copy()
            zeta[p["cells"]] += cfg["patch_offset"]

    @classmethod
    def task_after_advance(cls, engine):
        for i, p in enumerate(engine.params):
            if p is not None and p.get("saved") is not None:
                engine.sims[i].tissue.zeta[p["cells"]] = p["saved"]  # the commanded zeta
                p["saved"] = None

    @classmethod
    def task_info_columns(cls, engine) -> dict:
        ps = engine.params
        return {"disturbance_on": np.array([p["cells"] is not None for p in ps]),
                "onset_step": np.array([p["onset"] for p in ps], np.int64),
                "patch_centre": np.array([p["centre"] if p["now"] is None else p["now"]
                                          for p in ps], float),
                "patch_cells": np.array([0 if p["cells"] is None else len(p["cells"])
                                         for p in ps], np.int64)}

    @classmethod
    def task_info(cls, engine, i, out) -> dict:
        p = engine.params[i]
        return {"disturbance_on": p["cells"] is not None, "onset_step": p["onset"],
                "patch_centre": (p["centre"] if p["now"] is None else p["now"]).copy(),
                "patch_cells": 0 if p["cells"] is None else len(p["cells"])}

    def render_target(self):
        """The patch's centre (where it is now) once it is on (the frames show it; the observation does not)."""
        p = self.engine.params[0]
        return None if p is None or p["cells"] is None else p["now"]
