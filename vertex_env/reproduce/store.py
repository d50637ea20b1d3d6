"""The HDF5 file of a run set: layout, writing (one run at a time), extending, reading.

Layout (every dataset has ``units`` and ``description`` attributes; ``DESCRIPTION`` below is
also stored in the root attribute ``README``)::

    /                         attrs: format, format_version, README, run_set, kind,
                                     description, preset, meta (JSON), vertex_env_version
    /runs/<name>/             one seeded run; attrs: spec (JSON), spec_digest, identity, scene
                              (JSON), label, seed, p0, zeta, nx, ny, t_end, extended_from (JSON
                              list of earlier end times), undo_window, status ("complete" |
                              "failed"), error, complete (bool, written last), wall_s, cpu_s,
                              steps (how far it got; a run stopped on an instability stops
                              short of t_end, with status "failed" and the reason in
                              error), steps_per_s, resumed_from, host
    /runs/<name>/records/     time series at log-spaced times (plus t = 0), one row per record
                              (``record.RECORDS``)
    /runs/<name>/snapshots/<step>/   the whole tissue at a few times (attrs time, box)
    /runs/<name>/profiles/<step>/    profiles around +1 defects (attrs time, n_defects, dr, r_max)

Beside the file, ``<file>.states/<name>@<step>.npz`` holds the end state of every run (the
simulation and the MSD recorder, ``state``), from which a larger end time continues it.

Only the process that drives the ensemble writes, one run at a time, opening and closing the
file around each run, so a killed ensemble loses only the runs in progress. A run counts as
done when its group has ``complete = True`` and the same spec identity, and reaches at least
the end time asked for (or stopped on an instability). An extended run is written whole under
``/pending/<name>`` and then moved over the old group, so a kill in between leaves either one
complete (``recover`` finishes the move).
"""
from __future__ import annotations

import json
import os
import time
from pathlib import Path

import numpy as np

from .record import CHARGES, DERIVED, N_SIDES_MAX, PROFILE_FIELDS, RECORDS, SNAPSHOT_FIELDS
from .spec import RunSet, RunSpec, differences

FORMAT = "vertex_env-reproduce"
FORMAT_VERSION = 2

DESCRIPTION = """\
vertex_env reproduction data: seeded runs of the shape-tension vertex model (Rozman, Sknepnek,
Yeomans, PRL 2023; the model as simulated: docs/model.md of vertex_env), one HDF5 group per run
under /runs. Units: lengths sqrt(A0), areas A0, times eta/(K_A A0), energies K_A A0^2. Each run
group has the attribute 'scene' (JSON of every model parameter, vertex_env.Scene.to_dict()),
'spec' (JSON: end time, record grid, snapshot and profile steps), 'label' (the parameter point:
runs of one label differ only in their seed), 'status' ('complete' or 'failed', with 'error'),
'complete' (True once every dataset of the run is written), 'cpu_s' (CPU seconds it cost).
records/: time series, one row per record time (log-spaced, plus t = 0); datasets are 1-D over
records except defect_counts (n_rec, 8) whose columns are the charges in its attribute 'charges',
and side_fraction (n_rec, 13) whose columns are n = 0..12 sides.
snapshots/<step>/: the tissue at that step (vertex positions, cells as CSR index lists, junctions
with tensions, per-cell centre, area, perimeter, sides, director angle, elongation, defects).
profiles/<step>/: means around +1 defects binned by distance r (edges r_edges), the raw sums that
pool exactly over runs, and the sums of every defect alone (for error bars over defects).
Every dataset carries 'units' and 'description' attributes. Read with plain h5py, e.g.
  f = h5py.File(path); g = f['runs'][name]; t = g['records/time'][:]; S = g['records/S'][:]
"""

_CHUNK_ROWS = 4096  # rows a chunk: a whole record series, or a slab of a snapshot


class StoreError(ValueError):
    """A file that is not a reproduce file of this version, or a run that cannot be merged."""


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


def _check_format(f, path):
    fmt = f.attrs.get("format")
    if fmt is None:
        return
    if fmt != FORMAT:
        raise StoreError(f"{path}: not a vertex_env reproduce file (format {fmt!r})")
    version = int(f.attrs.get("format_version", 0))
    if version != FORMAT_VERSION:
        raise StoreError(f"{path}: format version {version}, this vertex_env reads "
                         f"{FORMAT_VERSION}; rerun the part into a new folder")


