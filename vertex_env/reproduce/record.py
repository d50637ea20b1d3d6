"""One run of an ensemble, as executed on a worker: step, record, snapshot, checkpoint.

``run_one(spec)`` advances a fresh ``Simulation`` of ``spec.scene`` to ``spec.t_end`` (or, given
the end state of a shorter stored run of the same identity, continues it) and returns plain
arrays, so the result travels to the Dask client, which alone writes the HDF5 file. What is
recorded at every record step (``RECORDS`` gives units and meaning): S, the global orders
|<kappa e^{2i psi}>| and |<e^{2i psi}>|, the MSD (``observables.MSDRecorder``), <q>, <kappa>,
the defects of every charge (the paper's finder), the energies, the T1 count, how many T1s were
undone (``observables.undone_fraction``) and the fraction of n-sided cells. At snapshot steps
the whole tissue (``SNAPSHOT_FIELDS``); at profile steps the profiles around +1 defects
(``observables.DefectProfiles``): the accumulator's sums over all defects, which pool exactly
over runs, and the sums of every defect alone, for error bars over defects (``PROFILE_FIELDS``).

Checkpoints (``state``): with a ``checkpoint_dir`` the run writes ``<dir>/<name>.ckpt.npz``
every ``checkpoint_every`` seconds of wall time, and continues from it when it finds one of the
same run. Records are bit-identical to a run that never stopped, because the trajectory does not
depend on how the steps are chunked and every look at the state happens at fixed steps (the MSD
tracking grid, the record, snapshot and profile steps), none of which depends on the end time.

A run steps under its scene's crossing policy (``Scene.crossings``); a crossing that policy
leaves stops it (status "failed", the error names the step, time and cells), and what it
recorded up to there is kept.

This module reads the simulator only through ``Simulation`` and ``vertex_env.observables``.
"""
from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np

from ..observables import global_orders
from . import state as run_state
from .spec import RunSpec

#: Every time series of ``/runs/<name>/records``: (unit, description).
RECORDS = {
    "step": ("1", "time steps taken"),
    "time": ("eta/(K_A A0)", "simulated time t"),
    "S": ("1", "nematic order S = <cos 2 beta> over adjacent cell pairs (NaN if no pair)"),
    "order_kappa": ("1", "global order |<kappa e^{2i psi}>| over all cells (kappa = 0 for a cell "
                         "without a director)"),
    "order_director": ("1", "global order |<e^{2i psi}>| over the cells with a director"),
    "msd": ("A0", "mean squared displacement of the cell centres since t = 0, unwrapped "
                  "across the periodic box (observables.MSDRecorder; no drift subtracted)"),
    "mean_q": ("1", "tissue average of the shape index q = p / sqrt(a)"),
    "mean_kappa": ("1", "tissue average of the elongation kappa = (g1 - g2) / (g1 + g2)"),
    "e_vm": ("K_A A0^2", "e_VM = sum_c (a_c - 1)^2 + k_p (p_c - p0)^2"),
    "line_tension": ("K_A A0^2", "sum_j gamma_j l_j"),
    "e_total": ("K_A A0^2", "e_VM + sum_j gamma_j l_j (the paper's Fig. 1c energy)"),
    "t1_count": ("1", "T1 transitions (counted at their merge) since t = 0"),
    "t1_rate": ("1/(eta/(K_A A0))", "T1s per unit time since the previous record (from t1_count; "
                                    "NaN at the first record)"),
    "t1_undone": ("1", "T1s so far that a later T1 undid within the run's undo_window (attribute "
                       "of the run): it restored the contact the first one removed"),
    "t1_undone_fraction": ("1", "t1_undone / t1_count (observables.undone_fraction; NaN before "
                                "the first T1)"),
    "t1_first": ("eta/(K_A A0)", "time of the first T1 of the run (NaN before it)"),
    "n_plus1": ("1", "number of +1 defects (paper's Appendix A finder)"),
    "n_vortex": ("1", "+1 defects whose directors are tangential (vortex)"),
    "n_aster": ("1", "+1 defects whose directors are radial (aster)"),
    "defect_counts": ("1", "number of defects of each charge, columns = attribute 'charges'"),
    "total_charge": ("1", "sum of the charges the paper's finder reports (need not be 0)"),
    "n_fine": ("1", "vertices with a non-zero fine-grained (three-cell loop) charge"),
    "side_fraction": ("1", "fraction of cells with n sides, columns n = 0..12 "
                           "(attribute 'n'; 12 holds 12 or more)"),
}
#: Records computed from the other columns when the run is written (they need the previous row).
DERIVED = ("t1_rate",)
CHARGES = np.array([-2.0, -1.5, -1.0, -0.5, 0.5, 1.0, 1.5, 2.0])
N_SIDES_MAX = 12

