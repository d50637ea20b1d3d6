"""Run states of ``reproduce`` on disk: plain ``.npz`` arrays, checksummed, never pickled.

A run state is what a run needs to continue: the simulation (the bytes of its own checkpoint,
``Simulation.save``, which ``vertex_env.io`` validates again on load), the MSD recorder's arrays
(``MSDRecorder.state``), and what the run recorded since it started or was last extended
(records, snapshots, profiles). Two kinds are written in the same format:

* mid-run checkpoints, ``<file>.checkpoints/<run>.ckpt.npz``, every ``--checkpoint-every``
  seconds of a long run, deleted once the run is stored in the HDF5 file;
* end states, ``<file>.states/<run>@<step>.npz``, kept after a run, from which ``--resume`` with
  a larger end time continues it.

Loading reads with ``allow_pickle=False`` (so a file from a shared folder can hold data only,
never code) and refuses, with ``io.CheckpointError``, any file whose format tag, version or
SHA-256 checksum of all its arrays does not match. A file of another run (another spec
identity) is valid but not used; the caller decides.
"""
from __future__ import annotations

import io as _bytes_io
import json
import os
import tempfile
from pathlib import Path

import numpy as np

from ..io import CheckpointError, array_digest

FORMAT = "vertex_env-reproduce-state"
VERSION = 1


def _json_bytes(obj) -> np.ndarray:
    return np.frombuffer(json.dumps(obj, sort_keys=True).encode(), dtype=np.uint8)


def _stack(rows: list) -> dict:
    if not rows:
        return {}
    return {k: np.array([r[k] for r in rows]) for k in rows[0]}


def _unstack(columns: dict, n: int) -> list:
    return [{k: (v[i] if v.ndim > 1 else v[i].item()) for k, v in columns.items()}
            for i in range(n)]


def sim_bytes(sim) -> bytes:
    """The simulator's own checkpoint of ``sim`` as bytes."""
    with tempfile.TemporaryDirectory() as tmp:
        return sim.save(Path(tmp) / "sim.npz").read_bytes()


def sim_from_bytes(data: bytes):
    """A ``Simulation`` from ``sim_bytes`` output (validated by ``vertex_env.io``)."""
    from ..simulation import Simulation

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "sim.npz"
        path.write_bytes(bytes(data))
        return Simulation.load(path)


def encode(*, spec, sim, msd, rows=(), snaps=None, profs=None, start_step=0, wall_s=0.0,
           cpu_s=0.0) -> bytes:
    """The run state as the bytes of one ``.npz`` file (see the module docstring)."""
    from .. import __version__

    arrays = {"sim": np.frombuffer(sim_bytes(sim), dtype=np.uint8)}
    for key, value in msd.state().items():
        arrays[f"msd/{key}"] = np.asarray(value)
    for key, value in _stack(list(rows)).items():
        arrays[f"rec/{key}"] = value
    for kind, items in (("snap", snaps or {}), ("prof", profs or {})):
        for step, fields in items.items():
            for key, value in fields.items():
                arrays[f"{kind}/{int(step)}/{key}"] = np.asarray(value)
    meta = dict(format=FORMAT, version=VERSION, spec=spec.to_dict(), identity=spec.identity,
                digest=spec.digest, steps=int(sim.steps), start_step=int(start_step),
                n_rows=len(rows), wall_s=float(wall_s), cpu_s=float(cpu_s),
                vertex_env_version=__version__)
    arrays["meta"] = _json_bytes(meta)
    arrays["checksum"] = np.frombuffer(array_digest(arrays).encode(), dtype=np.uint8)
    buf = _bytes_io.BytesIO()
    np.savez_compressed(buf, **arrays)
    return buf.getvalue()


def write(path, data: bytes) -> Path:
    """Write state bytes to ``path`` atomically (a kill leaves the old file or the new one)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    return path


def read_arrays(source, where: str = "run state") -> tuple:
    """(meta, arrays) of a state file or bytes, after checking format, version and checksum.

    Raises ``io.CheckpointError`` naming ``where`` (the path, if ``source`` is one) for a file
    that is truncated, tampered with, of another format or version.
    """
    if isinstance(source, (str, os.PathLike)):
        where = str(source)
        if not Path(source).exists():
            raise CheckpointError(f"{where}: no such run state")
        opened = source
    else:
        opened = _bytes_io.BytesIO(bytes(source))
    try:
        with np.load(opened, allow_pickle=False) as data:
            arrays = {name: data[name] for name in data.files}
    except Exception as exc:  # zipfile and numpy raise many kinds on damaged files
        raise CheckpointError(f"{where}: not a readable run state (truncated, corrupted, or "
                              f"holding objects that would need pickle): {exc}") from exc
    if "meta" not in arrays or "checksum" not in arrays:
        raise CheckpointError(f"{where}: not a vertex_env run state (no metadata)")
    try:
        meta = json.loads(arrays["meta"].tobytes().decode())
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise CheckpointError(f"{where}: corrupted metadata") from exc
    if meta.get("format") != FORMAT:
        raise CheckpointError(f"{where}: not a vertex_env run state (format "
                              f"{meta.get('format')!r})")
    if meta.get("version") != VERSION:
        raise CheckpointError(f"{where}: run state version {meta.get('version')} but this "
                              f"vertex_env reads version {VERSION}; delete it to start afresh")
    stored = arrays.pop("checksum").tobytes().decode(errors="replace")
    if array_digest(arrays) != stored:
        raise CheckpointError(f"{where}: checksum mismatch: the file was altered or is "
                              "corrupted; delete it to start the run afresh")
    return meta, arrays


def decode(source, where: str = "run state") -> dict:
    """The run state of a file or bytes: ``meta``, ``sim``, ``msd`` (an ``MSDRecorder``),
    ``rows`` [record dicts], ``snaps`` and ``profs`` {step: {field: array}}."""
    from ..observables import MSDRecorder

    meta, arrays = read_arrays(source, where)
    sim = sim_from_bytes(arrays["sim"].tobytes())
    if sim.steps != meta["steps"]:
        raise CheckpointError(f"{where}: the simulation is at step {sim.steps}, the metadata "
                              f"says {meta['steps']}")
    msd = MSDRecorder.from_state({k[4:]: v for k, v in arrays.items() if k.startswith("msd/")})
    rec = {k[4:]: v for k, v in arrays.items() if k.startswith("rec/")}
    rows = _unstack(rec, int(meta["n_rows"])) if rec else []
    nested = {"snap": {}, "prof": {}}
    for name, value in arrays.items():
        kind, _, rest = name.partition("/")
        if kind in nested:
            step, _, key = rest.partition("/")
            value = value.item() if value.ndim == 0 and value.dtype.names is None else value
            nested[kind].setdefault(int(step), {})[key] = value
    return dict(meta=meta, sim=sim, msd=msd, rows=rows, snaps=nested["snap"],
                profs=nested["prof"])
