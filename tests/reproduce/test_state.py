"""Run states of ``reproduce`` (checkpoints and end states): plain npz, checksummed, versioned;
a tampered, other-version or pickle-bearing file is refused and never runs code; resuming and
extending are bit-identical to a run straight through."""
import io
import json
import zipfile

import numpy as np
import pytest

from vertex_env.io import CheckpointError, array_digest
from vertex_env.reproduce import record, spec, state

RUN = spec.make_run("A", 0, nx=8, ny=8, p0=3.6, zeta=-0.3, t_end=5.0, snapshot_times=(2.0, 5.0),
                    profile_times=(4.0,))


@pytest.fixture(scope="module")
def whole():
    return record.run_one(RUN)


def _rewrite(data: bytes, change) -> bytes:
    """The npz ``data`` with its arrays passed through ``change(arrays)`` (no new checksum)."""
    with np.load(io.BytesIO(data), allow_pickle=False) as f:
        arrays = {k: f[k] for k in f.files}
    change(arrays)
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


def _same(a, b):
    for key, value in a["records"].items():
        assert value.tobytes() == b["records"][key].tobytes(), key
    for kind in ("snapshots", "profiles"):
        assert sorted(a[kind]) == sorted(b[kind])
        for step, fields in a[kind].items():
            for key, value in fields.items():
                assert np.asarray(value).tobytes() == np.asarray(b[kind][step][key]).tobytes(), key


def test_checkpointed_run_continues_bit_identically(whole, tmp_path):
    cut = record.run_one(RUN, checkpoint_dir=tmp_path, checkpoint_every=0, stop_after_step=250)
    path = record.checkpoint_path(tmp_path, RUN)
    assert cut["status"] == "interrupted" and path.exists()
    meta, arrays = state.read_arrays(path)
    assert meta["steps"] == 261 and meta["identity"] == RUN.identity  # the first look past 250
    assert not any(a.dtype == object for a in arrays.values())
    resumed = record.run_one(RUN, checkpoint_dir=tmp_path, checkpoint_every=0)
    assert resumed["status"] == "complete" and resumed["resumed_from"] == 261
    _same(whole, resumed)


def test_extending_an_end_state_equals_a_run_straight_through(whole):
    short = record.run_one(RUN.with_t_end(3.0))
    assert sorted(short["snapshots"]) == [200] and short["profiles"] == {}
    longer = record.run_one(RUN, start=short["end_state"])
    assert longer["start_step"] == 300 and longer["records"]["step"][0] > 300
    keep = np.isin(whole["records"]["step"], longer["records"]["step"])
    assert np.all(whole["records"]["step"][~keep] <= 300)  # those the short run recorded
    for key, value in whole["records"].items():
        assert value[keep].tobytes() == longer["records"][key].tobytes(), key
    for step in (500,):
        for key in record.SNAPSHOT_FIELDS:
            assert np.asarray(whole["snapshots"][step][key]).tobytes() == \
                np.asarray(longer["snapshots"][step][key]).tobytes(), key
    for key in record.PROFILE_FIELDS:
        assert np.asarray(whole["profiles"][400][key]).tobytes() == \
            np.asarray(longer["profiles"][400][key]).tobytes(), key
    with pytest.raises(ValueError, match="another run"):
        record.run_one(spec.make_run("A", 1, nx=8, ny=8, p0=3.6, zeta=-0.3, t_end=5.0),
                       start=short["end_state"])


