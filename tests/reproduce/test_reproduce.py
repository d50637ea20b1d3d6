"""The reproduction pipeline on tiny ensembles: Dask local cluster, HDF5 records, resume,
extension to a later end time, figures, the claims table, the command line (also over TLS).
8x8 tissues, t <= 5: seconds once compiled."""
import json
from pathlib import Path

import numpy as np
import pytest

h5py = pytest.importorskip("h5py")
pytest.importorskip("distributed")

import vertex_env  # noqa: E402
from vertex_env import cli  # noqa: E402
from vertex_env.reproduce import analysis, figures, record, spec, store  # noqa: E402
from vertex_env.reproduce.claims import write_claims  # noqa: E402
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
    return spec.part_set("tiny", "dynamics", SETS)


@pytest.fixture(scope="module")
def full_file(client, tiny, tmp_path_factory):
    path = tmp_path_factory.mktemp("full") / "dynamics.h5"
    summary = run_ensemble(tiny, path, client, resume=False, progress=False)
    assert sorted(summary["ran"]) == sorted(r.name for r in tiny.runs)
    assert not summary["errors"] and not summary["extended"]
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


def _assert_same_data(a_path, b_path):
    a, b = _all_datasets(a_path), _all_datasets(b_path)
    assert a.keys() == b.keys()
    for key in a:
        assert a[key].dtype == b[key].dtype and a[key].tobytes() == b[key].tobytes(), key


def test_tiny_ensemble_writes_a_self_describing_hdf5(full_file, tiny):
    with h5py.File(full_file, "r") as f:
        assert f.attrs["format"] == "vertex_env-reproduce" and f.attrs["format_version"] == 2
        assert "Units" in f.attrs["README"] and f.attrs["kind"] == "dynamics"
        names = sorted(f["runs"])
        assert names == sorted(r.name for r in tiny.runs)
        for name in names:
            g = f["runs"][name]
            assert g.attrs["complete"] and g.attrs["status"] == "complete"
            assert g.attrs["cpu_s"] > 0 and json.loads(g.attrs["extended_from"]) == []
            scene = vertex_env.Scene.from_dict(json.loads(g.attrs["scene"]))
            assert (scene.nx, scene.ny) == (8, 8)
            rec = g["records"]
            t = rec["time"][:]
            assert t[0] == 0.0 and t[-1] == pytest.approx(5.0) and np.all(np.diff(t) > 0)
            assert sorted(rec) == sorted(record.RECORDS)
            for key in record.RECORDS:
                assert rec[key].shape[0] == len(t)
                assert rec[key].attrs["units"] and rec[key].attrs["description"]
            assert rec["msd"][0] == 0.0 and np.all(rec["msd"][1:] > 0)
            assert np.allclose(rec["side_fraction"][:].sum(axis=1), 1.0)
            assert np.all((rec["order_kappa"][:] >= 0) & (rec["order_kappa"][:] <= 1))
            count, undone = rec["t1_count"][:], rec["t1_undone"][:]
            assert np.all(np.diff(count) >= 0) and np.all(undone <= count)
            assert list(rec["defect_counts"].attrs["charges"]) == list(record.CHARGES)
            assert len(g["snapshots"]) == 0 and len(g["profiles"]) == 0
    states = store.states_dir_for(full_file)
    assert sorted(p.name for p in states.iterdir()) == sorted(f"{r.name}@500.npz"
                                                              for r in tiny.runs)


def test_runs_are_handed_out_as_threads_free_up(client, tiny, tmp_path, monkeypatch):
    """No more runs in flight than the cluster has threads (two here, four runs): handed all
    at once, the scheduler once queued every run of a part on one of two workers."""
    in_flight, peak = set(), [0]
    submit = client.submit

    def counting_submit(*args, **kwargs):
        fut = submit(*args, **kwargs)
        in_flight.intersection_update(f for f in in_flight if not f.done())
        in_flight.add(fut)
        peak[0] = max(peak[0], len(in_flight))
        return fut

    monkeypatch.setattr(client, "submit", counting_submit)
    path = tmp_path / "dynamics.h5"
    summary = run_ensemble(tiny, path, client, resume=False, progress=False)
    assert sorted(summary["ran"]) == sorted(r.name for r in tiny.runs) and len(tiny.runs) == 4
    assert peak[0] == 2