#: Every array of ``/runs/<name>/snapshots/<step>``: (unit, description).
SNAPSHOT_FIELDS = {
    "vertices": ("sqrt(A0)", "(nv, 2) vertex positions wrapped into [0, Lx) x [0, Ly); rows of "
                             "free slots (vertex_alive = 0) are meaningless"),
    "vertex_alive": ("1", "(nv,) 1 where the vertex slot is in use"),
    "cell_vertices": ("index", "vertex indices of every cell, counter-clockwise, concatenated"),
    "cell_offsets": ("index",
                     "(nc + 1,) cell c is cell_vertices[cell_offsets[c]:cell_offsets[c+1]]"),
    "junction_vertices": ("index", "(nj, 2) end vertices of every junction slot (-1 if free)"),
    "junction_cells": ("index", "(nj, 2) the two cells each junction separates (-1 if free)"),
    "junction_alive": ("1", "(nj,) 1 where the junction slot is in use"),
    "junction_edge": ("sqrt(A0)", "(nj, 2) exact edge vector from the first to the second "
                                  "end vertex (periodic image resolved)"),
    "tension": ("K_A A0^(3/2)", "(nj,) active junction tension gamma_j"),
    "cell_centre": ("sqrt(A0)", "(nc, 2) cell centre (mean of its vertices), wrapped into the box"),
    "cell_area": ("A0", "(nc,) cell area a"),
    "cell_perimeter": ("sqrt(A0)", "(nc,) cell perimeter p"),
    "cell_sides": ("1", "(nc,) number of sides (= neighbours)"),
    "director_angle": ("rad", "(nc,) director angle psi in (-pi/2, pi/2] from the gyration "
                              "tensor; NaN for an isotropic cell (no director)"),
    "elongation": ("1", "(nc,) kappa = (g1 - g2) / (g1 + g2) of the gyration tensor"),
    "defects": ("sqrt(A0)", "defects of every charge (paper's finder): charge, position x, y, "
                            "kind (0 none, 1 vortex, 2 aster: +1 only), alignment "
                            "<cos 2(psi - theta_radial)> (-1 vortex .. +1 aster), core vertex, "
                            "number of vertices merged"),
}

#: Every array of ``/runs/<name>/profiles/<step>``: (unit, description). The sums are those of
#: ``observables.DefectProfiles`` (``sums()``); pool runs with ``DefectProfiles.from_sums`` and
#: ``merge`` (``analysis.pool_profiles``).
PROFILE_FIELDS = {
    "r_edges": ("sqrt(A0)", "bin edges of the distance r from a +1 defect core (bins of dr)"),
    "area": ("A0", "mean cell area in the bin (NaN if empty)"),
    "q": ("1", "mean shape index in the bin"),
    "kappa": ("1", "mean elongation in the bin"),
    "f": ("1/A0", "(17, nbin) f_n(r) for n = 0..16, the paper's normalisation (divided by the "
                  "annulus area and the number of defects)"),
    "C_phi_gamma": ("1", "Pearson correlation of junction tension gamma and angle phi in "
                         "[0, pi/2] (junction vs. vector from the defect to its midpoint)"),
    "cell_counts": ("1", "(defect, cell) pairs in the bin"),
    "junction_counts": ("1", "(defect, junction) pairs in the bin"),
    "cell_sums": ("mixed", "(nbin, 4) sums over (defect, cell) pairs of 1, area, q, kappa"),
    "side_counts": ("1", "(nbin, 17) (defect, cell) pairs with n = 0..16 sides"),
    "junction_moments": ("mixed", "(nbin, 6) sums over (defect, junction) pairs of 1, phi, gamma, "
                                  "phi^2, gamma^2, phi*gamma"),
    "defect_cell_sums": ("mixed", "(n_defects, nbin, 4) cell_sums of each +1 defect alone"),
    "defect_side_counts": ("1", "(n_defects, nbin, 17) side_counts of each +1 defect alone"),
    "defect_junction_moments": ("mixed", "(n_defects, nbin, 6) junction_moments of each +1 "
                                         "defect alone"),
    "defect_xy": ("sqrt(A0)", "(n_defects, 2) positions of the pooled +1 defects"),
    "defect_kind": ("1", "(n_defects,) 1 vortex, 2 aster"),
}


