"""One run of an ensemble, as executed on a worker: step, record, snapshot, checkpoint.

``run_one(spec)`` advances a fresh ``Simulation`` of ``spec.scene`` to ``spec.t_end`` and returns
plain arrays (no live objects), so the result pickles to the Dask client, which alone writes the
HDF5 file. What is recorded at every record step (``RECORDS`` documents units and meaning):
S, MSD, <q>, the defects of every charge (paper's finder), the energies, the T1 count and the
fraction of n-sided cells. At snapshot steps the whole tissue (``SNAPSHOT_FIELDS``); at profile
steps the profiles around +1 defects (``observables.DefectProfiles``) and the raw moments that
let profiles of many runs be pooled exactly.

Checkpoints: with a ``checkpoint_dir``, the run writes ``<dir>/<name>.ckpt`` (atomically) every
``checkpoint_every`` seconds of wall time: the simulation's own checkpoint (``Simulation.save``,
bit-exact) together with everything recorded so far and the MSD tracker. A run that finds a
checkpoint of the same spec continues from it and gives bit-identical records, because the
trajectory does not depend on where it was cut (the step loop's result does not depend on how
steps are chunked) and every recording happens at fixed step counts.

This module reads the simulator only through ``Simulation`` and ``vertex_env.observables``.
"""
from __future__ import annotations

import os
import pickle
import tempfile
import time
from pathlib import Path

import numpy as np

from .spec import RunSpec

#: Every time series of ``/runs/<name>/records``: (unit, description).
RECORDS = {
    "step": ("1", "time steps taken"),
    "time": ("eta/(K_A A0)", "simulated time t"),
    "S": ("1", "nematic order S = <cos 2 beta> over adjacent cell pairs (NaN if no pair)"),
    "msd": ("A0", "mean squared displacement of the cell centres since t = 0, unwrapped "
                  "across the periodic box (no drift subtracted)"),
    "mean_q": ("1", "tissue average of the shape index q = p / sqrt(a)"),
    "mean_kappa": ("1", "tissue average of the elongation kappa = (g1 - g2) / (g1 + g2)"),
    "e_vm": ("K_A A0^2", "e_VM = sum_c (a_c - 1)^2 + k_p (p_c - p0)^2"),
    "line_tension": ("K_A A0^2", "sum_j gamma_j l_j"),
    "e_total": ("K_A A0^2", "e_VM + sum_j gamma_j l_j (the paper's Fig. 1c energy)"),
    "t1_count": ("1", "T1 transitions (counted at their merge) since t = 0"),
    "n_plus1": ("1", "number of +1 defects (paper's Appendix A finder)"),
    "n_vortex": ("1", "+1 defects whose directors are tangential (vortex)"),
    "n_aster": ("1", "+1 defects whose directors are radial (aster)"),
    "defect_counts": ("1", "number of defects of each charge, columns = attribute 'charges'"),
    "total_charge": ("1", "sum of the charges the paper's finder reports (need not be 0)"),
    "n_fine": ("1", "vertices with a non-zero fine-grained (three-cell loop) charge"),
    "side_fraction": ("1", "fraction of cells with n sides, columns n = 0..12 "
                           "(attribute 'n'; 12 holds 12 or more)"),
}
CHARGES = np.array([-2.0, -1.5, -1.0, -0.5, 0.5, 1.0, 1.5, 2.0])
N_SIDES_MAX = 12

#: Every array of ``/runs/<name>/snapshots/<step>``: (unit, description).
SNAPSHOT_FIELDS = {
    "vertices": ("sqrt(A0)", "(nv, 2) vertex positions wrapped into [0, Lx) x [0, Ly); rows of "
                             "free slots (vertex_alive = 0) are meaningless"),
    "vertex_alive": ("1", "(nv,) 1 where the vertex slot is in use"),
    "cell_vertices": ("index", "vertex indices of every cell, counter-clockwise, concatenated"),
    "cell_offsets": ("index", "(nc + 1,) cell c is cell_vertices[cell_offsets[c]:cell_offsets[c+1]]"),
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

#: Every array of ``/runs/<name>/profiles/<step>``: (unit, description).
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
    "junction_moments": ("mixed", "(nbin, 6) sums over (defect, junction) pairs in the bin of "
                                  "1, phi, gamma, phi^2, gamma^2, phi*gamma: pool these to get "
                                  "C_phi_gamma of many runs exactly"),
}