def test_resume_skips_finished_runs_and_leaves_the_file_alone(full_file, client, tiny):
    before = _all_datasets(full_file)
    summary = run_ensemble(tiny, full_file, client, resume=True, progress=False)
    assert summary["ran"] == [] and sorted(summary["skipped"]) == sorted(r.name for r in tiny.runs)
    after = _all_datasets(full_file)
    assert before.keys() == after.keys()
    for key in before:
        assert before[key].tobytes() == after[key].tobytes(), key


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
    _assert_same_data(full_file, path)


def test_a_larger_end_time_extends_the_stored_runs(full_file, client, tmp_path):
    """Runs to t = 2, then --resume to t = 5: the same bytes as runs straight to t = 5."""
    path = tmp_path / "dynamics.h5"
    short = spec.part_set("tiny", "dynamics", SETS, t_end=2.0)
    run_ensemble(short, path, client, resume=False, progress=False)
    with h5py.File(path, "r") as f:
        assert {float(g.attrs["t_end"]) for g in f["runs"].values()} == {2.0}
    longer = spec.part_set("tiny", "dynamics", SETS)
    summary = run_ensemble(longer, path, client, resume=True, progress=False)
    assert sorted(summary["extended"]) == sorted(r.name for r in longer.runs)
    assert summary["redone"] == {} and not summary["errors"]
    _assert_same_data(full_file, path)
    with h5py.File(path, "r") as f:
        g = f["runs"][longer.runs[0].name]
        assert json.loads(g.attrs["extended_from"]) == [2.0] and g.attrs["steps"] == 500
        assert "pending" not in f
    states = store.states_dir_for(path)
    assert sorted(p.name for p in states.iterdir()) == sorted(f"{r.name}@500.npz"
                                                              for r in longer.runs)


def test_a_missing_end_state_redoes_the_run_with_the_same_result(full_file, client, tmp_path):
    path = tmp_path / "dynamics.h5"
    short = spec.part_set("tiny", "dynamics", SETS, t_end=2.0)
    run_ensemble(short, path, client, resume=False, progress=False)
    victim = short.runs[1].name
    (store.states_dir_for(path) / f"{victim}@200.npz").unlink()
    summary = run_ensemble(spec.part_set("tiny", "dynamics", SETS), path, client, resume=True,
                           progress=False)
    assert list(summary["redone"]) == [victim] and victim not in summary["extended"]
    _assert_same_data(full_file, path)


