"""Checkpoints: save/load resumes bit for bit (through T1s and mid-hold); anything but an
intact checkpoint is refused with ``CheckpointError``."""
import hashlib
import json
import zipfile

import numpy as np
import pytest
from helpers import ACTIVE, assert_same_state, degrees, scene, step_until

from vertex_env import CheckpointError, Simulation


def _sim_mid_hold(seed=3, hold_phase=0):
    """8 x 8 active tissue, >= 10 T1s done, stopped ``hold_phase`` steps after a merge."""
    sim = Simulation(scene(8, 8, seed=seed, **ACTIVE))
    def ev_count(s):
        return len(s.t1_events)

    step_until(sim, lambda s: ev_count(s) >= 10, 5000, chunk=50)
    n = ev_count(sim)
    step_until(sim, lambda s: ev_count(s) > n, 5000)  # a merge happened in the last step
    sim.step(hold_phase)
    return sim


@pytest.mark.parametrize("hold_phase", [0, 1, 2])
def test_save_load_mid_hold_resumes_bit_identically(tmp_path, hold_phase):
    sim = _sim_mid_hold(hold_phase=hold_phase)
    held = np.flatnonzero(degrees(sim) == 4)
    assert len(held) > 0
    path = sim.save(tmp_path / "mid.npz")
    back = Simulation.load(path)
    assert back.scene == sim.scene
    assert_same_state(sim, back)
    n_before, t_save = len(sim.t1_events), sim.t
    sim.step(1500)
    back.step(1500)
    assert len(sim.t1_events) > n_before + 10  # T1s after the restart
    # every vertex held at the save is resolved within its hold (plus the step that ends it)
    ev = back.topology_events
    for v in held:
        when = ev[(ev[:, 1] == 2) & (ev[:, 2] == v) & (ev[:, 0] >= t_save), 0]
        assert len(when) and when[0] <= t_save + back.scene.hold + back.scene.dt + 1e-9, v
    assert_same_state(sim, back)
    back.check()


def test_save_load_save_chain(tmp_path):
    """Three restarts along one run equal the uninterrupted run."""
    ref = Simulation(scene(8, 8, seed=4, crossings="allow", **ACTIVE))
    ref.step(2400)
    sim = Simulation(scene(8, 8, seed=4, crossings="allow", **ACTIVE))
    for k in range(3):
        sim.step(800)
        sim = Simulation.load(sim.save(tmp_path / f"part{k}.npz"))
    assert len(ref.t1_events) > 10
    assert_same_state(ref, sim)


def test_save_adds_the_suffix_and_is_atomic(tmp_path):
    sim = Simulation(scene(4, 4))
    path = sim.save(tmp_path / "state")
    assert path.suffix == ".npz" and path.exists()
    assert not list(tmp_path.glob("*.tmp"))
    assert_same_state(sim, Simulation.load(path))


def test_loaded_simulation_keeps_the_t1_history(tmp_path):
    sim = _sim_mid_hold(seed=5)
    back = Simulation.load(sim.save(tmp_path / "h.npz"))
    assert np.array_equal(back.t1_events, sim.t1_events)
    assert len(back.t1_events) >= 11


# ---------------------------------------------------------------------------- bad files
@pytest.fixture(scope="module")
def good_bytes(tmp_path_factory):
    sim = _sim_mid_hold(seed=6)
    path = sim.save(tmp_path_factory.mktemp("ck") / "good.npz")
    return path.read_bytes(), sim


@pytest.mark.parametrize("keep", [0, 1, 100, 0.25, 0.5, 0.9, -1, -22])
def test_truncated_checkpoint_raises(tmp_path, good_bytes, keep):
    data, _ = good_bytes
    n = keep if isinstance(keep, int) and keep >= 0 else (
        len(data) + keep if isinstance(keep, int) else int(keep * len(data)))
    path = tmp_path / "cut.npz"
    path.write_bytes(data[:n])
    with pytest.raises(CheckpointError):
        Simulation.load(path)


def _flip_each(data, tmp_path, offsets):
    """Load the file with one byte flipped, for each offset: yields (offset, outcome)."""
    path = tmp_path / "bad.npz"
    for off in offsets:
        bad = bytearray(data)
        bad[off] ^= 0x5A
        path.write_bytes(bytes(bad))
        try:
            yield off, Simulation.load(path)
        except Exception as exc:  # noqa: BLE001 - sorted by the callers
            yield off, exc


def _offsets(data):
    rng = np.random.default_rng(0)
    return np.unique(np.concatenate([np.arange(0, 120), rng.integers(0, len(data), 120),
                                     np.arange(len(data) - 160, len(data))]))


def test_corrupted_checkpoint_never_loads_a_different_state(tmp_path, good_bytes):
    """Flip bytes all over the file: a load either fails or (a byte the format does not use,
    e.g. a zip timestamp) gives exactly the saved state."""
    data, sim = good_bytes
    refused = 0
    for off, out in _flip_each(data, tmp_path, _offsets(data)):
        if isinstance(out, Exception):
            refused += 1
        else:
            assert_same_state(sim, out)
    assert refused > 0.5 * len(_offsets(data))