LOCK_WAIT_S = 120.0  # how long an open waits for another process's lock on the file


def h5open(path, mode="r", wait=None):
    """``h5py.File(path, mode)``, waiting while another process holds the file's HDF5 lock (a
    ``reproduce --estimate`` or a figure drawn while the ensemble writes): the ensemble's write
    of a finished run once failed on it and the run was lost. Gives up after ``wait`` seconds
    (``LOCK_WAIT_S``) with an error that says so."""
    import h5py

    wait = LOCK_WAIT_S if wait is None else float(wait)
    start, pause = time.monotonic(), 0.05
    while True:
        try:
            return h5py.File(path, mode)
        except BlockingIOError as exc:
            if time.monotonic() - start >= wait:
                raise StoreError(f"{path}: locked by another process for {wait:.0f} s "
                                 f"(another reproduce, or a reader)") from exc
            time.sleep(pause)
            pause = min(2 * pause, 2.0)


def open_run_set(path, run_set: RunSet | None = None, mode="a"):
    """Open (creating with root attributes if new) the HDF5 file of a run set."""
    f = h5open(path, mode)
    try:
        _check_format(f, path)
    except StoreError:
        f.close()
        raise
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
    elif run_set is not None:
        f.attrs["description"] = run_set.description
        f.attrs["meta"] = json.dumps(run_set.meta)  # the end time may have grown
    return f


def recover(path) -> list:
    """Finish moves of extended runs that a kill interrupted; returns the names moved."""
    import h5py

    if not os.path.exists(path):
        return []
    moved = []
    with open_run_set(path) as f:
        pending = f.get("pending")
        if pending is None:
            return []
        for name in list(pending):
            if bool(pending[name].attrs.get("complete", False)):
                if name in f["runs"]:
                    del f["runs"][name]
                f.move(f"pending/{name}", f"runs/{name}")
                moved.append(name)
            else:
                del pending[name]
        del f["pending"]
        f.flush()
    del h5py
    return moved


def states_dir_for(path) -> Path:
    path = Path(path)
    return path.with_name(path.name + ".states")


def end_state_path(states_dir, name: str, steps: int) -> Path:
    return Path(states_dir) / f"{name}@{int(steps)}.npz"


def stored(path) -> dict:
    """{name: attrs} of every complete run in the file."""
    if not os.path.exists(path):
        return {}
    out = {}
    with h5open(path, "r") as f:
        _check_format(f, path)
        for name, g in f.get("runs", {}).items():
            if bool(g.attrs.get("complete", False)):
                out[name] = {k: (v.decode() if isinstance(v, bytes) else v)
                             for k, v in g.attrs.items()}
    return out


def plan(path, specs, states_dir=None) -> dict:
    """What each spec needs: {name: ("done" | "new" | "extend", detail)}.

    "done": stored with the same identity, at or past its end time (or failed on the way).
    "extend": stored with the same identity, shorter; detail = the end-state path to continue
    from. "new": not stored, stored under another spec, or its end state is missing (detail
    says which, and for another spec what differs: ``other_spec``); the run is done from
    t = 0 and replaces the stored one when it is written.
    """
    have = stored(path)
    states_dir = Path(states_dir) if states_dir else states_dir_for(path)
    out = {}
    for spec in specs:
        a = have.get(spec.name)
        if a is None:
            out[spec.name] = ("new", "not stored")
        elif a.get("identity") != spec.identity:
            out[spec.name] = ("new", other_spec(a, spec))
        elif a.get("status") == "failed" or int(a["steps"]) >= spec.n_steps:
            out[spec.name] = ("done", f"stored to t = {float(a['t_end']):g}")
        else:
            state = end_state_path(states_dir, spec.name, int(a["steps"]))
            if state.exists():
                out[spec.name] = ("extend", state)
            else:
                out[spec.name] = ("new", f"stored to t = {float(a['t_end']):g} but its end "
                                         f"state {state} is missing: redone from t = 0")
    return out


def other_spec(attrs, spec) -> str:
    """Why a stored run (its attributes) is not ``spec``'s: what differs in its spec."""
    try:
        changed = differences(json.loads(attrs["spec"]), spec)
    except (KeyError, TypeError, ValueError):
        changed = []
    shown = "; ".join(changed[:4]) + ("; ..." if len(changed) > 4 else "")
    return ("stored under another spec" + (f" ({shown})" if shown else "")
            + ": redone from t = 0, replacing it")


