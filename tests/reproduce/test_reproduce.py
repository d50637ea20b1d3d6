"""The reproduction pipeline on a tiny ensemble: Dask local cluster, HDF5 records, resume,
checkpoints, figures and the claims table. 8x8 tissues, t = 5: seconds once compiled."""
import json
from pathlib import Path

import numpy as np
import pytest

h5py = pytest.importorskip("h5py")
pytest.importorskip("distributed")

import vertex_env  # noqa: E402
from vertex_env import cli  # noqa: E402
from vertex_env.reproduce import analysis, figures, record, spec, store  # noqa: E402
from vertex_env.reproduce.ensemble import ensemble_client, run_ensemble, warm_up  # noqa: E402

SETS = [("A", 3.2, -0.18), ("B", 3.6, -0.3)]


@pytest.fixture(scope="module")
def client():
    warm_up()  # compile here once; the workers then load numba's cache
    with ensemble_client(n_workers=2) as c:
        yield c


@pytest.fixture(scope="module")
def tiny():
    """The tiny dynamics run set: 2 parameter sets x 2 seeds, 8x8 cells, t = 5."""
    return spec.dynamics_set(spec.PRESETS["tiny"], SETS)


@pytest.fixture(scope="module")
def full_file(client, tiny, tmp_path_factory):
    path = tmp_path_factory.mktemp("full") / "dynamics.h5"
    summary = run_ensemble(tiny, path, client, resume=False, progress=False)
    assert sorted(summary["ran"]) == sorted(r.name for r in tiny.runs)
    assert not summary["errors"]
    return path


def _all_datasets(path):
    """{path inside the file: array} of every dataset, read with plain h5py."""
    out = {}
    with h5py.File(path, "r") as f:
        def visit(name, obj):
            if isinstance(obj, h5py.Dataset):
                out[name] = obj[()]
        f.visititems(visit)
    return out


def test_tiny_ensemble_writes_a_self_describing_hdf5(full_file, tiny):
    with h5py.File(full_file, "r") as f:
        assert f.attrs["format"] == "vertex_env-reproduce"
        assert "Units" in f.attrs["README"] and f.attrs["kind"] == "dynamics"
        names = sorted(f["runs"])
        assert names == sorted(r.name for r in tiny.runs)
        for name in names:
            g = f["runs"][name]
            assert g.attrs["complete"] and g.attrs["status"] == "complete"
            scene = vertex_env.Scene.from_dict(json.loads(g.attrs["scene"]))
            assert (scene.nx, scene.ny) == (8, 8)
            rec = g["records"]
            t = rec["time"][:]
            assert t[0] == 0.0 and t[-1] == pytest.approx(5.0) and np.all(np.diff(t) > 0)
            for key in record.RECORDS:
                ds = rec[key]
                assert ds.shape[0] == len(t)
                assert ds.attrs["units"] and ds.attrs["description"]
            assert rec["msd"][0] == 0.0 and np.all(rec["msd"][1:] > 0)
            assert np.allclose(rec["side_fraction"][:].sum(axis=1), 1.0)
            assert np.allclose(rec["e_total"], rec["e_vm"][:] + rec["line_tension"][:])
            assert list(rec["defect_counts"].attrs["charges"]) == list(record.CHARGES)
            snaps = g["snapshots"]
            assert sorted(int(s) for s in snaps) == [200, 500]
            snap = snaps["500"]
            nc = len(snap["cell_offsets"]) - 1
            assert nc == 64 and snap["cell_area"].shape == (nc,)
            assert np.sum(snap["cell_area"][:]) == pytest.approx(np.prod(snap.attrs["box"]))
            for key in record.SNAPSHOT_FIELDS:
                assert snap[key].attrs["units"] is not None
            if g.attrs["label"] == "A":  # the first set pools the profiles (tiny, like quick)
                prof = g["profiles"]["500"]
                assert prof["junction_moments"].shape[1] == 6
            else:
                assert len(g["profiles"]) == 0


def test_resume_skips_finished_runs(full_file, client, tiny):
    before = _all_datasets(full_file)
    summary = run_ensemble(tiny, full_file, client, resume=True, progress=False)
    assert summary["ran"] == [] and sorted(summary["skipped"]) == sorted(r.name for r in tiny.runs)
    after = _all_datasets(full_file)
    assert before.keys() == after.keys()