def test_corrupted_checkpoint_raises_checkpoint_error(tmp_path, good_bytes):
    """Every refusal is a CheckpointError (zipfile's NotImplementedError for a damaged
    'version needed to extract' and numpy's tokenize.TokenError for a cut .npy header used to
    escape)."""
    data, _ = good_bytes
    other = {}
    for off, out in _flip_each(data, tmp_path, _offsets(data)):
        if isinstance(out, Exception) and not isinstance(out, CheckpointError):
            other.setdefault(type(out).__name__, int(off))
    assert not other, f"non-CheckpointError exceptions (first offset): {other}"


def _central_directory_version_offset(data):
    k = data.find(b"PK\x01\x02")  # first central-directory entry
    assert k > 0
    return k + 6  # 'version needed to extract'


def _npy_header_length_offset(data):
    # the .npy member of the T1 log buffer: large, so numpy parses its header before the zip
    # CRC of the member is ever checked
    k = data.find(b"\x93NUMPY\x01\x00", data.find(b"tissue/events.npy"))
    assert k > 0
    return k + 8  # low byte of the header length


@pytest.mark.parametrize("where", [
    pytest.param(_central_directory_version_offset, id="zip-version-byte"),  # NotImplementedError
    pytest.param(_npy_header_length_offset, id="npy-header-length"),  # tokenize.TokenError
])
def test_specific_corruptions_raise_checkpoint_error(tmp_path, good_bytes, where):
    data, _ = good_bytes
    bad = bytearray(data)
    off = where(data)
    if where is _npy_header_length_offset:
        bad[off] = 0x2C  # the header now ends inside the string 'shape'
    else:
        bad[off] = 0xFF  # 'version needed to extract' 25.5
    path = tmp_path / "bad.npz"
    path.write_bytes(bytes(bad))
    with pytest.raises(CheckpointError):
        Simulation.load(path)


def test_tampered_array_with_valid_zip_raises(tmp_path, good_bytes):
    data, _ = good_bytes
    src = tmp_path / "good.npz"
    src.write_bytes(data)
    with np.load(src) as z:
        arrays = {k: z[k] for k in z.files}
    arrays["tissue/pos"] = arrays["tissue/pos"] + 1e-12
    path = tmp_path / "tampered.npz"
    np.savez(path, **arrays)
    with pytest.raises(CheckpointError, match="checksum"):
        Simulation.load(path)


def _sign(arrays):
    """The checksum of a checkpoint's arrays, written out from the format: SHA-256 over the
    arrays in name order, each as its name, dtype, shape and raw bytes."""
    h = hashlib.sha256()
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(name.encode() + str(a.dtype).encode() + str(a.shape).encode() + a.tobytes())
    return np.frombuffer(h.hexdigest().encode(), np.uint8)


def test_wrong_version_or_format_raises(tmp_path, good_bytes):
    """Files that pass the checksum (re-signed after the change) and differ only in the
    version or the format tag are refused for that reason."""
    data, sim = good_bytes
    src = tmp_path / "good.npz"
    src.write_bytes(data)
    with np.load(src) as z:
        arrays = {k: z[k] for k in z.files if k != "checksum"}
        assert np.array_equal(_sign(arrays), z["checksum"])  # the test signs as the format does
    meta = json.loads(arrays["meta"].tobytes())
    path = tmp_path / "resigned.npz"
    np.savez(path, **arrays, checksum=_sign(arrays))
    assert_same_state(sim, Simulation.load(path))
    for change, message in (({"version": 99}, "version 99"),
                            ({"format": "something-else"}, "format 'something-else'")):
        a = dict(arrays, meta=np.frombuffer(json.dumps(dict(meta, **change)).encode(), np.uint8))
        np.savez(path, **a, checksum=_sign(a))
        with pytest.raises(CheckpointError, match=message):
            Simulation.load(path)


def test_missing_array_with_a_valid_checksum_raises(tmp_path, good_bytes):
    data, _ = good_bytes
    src = tmp_path / "good.npz"
    src.write_bytes(data)
    with np.load(src) as z:
        arrays = {k: z[k] for k in z.files if k not in ("checksum", "tissue/tension")}
    path = tmp_path / "short.npz"
    np.savez(path, **arrays, checksum=_sign(arrays))
    with pytest.raises(CheckpointError, match="missing arrays.*tension"):
        Simulation.load(path)


@pytest.mark.parametrize("kind", ["missing", "text", "empty", "other_npz", "empty_zip"])
def test_not_a_checkpoint_raises(tmp_path, kind):
    path = tmp_path / f"{kind}.npz"
    if kind == "text":
        path.write_text("hello, I am not a checkpoint\n")
    elif kind == "empty":
        path.write_bytes(b"")
    elif kind == "other_npz":
        np.savez(path, x=np.arange(3))
    elif kind == "empty_zip":
        with zipfile.ZipFile(path, "w"):
            pass
    with pytest.raises(CheckpointError):
        Simulation.load(path)