def _derive(records: dict) -> dict:
    records = {k: v for k, v in records.items() if k not in DERIVED}
    if "t1_count" in records and len(records["t1_count"]):
        c = np.asarray(records["t1_count"], float)
        t = np.asarray(records["time"], float)
        rate = np.full(len(c), np.nan)
        with np.errstate(invalid="ignore", divide="ignore"):
            rate[1:] = np.diff(c) / np.diff(t)
        records["t1_rate"] = rate
    return records


def _read_group(g) -> dict:
    return {k: g[k][()] for k in g}


def _write_group(parent, name, result, spec, attrs, old=None):
    """Write a run group ``parent/name`` from ``result`` (and the stored ``old`` group it
    extends, whose rows on the new record grid and snapshots / profiles it keeps)."""
    g = parent.create_group(name)
    g.attrs.update(attrs)
    g.attrs["complete"] = False
    records = dict(result["records"])
    if old is not None:
        keep_steps = set(spec.record_steps.tolist())
        previous = _read_group(old["records"])
        keep = np.array([int(s) in keep_steps and int(s) <= result["start_step"]
                         for s in previous["step"]], bool)
        merged = {}
        for key in RECORDS:
            if key in DERIVED:
                continue
            parts = [previous[key][keep]] if key in previous else []
            if key in records and len(records[key]):
                parts.append(np.asarray(records[key]))
            if parts:
                merged[key] = np.concatenate(parts)
        records = merged
    records = _derive(records)
    rec = g.create_group("records")
    rec.attrs["description"] = "time series, one row per record time"
    for key in RECORDS:
        if key not in records:
            continue
        units, desc = RECORDS[key]
        ds = _dataset(rec, key, records[key], units, desc)
        if key == "defect_counts":
            ds.attrs["charges"] = CHARGES
        if key == "side_fraction":
            ds.attrs["n"] = np.arange(N_SIDES_MAX + 1)
    for kind, fields, items in (("snapshots", SNAPSHOT_FIELDS, result["snapshots"]),
                                ("profiles", PROFILE_FIELDS, result["profiles"])):
        grp = g.create_group(kind)
        grp.attrs["description"] = ("the whole tissue at a few times; group name = step"
                                    if kind == "snapshots" else
                                    "profiles around +1 defects; group name = step")
        if old is not None:
            for step in old[kind]:
                if int(step) not in items:
                    old.file.copy(old[kind][step], grp, name=step)
        for step, item in sorted(items.items()):
            sg = grp.create_group(str(step))
            sg.attrs["time"] = float(item["time"])
            sg.attrs["step"] = int(step)
            if kind == "snapshots":
                sg.attrs["box"] = np.asarray(item["box"], float)
            else:
                sg.attrs["n_defects"] = int(item["n_defects"])
                sg.attrs["dr"] = float(spec.profile_dr)
                sg.attrs["r_max"] = float(item["r_max"])
            for key, (units, desc) in fields.items():
                _dataset(sg, key, item[key], units, desc, chunk=kind == "snapshots")
    g.attrs["complete"] = True
    return g


