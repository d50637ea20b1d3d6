"""``GlobalOrderEnv``: ``vertex_env/GlobalOrder-v1``."""
from __future__ import annotations

import numpy as np

from . import measure as M
from .base import VertexEnv, base_defaults
from .config import check_float, check_int
from .nematic import find_defects_into


class GlobalOrderEnv(VertexEnv):
    """Order the whole tissue: raise the global order of the cell directors and clear its +1
    defects over a long horizon (``vertex_env/GlobalOrder-v1``).

    As ``NematicEnv`` (tissue, actions, grids, start states, episode end, arguments), with:

    ## Task

    A 24 x 24 tissue from the bank of warmed-up states (the paper's tissue after 300 time units
    at zeta = -0.18, which still holds 3-6 +1 defects) is steered for 1000 time units (200
    control steps of 5 time units, the registered horizon) towards global order: one director
    for the whole box. Under the paper's uniform zeta = -0.18 the tissue coarsens by itself,
    too slowly to order within the horizon in most episodes.

    ## Actions

    ``regions`` = (12, 12) (2 x 2 cells each), ``zeta_range`` = (-0.36, 0) (zeta <= 0 only: the
    model's valid regime).

    ## Observation space

    The ``NematicEnv`` grids (with ``charge``) and the paper's finder on the whole tissue
    (``defects`` (max_defects = 32, 4): charge, x / Lx, y / Ly, alignment; ``defect_mask``),
    sorted by charge, then y, then x.

    ## Rewards

    * ``shaping`` (1): the change of the potential Phi = |<e^{2i psi}>| (the cells with a
      director) over the step, so an episode's return is Phi at the end minus Phi at the start
      (potential-based shaping with gamma = 1: any policy's ranking by return is its ranking
      by the final global order);
    * ``order`` (0): Phi after the step; ``activity`` (0): ``-<|zeta|> / 0.36``;
    * ``failure`` as in ``NematicEnv``.

    ## Info

    The ``NematicEnv`` keys plus ``global_order`` (Phi), ``plus_defects`` (the +1 defects the
    finder finds) and ``is_success``: Phi > ``success_order`` = 0.5 with at most
    ``success_plus`` = 1 +1 defect (read it after the last step).

    ## Version history

    * v1: initial version.
    """

    env_name = "vertex_env/GlobalOrder-v1"
    needs_defects = True
    task_rules = {
        "success_order": lambda n, v: check_float(n, v, 0.0, 1.0),
        "success_plus": lambda n, v: check_int(n, v, 0, 10**6),
    }

    @classmethod
    def default_config(cls) -> dict:
        cfg = base_defaults()
        cfg["scene"] = {**cfg["scene"], "nx": 24, "ny": 24}
        cfg["control_interval"] = 5.0
        cfg["regions"] = (12, 12)
        cfg["observe_defects"] = True
        cfg["max_defects"] = 32
        cfg["success_order"] = 0.5
        cfg["success_plus"] = 1
        cfg["reward_weights"] = {"shaping": 1.0, "order": 0.0, "activity": 0.0}
        return cfg

    @classmethod
    def task_terms(cls) -> tuple:
        return ("shaping", "order", "activity")

    @classmethod
    def task_measure(cls, engine, replicas, stepped):
        from ..observables import global_orders

        index = engine.index[replicas]
        find_defects_into(engine, index, None)
        if getattr(engine, "phi", None) is None:
            engine.phi = np.zeros(engine.num)
            engine.plus = np.zeros(engine.num, np.int64)
        for i in index:
            phi = global_orders(engine.sims[i], engine.geoms[i])[1]  # measured this step
            phi = 0.0 if not np.isfinite(phi) else phi
            if stepped:  # the compiled pass left S and its gain in terms 0 and 1
                engine.terms[i, 0] = engine.cfg_f[i, M.CF_W0] * (phi - engine.phi[i]) + 0.0
                engine.terms[i, 1] = engine.cfg_f[i, M.CF_W1] * phi + 0.0
            engine.phi[i] = phi
            engine.plus[i] = int(np.count_nonzero(engine.defects[i]["charge"] == 1.0))

    @classmethod
    def _success(cls, engine, i) -> bool:
        return bool(engine.phi[i] > engine.cfg["success_order"]
                    and engine.plus[i] <= engine.cfg["success_plus"])

    @classmethod
    def task_info_columns(cls, engine) -> dict:
        return {"global_order": engine.phi.copy(), "plus_defects": engine.plus.copy(),
                "is_success": np.array([cls._success(engine, i) for i in range(engine.num)])}

    @classmethod
    def task_info(cls, engine, i, out) -> dict:
        return {"global_order": float(engine.phi[i]), "plus_defects": int(engine.plus[i]),
                "is_success": cls._success(engine, i)}