# --------------------------------------------------------------------------- measurements
def measure(sim, step: int, msd: float, undo_window: float) -> dict:
    """One row of every time series in ``RECORDS`` (but the ``DERIVED`` ones)."""
    from .. import observables as ob

    e = sim.energy()
    table = ob.defect_table(sim)
    charge = table["charge"]
    counts = np.array([np.count_nonzero(charge == q) for q in CHARGES], np.int64)
    plus = charge == 1.0
    events = sim.t1_events
    n_t1 = len(events)
    undone = ob.undone_fraction(events, undo_window)
    order_kappa, order_director = global_orders(sim)
    return dict(
        step=int(step), time=sim.t, S=float(ob.nematic_order(sim)), order_kappa=order_kappa,
        order_director=order_director, msd=float(msd), mean_q=float(ob.mean_shape_index(sim)),
        mean_kappa=float(np.mean(ob.elongation(sim))), e_vm=float(e.passive),
        line_tension=float(e.line_tension), e_total=float(e.total), t1_count=int(n_t1),
        t1_undone=int(round(undone * n_t1)) if n_t1 else 0, t1_undone_fraction=undone,
        t1_first=float(events["time"][0]) if n_t1 else float("nan"),
        n_plus1=int(np.count_nonzero(plus)),
        n_vortex=int(np.count_nonzero(plus & (table["kind"] == 1))),
        n_aster=int(np.count_nonzero(plus & (table["kind"] == 2))),
        defect_counts=counts, total_charge=float(charge.sum()),
        n_fine=int(np.count_nonzero(ob.fine_charges(sim))),
        side_fraction=np.asarray(ob.side_fractions(sim, n_max=N_SIDES_MAX), float),
    )


def snapshot(sim) -> dict:
    """The arrays of ``SNAPSHOT_FIELDS`` for the current state, with ``time`` and ``box``."""
    from .. import observables as ob

    geom = sim.geometry()
    box = sim.box
    cells = sim.cells()
    offsets = np.zeros(len(cells) + 1, np.int64)
    offsets[1:] = np.cumsum([len(c) for c in cells])
    centre = np.asarray(geom.centre, float).copy()
    centre -= np.floor(centre / box) * box
    return dict(
        vertices=sim.vertices, vertex_alive=sim.vertex_alive.astype(np.int8),
        cell_vertices=np.concatenate(cells).astype(np.int64), cell_offsets=offsets,
        junction_vertices=sim.junctions().astype(np.int64),
        junction_cells=sim.junction_cells().astype(np.int64),
        junction_alive=sim.junction_alive.astype(np.int8),
        junction_edge=np.asarray(geom.edge, float).copy(), tension=sim.tensions,
        cell_centre=centre, cell_area=np.asarray(geom.area, float).copy(),
        cell_perimeter=np.asarray(geom.perimeter, float).copy(),
        cell_sides=np.asarray(geom.sides, np.int64).copy(),
        director_angle=ob.director_angles(sim), elongation=ob.elongation(sim),
        defects=ob.defect_table(sim), time=sim.t, box=box,
    )