def test_killed_then_resumed_gives_the_same_data(full_file, client, tiny, tmp_path):
    path = tmp_path / "dynamics.h5"
    first = [tiny.runs[0].name, tiny.runs[3].name]
    part = run_ensemble(tiny, path, client, resume=False, progress=False, names=first)
    assert sorted(part["ran"]) == sorted(first)
    # a half-written group (as a kill during the write leaves it) is redone, not trusted
    with h5py.File(path, "a") as f:
        g = f["runs"].create_group(tiny.runs[1].name)
        g.attrs["complete"] = False
    rest = run_ensemble(tiny, path, client, resume=True, progress=False)
    assert sorted(rest["ran"]) == sorted(r.name for r in tiny.runs if r.name not in first)
    a, b = _all_datasets(full_file), _all_datasets(path)
    assert a.keys() == b.keys()
    for key in a:
        assert a[key].tobytes() == b[key].tobytes(), key


def test_checkpointed_run_continues_bit_identically(tiny, tmp_path):
    run = tiny.runs[2]
    whole = record.run_one(run)
    cut = record.run_one(run, checkpoint_dir=tmp_path, checkpoint_every=0, stop_after_step=250)
    assert cut["status"] == "interrupted" and record.checkpoint_path(tmp_path, run).exists()
    resumed = record.run_one(run, checkpoint_dir=tmp_path, checkpoint_every=0)
    assert resumed["status"] == "complete" and resumed["resumed_from"] >= 250
    for key, value in whole["records"].items():
        assert value.tobytes() == resumed["records"][key].tobytes(), key
    for step, snap in whole["snapshots"].items():
        for key in record.SNAPSHOT_FIELDS:
            assert np.asarray(snap[key]).tobytes() == np.asarray(
                resumed["snapshots"][step][key]).tobytes(), key


def test_pooled_correlation_matches_the_observables(full_file):
    """C_phi,gamma from the stored junction moments equals observables.DefectProfiles'."""
    runs = [r for r in store.read_runs(full_file) if r.profile_steps]
    for r in runs:
        p = r.profile(r.profile_steps[0])
        mine = analysis.correlation_from_moments(p["junction_moments"])
        assert np.allclose(mine, p["C_phi_gamma"], equal_nan=True, atol=1e-9)
        assert np.array_equal(p["junction_moments"][:, 0], p["junction_counts"])


def _png(path):
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 2000, path


def test_phase_diagram_and_claims_from_stored_data(full_file, client, tmp_path):
    phase = spec.phase_set(spec.PRESETS["tiny"])
    phase_path = tmp_path / "phase.h5"
    run_ensemble(phase, phase_path, client, resume=False, progress=False)
    grid = analysis.phase_grid(phase_path)
    assert grid["non_hex"].shape == (2, 2) and grid["zeta"][0] == 0.0
    _png(figures.phase(phase_path, tmp_path / "phase.png"))
    from vertex_env.reproduce.claims import write_claims

    text = write_claims({"dynamics": full_file, "phase": phase_path},
                        tmp_path / "claims.md").read_text()
    assert "| claim (paper) |" in text and "3.81" in text and "\u03b6_c" in text


def test_cli_reproduce_tiny_on_a_given_scheduler(tmp_path, client):
    out = tmp_path / "cli"
    address = client.scheduler.address
    code = cli.main(["reproduce", "--tiny", "--out", str(out), "--scheduler", address,
                     "--only", "dynamics", "--no-progress", "--no-figures",
                     "--sets", "A=3.2:-0.18,B=3.6:-0.3"])
    assert code == 0
    assert (out / "dynamics.h5").exists()
    report = json.loads((out / "report.json").read_text())
    assert len(report["parts"]["dynamics"]["ran"]) == 4
    code = cli.main(["reproduce", "--tiny", "--out", str(out), "--scheduler", address, "--resume",
                     "--only", "dynamics", "--no-progress", "--no-figures",
                     "--sets", "A=3.2:-0.18,B=3.6:-0.3"])
    assert code == 0
    report = json.loads((out / "report.json").read_text())
    assert report["parts"]["dynamics"]["ran"] == []
    code = cli.main(["reproduce", "--tiny", "--out", str(out), "--figures-only", "--only", "fig"])
    assert code == 2  # --only names parts, not figures
    # the figures come from the stored file alone: nothing is run again
    assert cli.main(["reproduce", "--tiny", "--out", str(out), "--figures-only"]) == 0
    report = json.loads((out / "report.json").read_text())
    assert report["parts"] == {}
    assert sorted(report["figures"]) == ["fig1b", "fig1c", "fig2", "fig3", "fig4", "fig5b"]
    for path in report["figures"].values():
        _png(Path(path))
    assert (out / "claims.md").exists()
    assert cli.main(["reproduce", "--tiny", "--only", "nonsense", "--out", str(out)]) == 2
