"""``DisturbanceEnv`` (``vertex_env/Disturbance-v1``): keep an ordered tissue intact when a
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
from .nematic import NematicEnv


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


class DisturbanceEnv(NematicEnv):
    """Reject a hidden disturbance (``vertex_env/Disturbance-v1``).

    As ``NematicEnv`` (16 x 16 warmed-up paper tissue, 4 x 4 regions of zeta in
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
    docs/control.md, so no id is registered for it), ``patches`` (1: how many patches, each with
    its own onset and centre drawn independently; ``TwoDisturbancesEnv``), ``observe_rate``
    (True: the observation has ``elongation_rate`` (gy, gx), the change of the ``elongation``
    grid over the last control step, 0 at reset: the patch shows as a local rise). The scene uses
    ``crossings="collapse"`` (every scene may; without the patch the folds it collapses
    are rare). ``info`` (of the first patch to appear): ``disturbance_on``, ``onset_step``,
    ``patch_centre``, ``patch_cells``; ``patches_on`` (how many are on).
    """

    env_name = "vertex_env/Disturbance-v1"
    task_rules = {
        **NematicEnv.task_rules,
        "patch_offset": lambda n, v: check_float(n, v, -2.0, 2.0),
        "patch_radius": lambda n, v: check_float(n, v, 0.0, 1e3, lo_open=True),
        "onset": _onset,
        "disturbance": check_bool,
        "patch_speed": lambda n, v: check_float(n, v, 0.0, 10.0),
        "observe_rate": check_bool,
        "patches": lambda n, v: check_int(n, v, 1, 16),
    }
    task_reset_keys = ()

    @classmethod
    def default_config(cls) -> dict:
        cfg = NematicEnv.default_config()
        cfg["scene"] = {**cfg["scene"], "crossings": "collapse"}
        cfg["reward_weights"] = {"order": 1.0, "gain": 0.0, "activity": 0.5}
        cfg.update(patch_offset=0.3, patch_radius=3.0, onset=(5, 25), disturbance=True,
                   patch_speed=0.0, observe_rate=True, patches=1)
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
        box = np.asarray(scene.box, float)
        patches = []
        for _ in range(cfg["patches"]):  # the first patch's draws come first, as with one patch
            patch = dict(onset=int(rng.integers(lo, hi)), centre=rng.uniform(0.0, 1.0, 2) * box,
                         cells=None, now=None)
            if cfg["patch_speed"] > 0:  # drawn only then: the material task's draws stay
                angle = rng.uniform(0.0, 2.0 * np.pi)
                patch["heading"] = np.array([np.cos(angle), np.sin(angle)])
            patches.append(patch)
        params.update(patches=patches, saved=None)
        return params

    @classmethod
    def task_before_advance(cls, engine):
        cfg = engine.cfg
        if not cfg["disturbance"]:
            return
        speed = cfg["patch_speed"]
        for i, p in enumerate(engine.params):
            if p is None:
                continue
            sim = engine.sims[i]
            zeta = sim.tissue.zeta
            for patch in p["patches"]:
                if engine.step_count[i] < patch["onset"]:
                    continue
                if patch["cells"] is None or speed > 0:  # the cells near its centre now
                    box = np.asarray(sim.tissue.box, float)
                    travelled = speed * (engine.step_count[i] - patch["onset"])
                    patch["now"] = (patch["centre"] + travelled * patch["heading"]) % box \
                        if speed > 0 else patch["centre"]
                    patch["cells"] = patch_cells(sim, engine.geoms[i], patch["now"],
                                                 cfg["patch_radius"])
                if p["saved"] is None:
                    p["saved"] = zeta.copy()
                zeta[patch["cells"]] += cfg["patch_offset"]  # overlapping patches add up

    @classmethod
    def task_after_advance(cls, engine):
        for i, p in enumerate(engine.params):
            if p is not None and p.get("saved") is not None:
                engine.sims[i].tissue.zeta[:] = p["saved"]  # the commanded zeta
                p["saved"] = None

    @staticmethod
    def _patch_info(p) -> dict:
        """The info of one episode: the first patch to appear (with several, ``patches_on``
        counts those on)."""
        first = min(p["patches"], key=lambda q: q["onset"])
        return {"disturbance_on": first["cells"] is not None, "onset_step": first["onset"],
                "patch_centre": (first["centre"] if first["now"] is None else first["now"]).copy(),
                "patch_cells": 0 if first["cells"] is None else len(first["cells"]),
                "patches_on": sum(q["cells"] is not None for q in p["patches"])}

    @classmethod
    def task_info_columns(cls, engine) -> dict:
        rows = [cls._patch_info(p) for p in engine.params]
        return {"disturbance_on": np.array([r["disturbance_on"] for r in rows]),
                "onset_step": np.array([r["onset_step"] for r in rows], np.int64),
                "patch_centre": np.array([r["patch_centre"] for r in rows], float),
                "patch_cells": np.array([r["patch_cells"] for r in rows], np.int64),
                "patches_on": np.array([r["patches_on"] for r in rows], np.int64)}

    @classmethod
    def task_info(cls, engine, i, out) -> dict:
        return cls._patch_info(engine.params[i])

    def render_target(self):
        """The centre (where it is now) of the first patch on, once one is on (the frames show
        it; the observation does not)."""
        p = self.engine.params[0]
        on = [] if p is None else [q for q in p["patches"] if q["cells"] is not None]
        return None if not on else min(on, key=lambda q: q["onset"])["now"]


class TwoDisturbancesEnv(DisturbanceEnv):
    """Reject two hidden disturbances (``vertex_env/TwoDisturbances-v1``).

    ``DisturbanceEnv`` with ``patches`` = 2: two patches, each appearing at its own step drawn
    uniformly in ``onset`` = [5, 35) and around its own point drawn in the box (they may overlap,
    and then add up). A schedule fixed at reset can bet on neither when nor where; a controller
    that guards where the tissue stretches has to find each patch in turn while the first one is
    already guarded.
    """

    env_name = "vertex_env/TwoDisturbances-v1"

    @classmethod
    def default_config(cls) -> dict:
        return {**DisturbanceEnv.default_config(), "patches": 2, "onset": (5, 35)}