def test_a_tampered_end_state_is_refused_not_used(client, tmp_path):
    path = tmp_path / "snapshots.h5"
    short = spec.part_set("tiny", "snapshots", t_end=2.0)
    run_ensemble(short, path, client, resume=False, progress=False)
    state_file = store.states_dir_for(path) / f"{short.runs[0].name}@200.npz"
    raw = bytearray(state_file.read_bytes())
    raw[len(raw) // 2] ^= 0x01
    state_file.write_bytes(bytes(raw))
    summary = run_ensemble(spec.part_set("tiny", "snapshots"), path, client, resume=True,
                           progress=False)
    assert summary["ran"] == [] and "CheckpointError" in summary["errors"][short.runs[0].name]
    with h5py.File(path, "r") as f:  # the stored run is untouched
        assert float(f["runs"][short.runs[0].name].attrs["t_end"]) == 2.0


def test_an_interrupted_extension_is_recovered(full_file, client, tmp_path):
    """A kill between writing the extended group and moving it leaves it under /pending."""
    path = tmp_path / "dynamics.h5"
    names = [r.name for r in spec.part_set("tiny", "dynamics", SETS).runs]
    run_ensemble(spec.part_set("tiny", "dynamics", SETS), path, client, resume=False,
                 progress=False)
    with h5py.File(path, "a") as f:
        f.require_group("pending")
        f.move(f"runs/{names[0]}", f"pending/{names[0]}")
    assert store.recover(path) == [names[0]]
    _assert_same_data(full_file, path)


def test_older_format_is_refused(tmp_path):
    path = tmp_path / "old.h5"
    with h5py.File(path, "w") as f:
        f.attrs["format"] = "vertex_env-reproduce"
        f.attrs["format_version"] = 1
        f.require_group("runs")
    with pytest.raises(store.StoreError, match="format version 1"):
        store.read_runs(path)


def _png(path):
    data = Path(path).read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 2000, path


def test_phase_diagram_and_claims_from_stored_data(full_file, client, tmp_path):
    zc = spec.part_set("tiny", "zetac")
    zc_path = tmp_path / "zetac.h5"
    run_ensemble(zc, zc_path, client, resume=False, progress=False)
    scan = analysis.zetac_scan(zc_path)
    assert scan["non_hex"].shape == (2, 3) and list(scan["zeta"]) == [0.0, -0.3, -0.6]
    assert not scan["any_t1"][:, 0].any()  # zeta = 0: passive, no T1 in t = 3
    assert scan["any_t1"][:, 2].all()
    assert np.all(scan["zeta_c"][-1] < 0) and np.all(scan["zeta_c_lo"][-1] >= -0.6)
    _png(figures.phase(zc_path, tmp_path / "phase.png"))
    text = write_claims({"dynamics": full_file, "zetac": zc_path},
                        tmp_path / "claims.md").read_text()
    lines = {row.split(" | ")[0].lstrip("| "): row for row in text.splitlines()
             if row.startswith("| ") and "---" not in row}
    assert "sanity check" in lines["Above a threshold \u03b6_c < 0 cells stay six-sided"]
    assert "reproduction" in lines["\\|\u03b6_c\\| decreases as p0 grows"]
    assert all(row.count(" | ") == 5 for row in lines.values())  # pipes in cells escaped
    vortex = next(v for k, v in lines.items() if "long-lived +1 vortex" in k)
    # the tiny runs end at t = 5, so no +1 defect counts: vortices are counted from t = 300
    assert "(records t >= 300): 0 of 0" in vortex and "8x8, 2 runs a set, t = 5" in vortex
    runs = store.read_runs(full_file)
    assert sum(int(np.sum(r.records["n_vortex"])) for r in runs) > 0


def test_cli_reproduce_tiny_on_a_given_scheduler(tmp_path, client):
    out = tmp_path / "cli"
    address = client.scheduler.address
    args = ["reproduce", "--tiny", "--out", str(out), "--scheduler", address, "--no-progress"]
    code = cli.main(args + ["--only", "dynamics,snapshots", "--no-figures",
                            "--sets", "A=3.2:-0.18,B=3.6:-0.3"])
    assert code == 0 and (out / "dynamics.h5").exists() and (out / "snapshots.h5").exists()
    report = json.loads((out / "report.json").read_text())
    assert len(report["parts"]["dynamics"]["ran"]) == 4
    assert len(report["parts"]["snapshots"]["ran"]) == 1
    code = cli.main(args + ["--resume", "--only", "dynamics", "--no-figures",
                            "--sets", "A=3.2:-0.18,B=3.6:-0.3"])
    assert code == 0
    assert json.loads((out / "report.json").read_text())["parts"]["dynamics"]["ran"] == []
    assert cli.main(args + ["--only", "fig"]) == 2  # --only names parts, not figures
    assert cli.main(args + ["--t-end", "2.5"]) == 2  # off the tracking grid
    assert cli.main(args + ["--tls-cert", "x.pem"]) == 2  # the TLS files go together
    # the figures come from the stored files alone: nothing is run again
    assert cli.main(["reproduce", "--tiny", "--out", str(out), "--figures-only"]) == 0
    report = json.loads((out / "report.json").read_text())
    assert report["parts"] == {}
    assert sorted(report["figures"]) == ["fig1b", "fig1c", "fig2", "fig3"]
    for path in report["figures"].values():
        _png(path)
    captions = (out / "figures" / "captions.md").read_text()
    assert "core-hours" in captions and f"--only snapshots --out {out}" in captions
    assert (out / "claims.md").exists()
    # the default sets are A, B and C: the stored dynamics (A and B) is a part half done
    assert cli.main(["reproduce", "--tiny", "--out", str(out), "--figures-only",
                     "--complete-only"]) == 0
    report = json.loads((out / "report.json").read_text())
    assert "fig2" not in report["figures"] and "fig1b" in report["figures"]
    assert cli.main(["reproduce", "--tiny", "--out", str(out), "--figures-only",
                     "--complete-only", "--sets", "A=3.2:-0.18,B=3.6:-0.3"]) == 0
    assert "fig2" in json.loads((out / "report.json").read_text())["figures"]


def test_cli_estimate_counts_what_is_left(tmp_path, capsys, client):
    out = tmp_path / "est"
    assert cli.main(["reproduce", "--paper", "--estimate", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    rows = {line.split()[0]: line for line in text.splitlines()}
    assert set(rows) == set(spec.PARTS) | {"total"}
    assert "30 runs to do" in rows["dynamics"] and "20 runs to do" in rows["profiles"]
    hours = float(rows["dynamics"].split("runs to do (0 stored),")[1].split()[0])
    assert hours == pytest.approx(spec.part_set("paper", "dynamics").core_seconds() / 3600,
                                  rel=1e-3)
    assert 30 * 4e6 / 9585 / 3600 < hours < 1.06 * 30 * 4e6 / 9585 / 3600
    # with the tiny dynamics stored to t = 2, extending to t = 5 costs what is left of it
    assert cli.main(["reproduce", "--tiny", "--only", "dynamics", "--t-end", "2",
                     "--out", str(out), "--scheduler", client.scheduler.address,
                     "--no-progress", "--no-figures"]) == 0
    capsys.readouterr()
    assert cli.main(["reproduce", "--tiny", "--only", "dynamics", "--resume", "--estimate",
                     "--out", str(out)]) == 0
    line = capsys.readouterr().out.splitlines()[0]
    assert "6 runs to do (0 stored)" in line
    left = spec.part_set("tiny", "dynamics").core_seconds({r.name: 200 for r in
                                                          spec.part_set("tiny", "dynamics").runs})
    full = spec.part_set("tiny", "dynamics").core_seconds()
    assert float(line.split(",")[1].split()[0]) == pytest.approx(left / 3600, rel=1e-3)
    assert left < 0.7 * full


def _write_pem(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def test_cli_over_tls_with_client_certificates(tmp_path):
    """A TLS scheduler accepts the run with the certificates and refuses it without."""
    from distributed import LocalCluster
    from distributed.security import Security

    sec = Security.temporary()  # a throw-away CA and certificate, in memory
    ca = _write_pem(tmp_path, "ca.pem", sec.tls_ca_file)
    cert = _write_pem(tmp_path, "cert.pem", sec.tls_client_cert)
    key = _write_pem(tmp_path, "key.pem", sec.tls_client_key)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, protocol="tls",
                      security=sec, dashboard_address=None) as cluster:
        address = cluster.scheduler_address
        assert address.startswith("tls://")
        out = tmp_path / "tls"
        code = cli.main(["reproduce", "--tiny", "--only", "snapshots", "--out", str(out),
                         "--scheduler", address, "--tls-ca-file", ca, "--tls-cert", cert,
                         "--tls-key", key, "--no-progress", "--no-figures"])
        assert code == 0 and (out / "snapshots.h5").exists()
        from distributed import Client

        with pytest.raises(TypeError, match="TLS"):
            Client(address, timeout="3s")  # no certificate: no connection


def test_store_waits_for_another_processs_lock(tmp_path):
    """A finished run's write was once lost because ``--estimate`` held the file: opening waits
    for another process's HDF5 lock, and says so when it gives up."""
    import subprocess
    import sys
    import time

    path = tmp_path / "part.h5"
    store.h5open(path, "a").close()
    hold = subprocess.Popen([sys.executable, "-c", (
        "import sys, time, h5py; f = h5py.File(sys.argv[1], 'a'); print('held', flush=True); "
        "time.sleep(1.5); f.close()"), str(path)], stdout=subprocess.PIPE, text=True)
    assert hold.stdout.readline().strip() == "held"
    with pytest.raises(store.StoreError, match="locked by another process"):
        store.h5open(path, "a", wait=0.2)
    start = time.monotonic()
    with store.h5open(path, "a") as f:  # waits for the holder to close, then opens
        f.attrs["written"] = 1
    assert time.monotonic() - start > 0.3
    hold.wait(timeout=30)
    with store.h5open(path) as f:
        assert f.attrs["written"] == 1


def _strong(t_end, x_crossings=None, **scene):
    """8x8, p0 = 3.2, seed 1: at zeta = -0.8 (X) cells cross themselves; at zeta = -0.5 (Y)
    none to t = 30. ``x_crossings``: X's own policy (the default repair's contact undoes its
    crossings: 182 contacts to t = 30)."""
    runs = tuple(spec.make_run(label, 1, nx=8, ny=8, p0=3.2, zeta=zeta, t_end=t_end,
                               per_decade=6, **scene, **extra)
                 for label, zeta, extra in (
                     ("X", -0.8, {} if x_crossings is None else {"crossings": x_crossings}),
                     ("Y", -0.5, {})))
    return spec.RunSet("dynamics", "dynamics", runs)


def test_a_run_that_stops_on_a_crossing_is_stored_as_stopped(client, tmp_path):
    """Under the run's own policy (here "raise", which leaves every crossing), a crossing stops
    the run: stored with status "failed", how far it got (steps, its last record) and why
    (error); counted in the captions; done for --resume, also to a later end time, while the
    other run extends."""
    path = tmp_path / "stopped.h5"
    first = run_ensemble(_strong(30.0, "raise"), path, client, resume=False, progress=False)
    assert first["failed"] == ["X_s1"] and not first["errors"]
    with h5py.File(path, "r") as f:
        x, y = f["runs/X_s1"], f["runs/Y_s1"]
        assert json.loads(x.attrs["scene"])["crossings"] == "raise"
        assert json.loads(y.attrs["scene"])["crossings"] == vertex_env.Scene().crossings
        assert x.attrs["status"] == "failed" and x.attrs["complete"]
        assert x.attrs["steps"] == 1200 and x.attrs["t_end"] == 30.0
        assert x["records/time"][-1] == pytest.approx(12.0)
        assert "step 1200 (t = 12)" in x.attrs["error"] and "crosses itself" in x.attrs["error"]
        assert y.attrs["status"] == "complete" and y["records/time"][-1] == pytest.approx(30.0)
        assert not {"crossed_stretches", "crossed_time", "crossing_grace"} & set(x.attrs)
    assert ("2 runs (1 stopped early on a crossing; 1 under crossings='raise', not the default "
            "'repair') to t = 30;") in figures.caption_line(path)
    again = run_ensemble(_strong(30.0, "raise"), path, client, resume=True, progress=False)
    assert again["ran"] == [] and again["skipped"] == ["X_s1", "Y_s1"]
    longer = run_ensemble(_strong(40.0, "raise"), path, client, resume=True, progress=False)
    assert longer["extended"] == ["Y_s1"] and longer["skipped"] == ["X_s1"]


def _age(path, grace=20.0):
    """Make the stored runs look like the old paper preset's: a spec with a crossing grace
    (stepping under 'allow' while crossed), and the attributes it stored."""
    with h5py.File(path, "r+") as f:
        for g in f["runs"].values():
            old = json.loads(g.attrs["spec"])
            old.update(crossing_grace=grace, while_crossed="allow")
            g.attrs.update(spec=json.dumps(old, sort_keys=True), crossing_grace=grace,
                           crossed_stretches="[[2.0, 1.0]]", crossed_time=1.0)


def test_stored_runs_of_an_older_spec_are_reported_and_replaced(client, tmp_path):
    """A file of the old paper preset (crossings 'collapse' and a grace) reads, and its
    figures say which policy its runs ran under; run again, every run is redone from t = 0
    and the reason names what changed; the file then holds the new runs only."""
    path = tmp_path / "old.h5"
    run_ensemble(_strong(5.0, crossings="collapse"), path, client, resume=False,
                 progress=False)
    _age(path)
    assert [r.spec.scene["crossings"] for r in store.read_runs(path)] == ["collapse"] * 2
    caption = figures.caption_line(path)
    assert "2 under crossings='collapse', not the default 'repair'" in caption
    assert "grace" not in caption and "crossed" not in caption
    new = _strong(5.0)
    why = store.plan(path, new.runs)
    assert {what for what, _ in why.values()} == {"new"}
    reason = why["X_s1"][1]
    assert reason.startswith("stored under another spec (crossing_grace: 20.0 -> none; "
                             "scene.crossings: 'collapse' -> 'repair'; ")
    assert reason.endswith(": redone from t = 0, replacing it")
    summary = run_ensemble(new, path, client, resume=True, progress=False)
    assert sorted(summary["ran"]) == ["X_s1", "Y_s1"] and not summary["extended"]
    assert summary["redone"] == {"X_s1": reason, "Y_s1": why["Y_s1"][1]}
    runs = store.read_runs(path)
    assert [r.attrs["identity"] for r in runs] == [s.identity for s in new.runs]
    assert not any("crossed_stretches" in r.attrs for r in runs)
    assert "crossings=" not in figures.caption_line(path)
    assert store.file_meta(path)["crossings"] == {"repair": 2}


def test_redone_runs_are_reported_once_a_reason():
    from vertex_env.reproduce.cli import _by_reason

    why = {f"A_s{i}": "stored under another spec (x)" for i in range(10)}
    why["B_s0"] = "end state missing"
    assert _by_reason(why) == {"stored under another spec (x)": "10 runs (A_s0 ... A_s9)",
                               "end state missing": "B_s0"}
