"""``NematicEnv`` (``vertex_env/Nematic-v0``, ``vertex_env/NematicDirected-v0``): raise the
nematic order of the tissue quickly, globally or along a requested direction."""
from __future__ import annotations

import math

import numpy as np
from gymnasium import spaces

from .base import VertexEnv, common_defaults
from .config import ConfigError, check_float


def _direction(name, v):
    if v is None or v == "random":
        return v
    return check_float(name, v, -1e6, 1e6)


class NematicEnv(VertexEnv):
    """Drive a vertex-model epithelium to nematic order by modulating the activity zeta locally.

    The tissue is the shape-tension vertex model of Rozman, Sknepnek and Yeomans (PRL 2023): cells
    on a periodic box, each with a director (the long axis of its shape); junction tensions relax
    towards ``-(zeta_c cos 2theta_c + zeta_c' cos 2theta_c')/2``, so a negative activity zeta pulls
    on junctions aligned with the directors. The agent sets zeta region by region (or cell by
    cell) every control step; the reward is the order of the directors. No knowledge of vertex
    models is needed: the observation is a coarse-grained nematic field on a grid.

    ## Action space

    ``Box(-1, 1, shape, float32)``, mapped linearly to ``zeta_range = (lo, hi)``
    (default ``(-0.36, 0.0)``): ``zeta = lo + (a + 1) / 2 * (hi - lo)``, so ``a = 0`` is
    ``zeta = -0.18``, the paper's value and the scene's default; ``-1`` is the most active end.
    Values outside [-1, 1] are clipped; NaN or inf, a non-float dtype or a wrong shape raise
    ``ValueError``.

    * ``action_mode="regions"`` (default): shape ``regions = (rows, cols)`` = (4, 4). Row ``i``
      covers ``y`` in ``[i, i+1) * Ly / rows``, column ``j`` covers ``x`` in
      ``[j, j+1) * Lx / cols`` (row 0 at the bottom). Each cell takes the value of the region of
      its wrapped centre. ``region_update="step"`` (default) re-assigns cells to regions at every
      step, so the pattern is fixed in space and cells carry the zeta of where they are;
      ``"reset"`` assigns them once at reset, so the pattern moves with the cells.
    * ``action_mode="cells"``: shape ``(nx * ny,)``, one value per cell index (cell indices are
      stable: topology changes never renumber cells).

    ## Observation space

    A ``Dict`` (keys in alphabetical order, as ``gymnasium.spaces.Dict`` sorts them) or, with
    ``flat=True``, its ``gymnasium.spaces.flatten``: one float32 vector whose slices are listed by
    ``env.unwrapped.flat_layout`` (``{key: (slice, shape)}``). Every entry is float32; grids have shape
    ``grid = (gy, gx)`` = (8, 8), index ``[row = y bin, column = x bin]``, row 0 at the bottom,
    bins of the box (cells assigned by their wrapped centre; an empty bin reads 0).

    | key           | shape            | range     | meaning                                              |
    |---------------|------------------|-----------|------------------------------------------------------|
    | `nematic`     | (2, gy, gx)      | [-1, 1]   | bin mean of (cos 2psi, sin 2psi) of the cell directors = the Q-tensor components (Qxx, Qxy) normalised so a fully aligned bin has norm 1; director-less cells count 0 |
    | `elongation`  | (gy, gx)         | [0, 1]    | bin mean of the elongation kappa = (g1 - g2)/(g1 + g2) |
    | `zeta`        | (gy, gx)         | [-1, 1]   | bin mean of the cells' current zeta, in action units  |
    | `time`        | (1,)             | [0, 1]    | step / episode_steps                                 |
    | `defects`     | (max_defects, 4) | see right | one row per defect: charge (clipped to [-2, 2]), x / Lx, y / Ly in [0, 1), alignment in [-1, 1] (-1 vortex-like, +1 aster-like); rows sorted by charge (highest first), then y, then x; padding rows are 0 |
    | `defect_mask` | (max_defects,)   | {0, 1}    | 1 for rows holding a defect                          |
    | `direction`   | (2,)             | [-1, 1]   | (cos 2phi, sin 2phi) of the requested direction (only when ``direction`` is not None) |

    ``defects`` / ``defect_mask`` are present only with ``observe_defects=True`` (default); with
    ``False`` the defect finder (the most expensive observable) never runs. Defects are the
    paper's finder (``vertex_env.observables.defects``); at most ``max_defects`` = 16 are listed.

    ## Rewards

    ``reward = sum(info["reward_terms"].values())``; each term is already multiplied by its
    weight in ``reward_weights``:

    * ``order``  (weight 1): the order after the step: ``S`` = <cos 2 beta> over adjacent cell
      pairs (``vertex_env.observables.nematic_order``), or with a ``direction`` phi,
      ``S_phi`` = <cos 2 (psi_c - phi)> over the cells with a director. Paid every step, so
      reaching order sooner earns more.
    * ``gain``   (weight 0): ``S_t - S_{t-1}`` (sums to ``S_T - S_0`` over an episode).
    * ``activity`` (weight 0): ``-<|zeta_c|> / max(|lo|, |hi|)``, a cost of activity in [-1, 0].
    * ``failure``: ``-failure_penalty`` (default 1) on the step where the simulation failed
      (replaces the other terms).

    A NaN order (no pair of cells with directors) counts as 0. ``S`` measures director angles
    only, not how elongated the cells are: a passive tissue (zeta = 0) at p0 = 3.2 relaxes towards
    nearly regular hexagons whose small residual anisotropies align, and reaches S ~ 0.4 within
    50 time units with kappa ~ 0. The ``elongation`` grid shows the difference.

    ## Uncontrolled baselines (16 x 16, 50 steps, mean of 8 seeds)

    | constant action (zeta)  | return | S at t = 0, 25, 50   |
    |-------------------------|--------|----------------------|
    | 0 (-0.18, the paper's)  | 13.0   | -0.14, 0.27, 0.40    |
    | -1 (-0.36)              | 16.1   | -0.14, 0.35, 0.42    |
    | +1 (0, passive)         | 7.2    | -0.14, 0.16, 0.39    |

    NematicDirected-v0: returns between -3 and +0.3 (S_phi ~ 0: uniform activity picks no
    direction). ``examples/constant_zeta_baseline.py`` reproduces these.

    ## Episode end

    * Truncation after ``episode_steps`` = 50 control steps of ``control_interval`` = 1.0 time
      units each (100 integrator steps of dt = 0.01): 50 time units, about 0.3 s at 16 x 16.
    * Termination only on a numerical failure (``NumericalInstabilityError`` in the core): the
      observation is that of the last good state (never NaN), ``info["failure"]`` holds the
      reason, ``info["failure_message"]`` the full message; ``env.unwrapped.save_failure(path)``
      writes the state, or set ``failure_dir`` to save it automatically
      (``info["failure_checkpoint"]``).

    ## Info

    ``S``, ``S_direction`` (with a direction), ``reward_terms``, ``defect_count`` and
    ``plus_one_count`` (-1 when the finder does not run), ``t1_count`` (T1 transitions since the
    episode start), ``t1_step`` (during the last step), ``t``, ``step``, ``scene_seed``,
    ``failure`` (None or a reason).

    ## Starting state

    The paper's perturbed hexagonal lattice, seeded from the env's RNG at every reset (so
    ``reset(seed=s)`` reproduces an episode exactly), or from ``scene.seed`` with
    ``fixed_tissue=True``; zeta = ``scene.zeta`` everywhere until the first action; optionally
    ``warmup`` time units run at that zeta before the first observation.

    ## Arguments

    ``gymnasium.make("vertex_env/Nematic-v0", render_mode=None, config=None, **options)``;
    options (also accepted by ``reset(options=...)`` for one episode, except those marked *):

    * ``scene``: a ``vertex_env.Scene`` or a dict of its fields; any scene field (``nx``, ``ny``,
      ``p0``, ``zeta``, ``dt``, ``effects``, ...) may also be passed directly. Default: 16 x 16
      cells, p0 = 3.2, zeta = -0.18, the paper's other values. (* ``nx``/``ny`` in cells mode.)
    * ``control_interval`` (1.0), ``episode_steps`` (50), ``warmup`` (0.0): times are whole
      numbers of ``dt``.
    * ``action_mode``* ("regions" | "cells"), ``regions``* ((4, 4)), ``region_update``
      ("step" | "reset"), ``zeta_range`` ((-0.36, 0.0), within [-1, 1]).
    * ``grid``* ((8, 8)), ``max_defects``* (16), ``observe_defects``* (True), ``flat``* (False).
    * ``direction``: None (global order, default of Nematic-v0), an angle phi in radians
      (headless, taken mod pi), or "random" (uniform in [0, pi) at each reset; default of
      NematicDirected-v0). Switching between None and a direction changes the observation and
      is refused at reset.
    * ``reward_weights``: dict over ``order``, ``gain``, ``activity``; ``failure_penalty`` (1.0).
    * ``fixed_tissue`` (False), ``failure_dir`` (None), ``render_width`` (None: 30 px per cell
      column, 480 px at 16 x 16).

    Out-of-range or unknown options raise ``ConfigError`` (a ``ValueError``) naming the option.
    ``env.unwrapped.default_config()`` returns every option with its default.

    ## Rendering

    ``"rgb_array"``: an (H, W, 3) uint8 frame rasterised with NumPy (a few ms at 16 x 16):
    cells coloured by activity (pale yellow = passive end of ``zeta_range``, dark red = most
    active), grey outlines, black directors (longer = more elongated), blue rings for +1 defects
    (with a dot: vortex), blue squares for other positive charges, green triangles for negative
    ones, and the target as a magenta cross (DefectPlacement). The defects drawn are those of the
    last observation (none when the finder does not run). ``"human"``: the same frame in a
    matplotlib window titled with t, step and S (needs an interactive backend; otherwise a
    ``RuntimeWarning`` once and nothing shown).

    ## Version history

    * v0: initial version.
    """

    env_name = "vertex_env/Nematic-v0"
    task_rules = {"direction": _direction}

    @classmethod
    def default_config(cls) -> dict:
        cfg = common_defaults()
        cfg["direction"] = None
        cfg["reward_weights"] = {"order": 1.0, "gain": 0.0, "activity": 0.0}
        return cfg

    def _check_task_spaces(self, cfg):
        if (cfg["direction"] is None) != (self._make_config["direction"] is None):
            raise ConfigError("reset options: 'direction' cannot switch between None and a "
                              "direction at reset (it adds or removes the 'direction' entry of "
                              "the observation); make a new env with direction=...")

    def _task_spaces(self, cfg) -> dict:
        if cfg["direction"] is None:
            return {}
        return {"direction": spaces.Box(-1.0, 1.0, (2,), np.float32)}

    def _task_reset(self, cfg):
        d = cfg["direction"]
        if d is None:
            self.phi = None
        elif d == "random":
            self.phi = float(self.np_random.uniform(0.0, math.pi))
        else:
            self.phi = float(np.mod(d, math.pi))

    def _task_measure(self, m):
        if self.phi is None:
            return
        d = m["director"]
        has = (d[:, 0] != 0.0) | (d[:, 1] != 0.0)
        u = np.array([math.cos(2.0 * self.phi), math.sin(2.0 * self.phi)])
        m["S_direction"] = float(np.mean(d[has] @ u)) if has.any() else 0.0

    def _task_observe(self, m):
        if self.phi is not None:
            self._obs["direction"][:] = (math.cos(2.0 * self.phi), math.sin(2.0 * self.phi))

    def _order(self, m):
        return m["S"] if self.phi is None else m["S_direction"]

    def _reward_terms(self, m, prev, zeta) -> dict:
        w = self.config["reward_weights"]
        return {"order": w["order"] * self._order(m) + 0.0,
                "gain": w["gain"] * (self._order(m) - self._order(prev)) + 0.0,
                "activity": w["activity"] * self._activity_cost(zeta) + 0.0}

    def _task_info(self, m) -> dict:
        if self.phi is None:
            return {}
        return {"S_direction": m["S_direction"], "direction": self.phi}

    def _render_text(self):
        text = super()._render_text()
        if self.phi is not None and getattr(self, "_prev", None):
            text += f"  S_phi={self._prev['S_direction']:+.3f} phi={math.degrees(self.phi):.0f}"
        return text