def profile(sim, dr: float) -> dict:
    """Profiles around the +1 defects of the current state (``PROFILE_FIELDS``), from
    ``observables.DefectProfiles``: over all defects, and for every defect alone."""
    from .. import observables as ob

    found = ob.defects(sim)
    r_max = 0.5 * float(np.min(sim.box))
    acc = ob.DefectProfiles(dr=dr, r_max=r_max)
    acc.add(sim, found)
    res, sums = acc.result(), acc.sums()
    plus = [d for d in found if d.charge == 1.0 and d.kind in acc.kinds]
    nbin = len(res.r_edges) - 1
    per = {"cells": np.zeros((len(plus), nbin, 4)), "sides": np.zeros((len(plus), nbin, 17)),
           "junctions": np.zeros((len(plus), nbin, 6))}
    for i, d in enumerate(plus):
        one = ob.DefectProfiles(dr=dr, r_max=r_max)
        one.add(sim, [d])
        for key, value in one.sums().items():
            if key in per:
                per[key][i] = value
    f = np.array([res.f[n] for n in sorted(res.f)])
    return dict(r_edges=res.r_edges, area=res.area, q=res.q, kappa=res.kappa, f=f,
                C_phi_gamma=res.C_phi_gamma, cell_counts=res.cell_counts,
                junction_counts=res.junction_counts, cell_sums=sums["cells"],
                side_counts=sums["sides"], junction_moments=sums["junctions"],
                defect_cell_sums=per["cells"], defect_side_counts=per["sides"],
                defect_junction_moments=per["junctions"],
                defect_xy=np.array([[d.x, d.y] for d in plus]).reshape(-1, 2),
                defect_kind=np.array([1 if d.kind == "vortex" else 2 for d in plus], np.int8),
                n_defects=int(res.n_defects), r_max=r_max, time=sim.t)


# --------------------------------------------------------------------------- checkpoints
def checkpoint_path(checkpoint_dir, spec: RunSpec) -> Path:
    return Path(checkpoint_dir) / f"{spec.name}.ckpt.npz"


def _resume_point(ckpt, spec, start_step):
    """The mid-run checkpoint at ``ckpt`` if it continues this very attempt, else None.

    Raises ``io.CheckpointError`` on a damaged, tampered or other-version file; a valid file of
    another run (other spec identity, other starting point, or past this end) is not used;
    metadata keys of older versions are ignored.
    """
    if ckpt is None or not ckpt.exists():
        return None
    meta, _ = run_state.read_arrays(ckpt)
    if (meta["identity"] != spec.identity or meta["start_step"] != start_step
            or meta["steps"] > spec.n_steps):
        return None
    return run_state.decode(ckpt)


# --------------------------------------------------------------------------- the run
def _stack(rows: list) -> dict:
    if not rows:
        return {}
    return {k: np.array([r[k] for r in rows]) for k in rows[0]}