class _CentreTracker:
    """Unwrapped cell centres (minimum-image increments between looks) for the MSD."""

    def __init__(self, centre, box):
        self.box = np.asarray(box, float).copy()
        self.origin = centre.copy()
        self.previous = centre.copy()
        self.unwrapped = centre.copy()

    def update(self, centre):
        d = centre - self.previous
        d -= self.box * np.rint(d / self.box)
        self.unwrapped += d
        self.previous = centre.copy()

    def msd(self) -> float:
        return float(np.mean(np.sum((self.unwrapped - self.origin) ** 2, axis=1)))

    def state(self):
        return dict(box=self.box, origin=self.origin, previous=self.previous,
                    unwrapped=self.unwrapped)

    @classmethod
    def from_state(cls, s):
        obj = cls.__new__(cls)
        for k, v in s.items():
            setattr(obj, k, np.array(v, copy=True))
        return obj


# --------------------------------------------------------------------------- measurements
def fresh_observable_tables() -> None:
    """Drop the observables' cached topology tables, so what they return depends on the state
    alone.

    Work-around: the defect finder re-sorts the cached distance-3 rings in place, so the order
    in which it sums the vortex/aster ``alignment`` (and thus its last bits) depends on which
    states the process measured before. Records must not depend on that (a run resumed in a
    fresh process must give the same bytes), so every measurement starts from fresh tables;
    the rebuild costs about a millisecond at 32x32.
    """
    from ..observables import topology

    cache = getattr(topology, "_CACHE", None)
    if cache is not None:
        cache.clear()


def measure(sim, step: int, tracker: _CentreTracker) -> dict:
    """One row of every time series in ``RECORDS``."""
    from .. import observables as ob

    fresh_observable_tables()
    e = sim.energy()
    table = ob.defect_table(sim)
    charge = table["charge"]
    counts = np.array([np.count_nonzero(charge == q) for q in CHARGES], np.int64)
    plus = charge == 1.0
    return dict(
        step=int(step), time=sim.t, S=float(ob.nematic_order(sim)), msd=tracker.msd(),
        mean_q=float(ob.mean_shape_index(sim)),
        mean_kappa=float(np.mean(ob.elongation(sim))), e_vm=float(e.passive),
        line_tension=float(e.line_tension), e_total=float(e.total),
        t1_count=int(ob.t1_count(sim)), n_plus1=int(np.count_nonzero(plus)),
        n_vortex=int(np.count_nonzero(plus & (table["kind"] == 1))),
        n_aster=int(np.count_nonzero(plus & (table["kind"] == 2))),
        defect_counts=counts, total_charge=float(charge.sum()),
        n_fine=int(np.count_nonzero(ob.fine_charges(sim))),
        side_fraction=np.asarray(ob.side_fractions(sim, n_max=N_SIDES_MAX), float),
    )


def snapshot(sim) -> dict:
    """The arrays of ``SNAPSHOT_FIELDS`` for the current state."""
    from .. import observables as ob

    fresh_observable_tables()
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


