"""Checkpoints: every array of a simulation in one ``.npz`` file, written atomically.

A checkpoint holds a format tag and version, the scene as JSON, every ``Tissue`` array, the T1
history and a SHA-256 of all of it. Reading checks all of these and raises ``CheckpointError``
rather than return a half-read state. Arrays are stored as raw bytes, so a resumed run is
bit-identical to one that never stopped.

This module knows scenes and tissues only (``Simulation.save`` / ``Simulation.load`` build on
it), so it sits below ``simulation`` in the import graph.
"""
from __future__ import annotations

import hashlib
import json
import os
from collections import namedtuple
from pathlib import Path

import numpy as np

from .mesh.halfedge import TISSUE_FIELDS, Tissue
from .scene import Scene

FORMAT = "vertex_env-checkpoint"
VERSION = 2
# version 1: written when a step began with its T1 phase (now it ends with it); still read, and
# ``Simulation.load`` runs the pending T1 phase once
READABLE_VERSIONS = (1, 2)


Checkpoint = namedtuple("Checkpoint", ["scene", "tissue", "events", "version"])
Checkpoint.__doc__ = """What a checkpoint holds: the ``Scene``, the ``Tissue`` arrays, the topology
history (rows of ``mesh.halfedge.EVENT_COLUMNS``) and the format version it was written in."""


class CheckpointError(ValueError):
    """A checkpoint file is truncated, corrupted, of another version, or not a checkpoint."""


def array_digest(arrays: dict) -> str:
    """SHA-256 over the names, dtypes, shapes and bytes of ``arrays`` (in name order): the
    checksum of every file this package writes without pickle."""
    h = hashlib.sha256()
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(name.encode())
        h.update(str(a.dtype).encode())
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def write_checkpoint(path, scene: Scene, tissue: Tissue, events) -> Path:
    """Write a checkpoint atomically (a temporary file, fsync, rename); ``.npz`` is appended to
    a path without that suffix. Returns the path written."""
    path = Path(path)
    if path.suffix != ".npz":
        path = path.with_suffix(path.suffix + ".npz") if path.suffix else path.with_suffix(".npz")
    arrays = {f"tissue/{name}": getattr(tissue, name) for name in TISSUE_FIELDS}
    arrays["events"] = events
    meta = {"format": FORMAT, "version": VERSION, "scene": scene.to_dict()}
    arrays["meta"] = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
    arrays["checksum"] = np.frombuffer(array_digest(arrays).encode(), dtype=np.uint8)
    tmp = path.with_name(path.name + ".tmp")
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(tmp, "wb") as f:
        np.savez(f, **arrays)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    return path


def read_checkpoint(path) -> Checkpoint:
    """The scene, tissue and history of a checkpoint; ``CheckpointError`` for anything but an
    intact checkpoint of this format and version."""
    path = Path(path)
    if not path.exists():
        raise CheckpointError(f"{path}: no such checkpoint")
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {name: data[name] for name in data.files}
    except Exception as exc:  # zipfile and numpy raise many kinds on damaged files
        raise CheckpointError(
            f"{path}: not a readable checkpoint (truncated or corrupted): {exc}") from exc
    if "meta" not in arrays or "checksum" not in arrays:
        raise CheckpointError(f"{path}: not a vertex_env checkpoint (no metadata)")
    try:
        meta = json.loads(arrays["meta"].tobytes().decode())
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise CheckpointError(f"{path}: corrupted metadata") from exc
    if not isinstance(meta, dict):
        raise CheckpointError(f"{path}: corrupted metadata (not a JSON object)")
    if meta.get("format") != FORMAT:
        raise CheckpointError(
            f"{path}: not a vertex_env checkpoint (format {meta.get('format')!r})")
    if meta.get("version") not in READABLE_VERSIONS:
        raise CheckpointError(f"{path}: checkpoint version {meta.get('version')} but this "
                              f"vertex_env reads versions {READABLE_VERSIONS}")
    stored = arrays.pop("checksum").tobytes().decode(errors="replace")
    if array_digest(arrays) != stored:
        raise CheckpointError(f"{path}: checksum mismatch: the file is corrupted")
    missing = [f"tissue/{n}" for n in TISSUE_FIELDS if f"tissue/{n}" not in arrays]
    missing += [] if "events" in arrays else ["events"]
    if missing:
        raise CheckpointError(f"{path}: missing arrays {missing}")
    scene = Scene.from_dict(meta["scene"])
    tissue = Tissue(*(np.array(arrays[f"tissue/{n}"]) for n in TISSUE_FIELDS))
    return Checkpoint(scene, tissue, np.array(arrays["events"]), int(meta["version"]))