def test_a_tampered_state_is_refused(whole, tmp_path):
    data = whole["end_state"]
    state.decode(data)  # the genuine one loads

    def nudge(arrays):
        arrays["msd/unwrapped"] = arrays["msd/unwrapped"] + 1e-9

    with pytest.raises(CheckpointError, match="checksum"):
        state.decode(_rewrite(data, nudge))
    raw = bytearray(data)
    raw[len(raw) // 2] ^= 0xFF  # a flipped byte inside the compressed arrays
    with pytest.raises(CheckpointError):
        state.decode(bytes(raw))
    with pytest.raises(CheckpointError, match="no such"):
        state.decode(tmp_path / "missing.npz")


def test_another_version_or_format_is_refused(whole):
    def bump(version=None, fmt=None):
        def change(arrays):
            meta = json.loads(arrays["meta"].tobytes().decode())
            if version is not None:
                meta["version"] = version
            if fmt is not None:
                meta["format"] = fmt
            arrays["meta"] = np.frombuffer(json.dumps(meta).encode(), np.uint8)
            del arrays["checksum"]
            arrays["checksum"] = np.frombuffer(array_digest(arrays).encode(), np.uint8)
        return change

    with pytest.raises(CheckpointError, match="version 2"):
        state.decode(_rewrite(whole["end_state"], bump(version=2)))
    with pytest.raises(CheckpointError, match="format"):
        state.decode(_rewrite(whole["end_state"], bump(fmt="something-else")))


class _Payload:
    """Unpickling this would create a file: proof that loading a state runs no code."""

    marker = None

    def __reduce__(self):
        return (open, (str(self.marker), "w"))


def test_loading_never_unpickles(tmp_path):
    _Payload.marker = tmp_path / "pwned"
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:  # an npz whose array would need pickle
        arr = io.BytesIO()
        np.save(arr, np.array([_Payload()], dtype=object), allow_pickle=True)
        z.writestr("sim.npy", arr.getvalue())
    path = tmp_path / "evil.ckpt.npz"
    path.write_bytes(buf.getvalue())
    with pytest.raises(CheckpointError, match="pickle"):
        state.read_arrays(path)
    assert not _Payload.marker.exists()


def test_run_refuses_a_damaged_checkpoint_and_ignores_another_runs(whole, tmp_path):
    path = record.checkpoint_path(tmp_path, RUN)
    other = spec.make_run("A", 1, nx=8, ny=8, p0=3.6, zeta=-0.3, t_end=5.0, name=RUN.name)
    record.run_one(other, checkpoint_dir=tmp_path, checkpoint_every=0, stop_after_step=100)
    assert path.exists()  # a valid checkpoint of another run under this name: not used
    again = record.run_one(RUN, checkpoint_dir=tmp_path, checkpoint_every=1e9)
    assert again["resumed_from"] == 0
    _same(whole, again)
    path.write_bytes(path.read_bytes()[:-100])  # torn
    with pytest.raises(CheckpointError):
        record.run_one(RUN, checkpoint_dir=tmp_path)


def _with_meta(data: bytes, update) -> bytes:
    """The state ``data`` with ``update(meta)`` applied to its metadata, checksummed anew (a
    genuine file of an older version)."""
    def change(arrays):
        meta = json.loads(arrays["meta"].tobytes().decode())
        update(meta)
        arrays["meta"] = np.frombuffer(json.dumps(meta, sort_keys=True).encode(), np.uint8)
        del arrays["checksum"]
        arrays["checksum"] = np.frombuffer(array_digest(arrays).encode(), np.uint8)
    return _rewrite(data, change)


def test_a_state_with_an_older_versions_crossing_metadata_reads(whole, tmp_path):
    """States written under the old crossing grace carried ``crossings`` (its stretches) and a
    spec with ``crossing_grace``/``while_crossed``: those keys are ignored. A checkpoint of this
    run's identity resumes as before; one of the old spec's identity is another run's."""
    cut = record.run_one(RUN, checkpoint_dir=tmp_path, checkpoint_every=0, stop_after_step=250)
    assert cut["status"] == "interrupted"
    path = record.checkpoint_path(tmp_path, RUN)
    legacy = {"since": None, "stretches": [[2.0, 1.0]]}
    path.write_bytes(_with_meta(path.read_bytes(), lambda m: m.update(crossings=legacy)))
    assert state.decode(path)["meta"]["crossings"] == legacy
    resumed = record.run_one(RUN, checkpoint_dir=tmp_path, checkpoint_every=1e9)
    assert resumed["resumed_from"] == 261 and "crossings" not in resumed
    _same(whole, resumed)

    def old_spec(meta):
        meta["spec"].update(crossing_grace=20.0, while_crossed="allow")
        meta["spec"]["scene"]["crossings"] = "collapse"
        meta["identity"] = "0" * 40  # what the old spec's identity was: not this run's
        meta["crossings"] = legacy

    old_state = _with_meta(whole["end_state"], old_spec)
    meta, _ = state.read_arrays(old_state)
    assert spec.RunSpec.from_dict(meta["spec"]).scene["crossings"] == "collapse"  # it reads
    with pytest.raises(ValueError, match="another run"):
        record.run_one(RUN.with_t_end(6.0), start=old_state)
    path.write_bytes(old_state)
    again = record.run_one(RUN, checkpoint_dir=tmp_path, checkpoint_every=1e9)
    assert again["resumed_from"] == 0  # the old spec's checkpoint is not used
    _same(whole, again)
