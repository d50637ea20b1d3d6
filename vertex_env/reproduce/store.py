"""The HDF5 file of a run set: layout, writing (one run at a time), reading.

Layout (every dataset has ``units`` and ``description`` attributes; ``DESCRIPTION`` below is
also stored in the root attribute ``README``)::

    /                         attrs: format, format_version, README, run_set, kind,
                                     description, preset, meta (JSON), vertex_env_version
    /runs/<name>/             one seeded run; attrs: spec (JSON), scene (JSON), label, seed,
                              p0, zeta, nx, ny, t_end, status ("complete" | "failed"), error,
                              complete (bool, written last), wall_s, steps, steps_per_s,
                              resumed_from, host
    /runs/<name>/records/     time series at log-spaced times (plus t = 0), one row per record:
                              step, time, S, msd, mean_q, mean_kappa, e_vm, line_tension, e_total,
                              t1_count, n_plus1, n_vortex, n_aster, total_charge, n_fine,
                              defect_counts (n_rec, 8; attr charges), side_fraction (n_rec, 13)
    /runs/<name>/snapshots/<step>/   the whole tissue at a few times (attrs time, box)
    /runs/<name>/profiles/<step>/    profiles around +1 defects (attrs time, n_defects, dr)

Only the process that drives the ensemble writes, one run at a time, opening and closing the
file around each run, so a killed ensemble loses only the runs in progress. A run counts as
done when its group has ``complete = True`` and the same spec digest as asked for; a group
left half-written by a kill lacks the flag and is rewritten.
"""
from __future__ import annotations

import json
import time

import numpy as np

from .record import PROFILE_FIELDS, RECORDS, SNAPSHOT_FIELDS, CHARGES, N_SIDES_MAX
from .spec import RunSet, RunSpec

FORMAT = "vertex_env-reproduce"
FORMAT_VERSION = 1

DESCRIPTION = """\
vertex_env reproduction data: seeded runs of the shape-tension vertex model (Rozman, Sknepnek,
Yeomans, PRL 2023), one HDF5 group per run under /runs. Units: lengths sqrt(A0), areas A0, times
eta/(K_A A0), energies K_A A0^2. Each run group has the attribute 'scene' (JSON of every model
parameter, vertex_env.Scene.to_dict()), 'spec' (JSON: end time and the steps at which it records),
'label' (the parameter set: runs of one label differ only in their seed), 'status' ('complete' or
'failed', with 'error') and 'complete' (True once every dataset of the run is written).
records/: time series, one row per record time (log-spaced, plus t = 0); datasets are 1-D over
records except defect_counts (n_rec, 8) whose columns are the charges in its attribute 'charges',
and side_fraction (n_rec, 13) whose columns are n = 0..12 sides.
snapshots/<step>/: the tissue at that step (vertex positions, cells as CSR index lists, junctions
with tensions, per-cell centre, area, perimeter, sides, director angle, elongation, defects).
profiles/<step>/: means around +1 defects binned by distance r (edges r_edges), with the raw
junction moments to pool C_phi_gamma exactly over runs.
Every dataset carries 'units' and 'description' attributes. Read with plain h5py, e.g.
  f = h5py.File(path); g = f['runs'][name]; t = g['records/time'][:]; S = g['records/S'][:]
"""

_CHUNK_ROWS = 4096  # rows a chunk: a whole record series, or a slab of a snapshot


def _dataset(group, name, data, units, description, chunk=True):
    data = np.asarray(data)
    kw = {}
    if chunk and data.ndim >= 1 and data.size > 0:
        kw = dict(chunks=(min(len(data), _CHUNK_ROWS),) + data.shape[1:],
                  compression="gzip", compression_opts=4, shuffle=True)
    ds = group.create_dataset(name, data=data, **kw)
    ds.attrs["units"] = units
    ds.attrs["description"] = description
    return ds


def open_run_set(path, run_set: RunSet | None = None, mode="a"):
    """Open (creating with root attributes if new) the HDF5 file of a run set."""
    import h5py

    f = h5py.File(path, mode)
    if run_set is not None and "format" not in f.attrs:
        from .. import __version__

        f.attrs["format"] = FORMAT
        f.attrs["format_version"] = FORMAT_VERSION
        f.attrs["README"] = DESCRIPTION
        f.attrs["run_set"] = run_set.name
        f.attrs["kind"] = run_set.kind
        f.attrs["description"] = run_set.description
        f.attrs["preset"] = str(run_set.meta.get("preset", ""))
        f.attrs["meta"] = json.dumps(run_set.meta)
        f.attrs["vertex_env_version"] = __version__
        f.attrs["created"] = time.strftime("%Y-%m-%dT%H:%M:%S%z")
        f.require_group("runs")
    return f


