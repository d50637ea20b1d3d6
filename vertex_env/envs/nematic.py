"""``NematicEnv``: ``vertex_env/Nematic-v1`` and ``vertex_env/NematicDirected-v1`` (its class
docstring documents every task env)."""
from __future__ import annotations

import math

import numpy as np
from gymnasium import spaces

from . import measure as M
from .base import MAX_CHARGE, VertexEnv, base_defaults
from .config import ConfigError, check_float


def _direction(name, v):
    if v is None or v == "random":
        return v
    return check_float(name, v, -1e6, 1e6)


class NematicEnv(VertexEnv):
    """Drive a vertex-model epithelium to nematic order by modulating the activity zeta locally
    (``vertex_env/Nematic-v1``; ``vertex_env/NematicDirected-v1`` with a direction drawn at
    each reset).

    The tissue is the shape-tension vertex model of Rozman, Sknepnek and Yeomans (PRL 2023): cells
    on a periodic box, each with a director (the long axis of its shape); junction tensions relax
    towards ``-(zeta_c cos 2theta_c + zeta_c' cos 2theta_c')/2``, so a negative activity zeta pulls
    on junctions aligned with the directors. The agent sets zeta region by region (or cell by
    cell) every control step and is paid the order of the cell directors. No knowledge of vertex
    models is needed: the observation is a coarse-grained nematic field on a grid.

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

    * ``charge`` (gy, gx), in [-2, 2]: sum of the exact charges of the three-cell loops of the
      vertices in the bin (``observables.fine_charges``: +-1/2 per vertex, +-1 at a four-fold
      vertex; they sum to 0 over the box); ``observe_charge=False`` drops it;
    * ``elongation`` (gy, gx), in [0, 1]: bin mean of the elongation
      kappa = (g1 - g2) / (g1 + g2);
    * ``nematic`` (2, gy, gx), in [-1, 1]: bin mean of (cos 2psi, sin 2psi) of the cell
      directors (Qxx, Qxy);
    * ``zeta`` (gy, gx), in [-1, 1]: bin mean of the cells' zeta, in action units;
    * ``direction`` (2,), in [-1, 1]: (cos 2phi, sin 2phi) of the requested direction
      (NematicDirected);
    * ``defects`` (max_defects, 4), ``defect_mask`` (max_defects,): the paper's finder
      (``observables.defect_table``; only with ``observe_defects=True``, which runs the finder
      every step and costs about four control steps of simulation at 16 x 16).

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
    of CPU on an idle machine, on both cores) and cached on disk. A reset draws one from the
    env's RNG (``reset(seed=s)`` reproduces the episode) or takes ``start_index``. Use another
    ``bank_seed`` for evaluation to start from states never seen in training.
    ``start="lattice"``: a fresh perturbed lattice at every reset instead (warmed up for
    ``warmup`` at every reset).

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

    The options ``episode_steps`` and ``fixed_tissue`` of the removed -v0 envs raise
    ``ConfigError`` naming their replacement.

    ## Version history

    * v1: Euler dt = 0.05, warmed-up start states, registered horizon, no time in the
      observation, the charge grid, one compiled measurement pass, native vector env.
    * v0: initial version (removed; in the git history).
    """

    env_name = "vertex_env/Nematic-v1"
    task_rules = {"direction": _direction}
    task_reset_keys = ("direction",)

    @classmethod
    def default_config(cls) -> dict:
        cfg = base_defaults()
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