def run_one(spec: RunSpec | dict, checkpoint_dir=None, checkpoint_every: float = 600.0,
            stop_after_step: int | None = None, start: bytes | None = None) -> dict:
    """Run ``spec`` to its end (or until it fails) and return what it recorded as plain arrays.

    ``start``: the end state (``state.encode`` bytes) of a stored, shorter run of the same
    identity; the run continues from it and returns only what comes after it.

    Returns a dict: ``spec`` (JSON), ``status`` ("complete", "failed" or, only with
    ``stop_after_step``, "interrupted"), ``error``, ``start_step``, ``records`` {name: array},
    ``snapshots`` and ``profiles`` {step: {field: array}}, ``end_state`` (bytes), ``wall_s`` and
    ``cpu_s`` (stepping and recording, summed over resumptions of this attempt), ``steps``,
    ``steps_per_s``, ``resumed_from`` (step), ``host``, ``pid``.

    ``checkpoint_dir``: where to keep the run's checkpoint (None: no checkpoints);
    ``checkpoint_every``: wall seconds between checkpoints (0: at every look at the state).
    ``stop_after_step``: for tests, checkpoint and stop once this step is passed (a kill).
    """
    from ..observables import MSDRecorder
    from ..simulation import NumericalInstabilityError, Simulation

    if isinstance(spec, dict):
        spec = RunSpec.from_dict(spec)
    n_end = spec.n_steps
    record = set(spec.record_steps.tolist())
    snaps_at = set(spec.snapshots_due)
    profs_at = set(spec.profiles_due)
    events = np.unique(np.concatenate([
        np.arange(0, n_end + 1, spec.track_steps), sorted(record), sorted(snaps_at),
        sorted(profs_at), [n_end]]).astype(np.int64))
    started, cpu_started = time.perf_counter(), time.process_time()
    if start is not None:
        begin = run_state.decode(start, where=f"end state of {spec.name}")
        if begin["meta"]["identity"] != spec.identity:
            raise ValueError(f"{spec.name}: the end state given is of another run")
        start_step = int(begin["meta"]["steps"])
        if start_step > n_end:
            raise ValueError(f"{spec.name}: the end state is at step {start_step}, past the "
                             f"end {n_end}")
    else:
        begin, start_step = None, 0
    ckpt = checkpoint_path(checkpoint_dir, spec) if checkpoint_dir is not None else None
    restored = _resume_point(ckpt, spec, start_step)
    if restored is not None:
        sim, msd = restored["sim"], restored["msd"]
        rows, snaps, profs = restored["rows"], restored["snaps"], restored["profs"]
        wall_before = restored["meta"]["wall_s"]
        cpu_before = restored["meta"]["cpu_s"]
        resumed_from = sim.steps
    elif begin is not None:
        sim, msd = begin["sim"], begin["msd"]
        rows, snaps, profs, wall_before, cpu_before = [], {}, {}, 0.0, 0.0
        resumed_from = sim.steps
    else:
        sim = Simulation(spec.scene_obj)
        msd = MSDRecorder(sim)
        rows, snaps, profs, wall_before, cpu_before = [], {}, {}, 0.0, 0.0
        resumed_from = 0
        if 0 in record:
            rows.append(measure(sim, 0, msd.msd[-1], spec.undo_window))
        if 0 in snaps_at:
            snaps[0] = snapshot(sim)
        if 0 in profs_at:
            profs[0] = profile(sim, spec.profile_dr)
    last_ckpt = time.perf_counter()
    status, error = "complete", None
    stepping = 0.0
    steps_start = sim.steps

    def elapsed():
        return (wall_before + time.perf_counter() - started,
                cpu_before + time.process_time() - cpu_started)

    for s in events[events > sim.steps]:
        t0 = time.perf_counter()
        try:
            sim.step(int(s - sim.steps))
        except NumericalInstabilityError as exc:  # the simulation keeps the state it left
            status, error = "failed", str(exc)
            stepping += time.perf_counter() - t0
            break
        stepping += time.perf_counter() - t0
        value = msd.record(sim)
        s = int(s)
        if s in record:
            rows.append(measure(sim, s, value, spec.undo_window))
        if s in snaps_at:
            snaps[s] = snapshot(sim)
        if s in profs_at:
            profs[s] = profile(sim, spec.profile_dr)
        now = time.perf_counter()
        stop = stop_after_step is not None and stop_after_step <= s < n_end
        if ckpt is not None and s < n_end and (now - last_ckpt >= checkpoint_every or stop):
            wall, cpu = elapsed()
            run_state.write(ckpt, run_state.encode(
                spec=spec, sim=sim, msd=msd, rows=rows, snaps=snaps, profs=profs,
                start_step=start_step, wall_s=wall, cpu_s=cpu))
            last_ckpt = now
        if stop:
            status = "interrupted"
            break
    if status == "failed" and sim.steps not in record and sim.steps > start_step:
        rows.append(measure(sim, sim.steps, msd.record(sim), spec.undo_window))  # last good
    wall, cpu = elapsed()
    end_state = run_state.encode(spec=spec, sim=sim, msd=msd, start_step=sim.steps,
                                 wall_s=0.0, cpu_s=0.0)
    done = sim.steps - steps_start
    return dict(spec=spec.to_json(), status=status, error=error, start_step=start_step,
                records=_stack(rows), snapshots=snaps, profiles=profs, end_state=end_state,
                wall_s=wall, cpu_s=cpu, steps=sim.steps,
                steps_per_s=done / stepping if stepping > 0 else float("nan"),
                resumed_from=resumed_from, host=os.uname().nodename, pid=os.getpid())