def completed(path, specs) -> set:
    """Names of the runs of ``specs`` already complete in the file (same spec digest)."""
    import h5py
    import os

    if not os.path.exists(path):
        return set()
    done = set()
    with h5py.File(path, "r") as f:
        runs = f.get("runs")
        if runs is None:
            return done
        for spec in specs:
            g = runs.get(spec.name)
            if g is not None and bool(g.attrs.get("complete", False)) \
                    and g.attrs.get("spec_digest") == spec.digest:
                done.add(spec.name)
    return done


def write_run(path, run_set: RunSet, result: dict) -> None:
    """Write one run's result (``record.run_one``) as ``/runs/<name>`` and flush it to disk."""
    spec = RunSpec.from_dict(json.loads(result["spec"]))
    with open_run_set(path, run_set) as f:
        runs = f.require_group("runs")
        if spec.name in runs:
            del runs[spec.name]  # a half-written group from a killed ensemble, or an old spec
        g = runs.create_group(spec.name)
        sc = spec.scene
        g.attrs.update(dict(
            spec=spec.to_json(), spec_digest=spec.digest, scene=json.dumps(sc, sort_keys=True),
            label=spec.label, seed=int(sc["seed"]), p0=float(sc["p0"]), zeta=float(sc["zeta"]),
            nx=int(sc["nx"]), ny=int(sc["ny"]), t_end=float(spec.t_end),
            status=result["status"], error=result["error"] or "",
            wall_s=float(result["wall_s"]), steps=int(result["steps"]),
            steps_per_s=float(result["steps_per_s"]), resumed_from=int(result["resumed_from"]),
            host=str(result.get("host", "")), complete=False))
        rec = g.create_group("records")
        rec.attrs["description"] = "time series, one row per record time"
        for name, data in result["records"].items():
            units, desc = RECORDS[name]
            ds = _dataset(rec, name, data, units, desc)
            if name == "defect_counts":
                ds.attrs["charges"] = CHARGES
            if name == "side_fraction":
                ds.attrs["n"] = np.arange(N_SIDES_MAX + 1)
        snaps = g.create_group("snapshots")
        snaps.attrs["description"] = "the whole tissue at a few times; group name = step"
        for step, snap in sorted(result["snapshots"].items()):
            sg = snaps.create_group(str(step))
            sg.attrs["time"] = float(snap["time"])
            sg.attrs["step"] = int(step)
            sg.attrs["box"] = np.asarray(snap["box"], float)
            for name, (units, desc) in SNAPSHOT_FIELDS.items():
                _dataset(sg, name, snap[name], units, desc)
        profs = g.create_group("profiles")
        profs.attrs["description"] = "profiles around +1 defects; group name = step"
        for step, prof in sorted(result["profiles"].items()):
            pg = profs.create_group(str(step))
            pg.attrs["time"] = float(prof["time"])
            pg.attrs["step"] = int(step)
            pg.attrs["n_defects"] = int(prof["n_defects"])
            pg.attrs["dr"] = float(spec.profile_dr)
            for name, (units, desc) in PROFILE_FIELDS.items():
                _dataset(pg, name, prof[name], units, desc, chunk=False)
        g.attrs["complete"] = True
        f.flush()


# --------------------------------------------------------------------------- reading
class RunData:
    """One stored run, read into memory: ``attrs``, ``scene``, ``records`` {name: array},
    ``snapshot_steps``, ``profile_steps``; ``snapshot(step)`` and ``profile(step)`` read those."""

    def __init__(self, path, name, group):
        self.path = path
        self.name = name
        self.attrs = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in group.attrs.items()}
        self.scene = json.loads(self.attrs["scene"])
        self.label = self.attrs["label"]
        self.records = {k: group["records"][k][()] for k in group["records"]}
        self.snapshot_steps = sorted(int(k) for k in group["snapshots"])
        self.profile_steps = sorted(int(k) for k in group["profiles"])

    def _read(self, kind, step):
        import h5py

        with h5py.File(self.path, "r") as f:
            g = f["runs"][self.name][kind][str(step)]
            out = {k: g[k][()] for k in g}
            out.update({k: g.attrs[k] for k in g.attrs})
        return out

    def snapshot(self, step) -> dict:
        return self._read("snapshots", step)

    def profile(self, step) -> dict:
        return self._read("profiles", step)


def read_runs(path, status=("complete", "failed")) -> list:
    """Every finished run of the file, in name order, as ``RunData``."""
    import h5py

    out = []
    with h5py.File(path, "r") as f:
        for name in sorted(f["runs"]):
            g = f["runs"][name]
            if not bool(g.attrs.get("complete", False)):
                continue
            if g.attrs.get("status") not in status:
                continue
            out.append(RunData(path, name, g))
    return out


def file_meta(path) -> dict:
    import h5py

    with h5py.File(path, "r") as f:
        meta = json.loads(f.attrs.get("meta", "{}"))
        meta.update(kind=f.attrs.get("kind"), run_set=f.attrs.get("run_set"),
                    description=f.attrs.get("description"))
    return meta


def by_label(runs) -> dict:
    """{label: [RunData, ...]} in first-seen order."""
    out = {}
    for r in runs:
        out.setdefault(r.label, []).append(r)
    return out