def junction_moments(sim, x, y, dr: float, nbin: int) -> np.ndarray:
    """(nbin, 6) sums of 1, phi, gamma, phi^2, gamma^2, phi*gamma over (defect, junction) pairs.

    phi in [0, pi/2] is the angle between junction j and the vector from the defect at (x, y)
    to the junction's midpoint (minimum image); the pair falls in bin int(r / dr). The same
    definition as ``observables.profiles`` (MODEL.md), kept as sums so runs pool exactly.
    """
    out = np.zeros((nbin, 6))
    if len(x) == 0:
        return out
    t = sim.tissue
    geom = sim.geometry()
    box = np.asarray(t.box, float)
    alive = np.flatnonzero(np.asarray(t.junction_alive) == 1)
    edge = np.asarray(geom.edge, float)[alive]
    length = np.hypot(edge[:, 0], edge[:, 1])
    keep = length > 0
    alive, edge, length = alive[keep], edge[keep], length[keep]
    mid = np.asarray(t.pos, float)[t.he_origin[2 * alive]] + 0.5 * edge
    gamma = np.asarray(t.tension, float)[alive]
    for xd, yd in zip(x, y):
        d = mid - np.array([xd, yd])
        d -= box * np.rint(d / box)
        r = np.hypot(d[:, 0], d[:, 1])
        b = (r / dr).astype(np.int64)
        ok = (b < nbin) & (r > 0)
        cosang = np.minimum(np.abs(np.sum(d * edge, axis=1))[ok] / (r[ok] * length[ok]), 1.0)
        phi = np.arccos(cosang)
        g = gamma[ok]
        for k, v in enumerate((np.ones_like(phi), phi, g, phi * phi, g * g, phi * g)):
            out[:, k] += np.bincount(b[ok], weights=v, minlength=nbin)[:nbin]
    return out


def profile(sim, dr: float) -> dict:
    """Profiles around the +1 defects of the current state (``PROFILE_FIELDS``)."""
    from .. import observables as ob

    fresh_observable_tables()
    found = ob.defects(sim)
    acc = ob.DefectProfiles(dr=dr, r_max=0.5 * float(np.min(sim.box)))
    acc.add(sim, found)
    res = acc.result()
    plus = [d for d in found if d.charge == 1.0 and d.kind in acc.kinds]
    moments = junction_moments(sim, [d.x for d in plus], [d.y for d in plus], dr,
                               len(res.r_edges) - 1)
    f = np.array([res.f[n] for n in sorted(res.f)])
    return dict(r_edges=res.r_edges, area=res.area, q=res.q, kappa=res.kappa, f=f,
                C_phi_gamma=res.C_phi_gamma, cell_counts=res.cell_counts,
                junction_counts=res.junction_counts, junction_moments=moments,
                n_defects=int(res.n_defects), time=sim.t)


# --------------------------------------------------------------------------- checkpoints
def checkpoint_path(checkpoint_dir, spec: RunSpec) -> Path:
    return Path(checkpoint_dir) / f"{spec.name}.ckpt"


def _write_checkpoint(path: Path, spec, sim, rows, snaps, profs, tracker, wall):
    path.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=path.parent) as tmp:
        sim_path = sim.save(Path(tmp) / "sim.npz")
        sim_bytes = sim_path.read_bytes()
    state = dict(digest=spec.digest, steps=sim.steps, sim=sim_bytes, rows=rows, snaps=snaps,
                 profs=profs, tracker=tracker.state(), wall=wall)
    tmp_path = path.with_name(path.name + ".tmp")
    with open(tmp_path, "wb") as f:
        pickle.dump(state, f, protocol=pickle.HIGHEST_PROTOCOL)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp_path, path)


def _read_checkpoint(path: Path, spec):
    """(sim, rows, snaps, profs, tracker, wall) from a checkpoint of this spec, or None."""
    from ..simulation import Simulation

    if not path.exists():
        return None
    try:
        with open(path, "rb") as f:
            state = pickle.load(f)
    except Exception:  # a torn or foreign file: start afresh
        return None
    if state.get("digest") != spec.digest:
        return None
    with tempfile.TemporaryDirectory(dir=path.parent) as tmp:
        sim_path = Path(tmp) / "sim.npz"
        sim_path.write_bytes(state["sim"])
        sim = Simulation.load(sim_path)
    if sim.steps != state["steps"]:
        return None
    return (sim, state["rows"], state["snaps"], state["profs"],
            _CentreTracker.from_state(state["tracker"]), state["wall"])


# --------------------------------------------------------------------------- the run
def _stack(rows: list) -> dict:
    if not rows:
        return {}
    return {k: np.array([r[k] for r in rows]) for k in rows[0]}