def write_run(path, run_set: RunSet, result: dict, states_dir=None) -> None:
    """Write one run's result (``record.run_one``) as ``/runs/<name>``, extending the stored
    run when the result continues one, keep its end state, and flush."""
    spec = RunSpec.from_dict(json.loads(result["spec"]))
    states_dir = Path(states_dir) if states_dir else states_dir_for(path)
    state_file = end_state_path(states_dir, spec.name, result["steps"])
    from . import state as run_state

    run_state.write(state_file, result["end_state"])  # first: a kill then loses nothing
    sc = spec.scene
    with open_run_set(path, run_set) as f:
        runs = f.require_group("runs")
        old = runs.get(spec.name)
        extending = result["start_step"] > 0
        if extending:
            if old is None or old.attrs.get("identity") != spec.identity \
                    or int(old.attrs["steps"]) != result["start_step"]:
                raise StoreError(f"{path}: {spec.name} continues a run stored to step "
                                 f"{result['start_step']}, which the file does not hold")
        before = dict(old.attrs) if (extending and old is not None) else {}
        attrs = dict(
            spec=spec.to_json(), spec_digest=spec.digest, identity=spec.identity,
            scene=json.dumps(sc, sort_keys=True), label=spec.label, seed=int(sc["seed"]),
            p0=float(sc["p0"]), zeta=float(sc["zeta"]), nx=int(sc["nx"]), ny=int(sc["ny"]),
            t_end=float(spec.t_end), undo_window=float(spec.undo_window),
            extended_from=json.dumps(json.loads(before.get("extended_from", "[]"))
                                     + ([float(before["t_end"])] if extending else [])),
            status=result["status"], error=result["error"] or "",
            wall_s=float(result["wall_s"]) + float(before.get("wall_s", 0.0)),
            cpu_s=float(result["cpu_s"]) + float(before.get("cpu_s", 0.0)),
            steps=int(result["steps"]), steps_per_s=float(result["steps_per_s"]),
            resumed_from=int(result["resumed_from"]), host=str(result.get("host", "")))
        if extending:
            pending = f.require_group("pending")
            if spec.name in pending:
                del pending[spec.name]
            _write_group(pending, spec.name, result, spec, attrs, old=old)
            f.flush()
            del runs[spec.name]
            f.move(f"pending/{spec.name}", f"runs/{spec.name}")
            del f["pending"]
        else:
            if old is not None:
                del runs[spec.name]  # a half-written group from a killed ensemble, or an old spec
            _write_group(runs, spec.name, result, spec, attrs)
        f.flush()
    for other in states_dir.glob(f"{spec.name}@*.npz"):
        if other != state_file:
            other.unlink()


# --------------------------------------------------------------------------- reading
class RunData:
    """One stored run, read into memory: ``attrs``, ``scene``, ``spec``, ``records``
    {name: array}, ``snapshot_steps``, ``profile_steps``; ``snapshot(step)`` and
    ``profile(step)`` read those."""

    def __init__(self, path, name, group):
        self.path = path
        self.name = name
        self.attrs = {k: (v.decode() if isinstance(v, bytes) else v)
                      for k, v in group.attrs.items()}
        self.scene = json.loads(self.attrs["scene"])
        self.spec = RunSpec.from_dict(json.loads(self.attrs["spec"]))
        self.label = self.attrs["label"]
        self.records = {k: group["records"][k][()] for k in group["records"]}
        self.snapshot_steps = sorted(int(k) for k in group["snapshots"])
        self.profile_steps = sorted(int(k) for k in group["profiles"])

    def _read(self, kind, step):
        with h5open(self.path, "r") as f:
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
    out = []
    with h5open(path, "r") as f:
        _check_format(f, path)
        if "format" not in f.attrs:
            raise StoreError(f"{path}: not a vertex_env reproduce file")
        for name in sorted(f["runs"]):
            g = f["runs"][name]
            if not bool(g.attrs.get("complete", False)):
                continue
            if g.attrs.get("status") not in status:
                continue
            out.append(RunData(path, name, g))
    return out


def file_meta(path) -> dict:
    with h5open(path, "r") as f:
        _check_format(f, path)
        meta = json.loads(f.attrs.get("meta", "{}"))
        meta.update(kind=f.attrs.get("kind"), run_set=f.attrs.get("run_set"),
                    description=f.attrs.get("description"))
        runs = [g for g in f.get("runs", {}).values() if bool(g.attrs.get("complete", False))]
        meta["cpu_s"] = float(sum(float(g.attrs.get("cpu_s", 0.0)) for g in runs))
        meta["n_runs"] = len(runs)
        # finished, but stopped before their end time (a crossing the T1 rule did not undo)
        meta["n_stopped"] = sum(str(g.attrs.get("status", "")) == "failed" for g in runs)
        # {policy: runs}: the scene's crossing policy each run ran under
        meta["crossings"] = {}
        for g in runs:
            policy = str(json.loads(g.attrs.get("scene", "{}")).get("crossings", "?"))
            meta["crossings"][policy] = meta["crossings"].get(policy, 0) + 1
        ends = [float(g.attrs["t_end"]) for g in runs]
        meta["t_end_stored"] = (min(ends), max(ends)) if ends else (np.nan, np.nan)
    return meta


def by_label(runs) -> dict:
    """{label: [RunData, ...]} in first-seen order."""
    out = {}
    for r in runs:
        out.setdefault(r.label, []).append(r)
    return out