def run_one(spec: RunSpec | dict, checkpoint_dir=None, checkpoint_every: float = 600.0,
            stop_after_step: int | None = None) -> dict:
    """Run ``spec`` to its end (or until it fails) and return its records as plain arrays.

    Returns a dict: ``spec`` (JSON), ``status`` ("complete", "failed" or, only with
    ``stop_after_step``, "interrupted"), ``error``, ``records`` {name: array}, ``snapshots``
    {step: {field: array}}, ``profiles`` {step: {field: array}}, ``wall_s`` (stepping and
    recording, summed over resumptions), ``steps``, ``steps_per_s``, ``resumed_from`` (step).

    ``checkpoint_dir``: where to keep the run's checkpoint (None: no checkpoints);
    ``checkpoint_every``: wall seconds between checkpoints (0: at every tracking step).
    ``stop_after_step``: for tests, checkpoint and stop once this step is passed (simulates a
    kill).
    """
    from ..simulation import NumericalInstabilityError, Simulation

    if isinstance(spec, dict):
        spec = RunSpec.from_dict(spec)
    n_end = spec.n_steps
    record = set(spec.record_steps)
    snaps_at = set(spec.snapshot_steps)
    profs_at = set(spec.profile_steps)
    events = np.unique(np.concatenate([
        np.arange(0, n_end + 1, spec.track_steps), list(record), list(snaps_at),
        list(profs_at), [n_end]]).astype(np.int64))
    ckpt = checkpoint_path(checkpoint_dir, spec) if checkpoint_dir is not None else None
    restored = _read_checkpoint(ckpt, spec) if ckpt is not None else None
    started = time.perf_counter()
    if restored is not None:
        sim, rows, snaps, profs, tracker, wall_before = restored
        resumed_from = sim.steps
    else:
        sim = Simulation(spec.scene_obj)
        rows, snaps, profs, wall_before = [], {}, {}, 0.0
        tracker = _CentreTracker(sim.geometry().centre, sim.box)
        resumed_from = 0
        if 0 in record:
            rows.append(measure(sim, 0, tracker))
        if 0 in snaps_at:
            snaps[0] = snapshot(sim)
        if 0 in profs_at:
            profs[0] = profile(sim, spec.profile_dr)
    last_ckpt = time.perf_counter()
    status, error = "complete", None
    stepping = 0.0
    steps_start = sim.steps
    for s in events[events > sim.steps]:
        t0 = time.perf_counter()
        try:
            sim.step(int(s - sim.steps))
        except NumericalInstabilityError as exc:
            status, error = "failed", str(exc)
            stepping += time.perf_counter() - t0
            break
        stepping += time.perf_counter() - t0
        tracker.update(sim.geometry().centre)
        s = int(s)
        if s in record:
            rows.append(measure(sim, s, tracker))
        if s in snaps_at:
            snaps[s] = snapshot(sim)
        if s in profs_at:
            profs[s] = profile(sim, spec.profile_dr)
        now = time.perf_counter()
        stop = stop_after_step is not None and s >= stop_after_step and s < n_end
        if ckpt is not None and s < n_end and (now - last_ckpt >= checkpoint_every or stop):
            _write_checkpoint(ckpt, spec, sim, rows, snaps, profs, tracker,
                              wall_before + now - started)
            last_ckpt = now
        if stop:
            status = "interrupted"
            break
    if status == "failed" and sim.steps not in record:
        tracker.update(sim.geometry().centre)
        rows.append(measure(sim, sim.steps, tracker))  # the last good state
    wall = wall_before + time.perf_counter() - started
    done = sim.steps - steps_start
    return dict(spec=spec.to_json(), status=status, error=error, records=_stack(rows),
                snapshots=snaps, profiles=profs, wall_s=wall, steps=sim.steps,
                steps_per_s=done / stepping if stepping > 0 else float("nan"),
                resumed_from=resumed_from, host=os.uname().nodename, pid=os.getpid())
