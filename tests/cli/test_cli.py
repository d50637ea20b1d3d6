"""The command line and the tissue plot, run in-process (no re-compilation in a subprocess)."""
import json

import numpy as np
import pytest

import vertex_env
from vertex_env import cli
from vertex_env.plotting import cell_polygons, plot_tissue, save_tissue_figure


def _png(path):
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", f"{path} is not a PNG"
    assert len(data) > 1000


def test_run_writes_checkpoint_pictures_and_summary(tmp_path, capsys):
    out = tmp_path / "run"
    code = cli.main(["run", "--nx", "8", "--ny", "8", "--t", "1", "--seed", "3", "--out", str(out),
                     "--no-progress"])
    assert code == 0
    for name in ("tissue.png", "energy.png"):
        _png(out / name)
    sim = vertex_env.Simulation.load(out / "checkpoint.npz")
    assert sim.steps == 100 and sim.scene.nx == 8 and sim.scene.seed == 3
    summary = json.loads((out / "summary.json").read_text())
    assert summary["steps"] == 100 and summary["failed"] is None
    assert summary["energy"]["total"] == pytest.approx(sim.energy().total)
    rows = np.loadtxt(out / "energy.csv", delimiter=",", skiprows=1)
    assert rows[0, 0] == 0.0 and rows[-1, 0] == pytest.approx(1.0)
    printed = capsys.readouterr().out
    assert "steps/s" in printed and "T1 events" in printed and "final energy" in printed


def test_run_passive_effects_and_bad_flags(tmp_path, capsys):
    out = tmp_path / "passive"
    assert cli.main(["run", "--nx", "8", "--ny", "8", "--t", "0.5", "--effects", "area,perimeter",
                     "--out", str(out), "--no-progress"]) == 0
    assert vertex_env.Simulation.load(out / "checkpoint.npz").scene.effects == ("area", "perimeter")
    assert cli.main(["run", "--nx", "8", "--ny", "7", "--t", "0.1", "--out", str(out),
                     "--no-progress"]) == 2
    assert "ny must be even" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        cli.main(["run", "--effects", "area,nonsense"])


def test_run_marks_defects(tmp_path, capsys):
    out = tmp_path / "defects"
    assert cli.main(["run", "--nx", "8", "--ny", "8", "--t", "0.5", "--p0", "3.6", "--zeta", "-0.3",
                     "--defects", "--out", str(out), "--no-progress"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert isinstance(summary["defects"], list)
    assert all(d["charge"] != 0 for d in summary["defects"])
    assert "defects" in capsys.readouterr().out
    _png(out / "tissue.png")


def test_bench_prints_a_table(tmp_path, capsys):
    csv_path = tmp_path / "bench.csv"
    code = cli.main(["bench", "--sizes", "8,16", "--repeats", "2", "--seconds", "0.2",
                     "--warmup", "20", "--csv", str(csv_path), "--thread-sizes", "8",
                     "--batch", "1,3", "--batch-size", "6", "--interval", "0.2",
                     "--vector", "2"])
    assert code == 0
    table = capsys.readouterr().out
    assert "| full | 8x8 | 64 | 2 |" in table  # the threads table
    assert "| 6x6 | 3 | 0.2 |" in table  # the batch table
    assert "| vertex_env/Nematic-v1 | 6x6 | 2 |" in table  # the vector-env table
    assert "steps/s (wall)" in table and "steps/s (cpu)" in table and "ns/cell/step" in table
    sizes_table = table.split("\n\n")[0]
    assert sizes_table.count("passive") == 2 and sizes_table.count("full") == 2
    lines = csv_path.read_text().strip().splitlines()
    assert len(lines) == 5 and lines[0].startswith("scene,nx,ny")
    assert cli.main(["bench", "--sizes", "8", "--repeats", "1", "--seconds", "0.1", "--warmup",
                     "10", "--scenes", "full", "--markdown", "--threads", "", "--batch", "",
                     "--vector", ""]) == 0
    assert capsys.readouterr().out.startswith("| scene | size")


@pytest.fixture(scope="module")
def small_sim():
    sim = vertex_env.Simulation(vertex_env.Scene(nx=8, ny=8, p0=3.6, zeta=-0.3, seed=1))
    sim.run(5)
    return sim


def test_polygons_are_the_cells_unwrapped(small_sim):
    verts, sides, centres = cell_polygons(small_sim)
    geom = small_sim.geometry()
    box = small_sim.box
    assert np.all((centres >= 0) & (centres < box))
    for c in range(len(sides)):
        p = verts[c, :sides[c]]
        x, y = p[:, 0], p[:, 1]
        area = 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)
        assert area == pytest.approx(geom.area[c], rel=1e-9)
        assert p.mean(axis=0) == pytest.approx(centres[c], abs=1e-9)


def _shoelace(xy):
    x, y = xy[:, 0], xy[:, 1]
    return 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)


@pytest.mark.parametrize("kwargs", [
    {},
    {"color_by": "area", "show_tensions": True},
    {"color_by": "sides", "defects": [(1.0, 1.0, 1.0), (2.0, 2.5, -1.0)], "zoom": (-2, 3, -2, 3)},
    {"color_by": "shape_index", "show_directors": False, "director_length": 0.4},
])
def test_plot_tissue_returns_a_figure(small_sim, kwargs):
    """The figure's axes hold the cells (every cell, in the whole box), cover the box or the
    zoom window, colour the cells when asked, and draw directors, tensions and defects exactly
    when asked."""
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection, PathCollection, PolyCollection

    fig = plot_tissue(small_sim, **kwargs)
    try:
        ax = fig.axes[0]
        box = small_sim.box
        x0, x1, y0, y1 = kwargs.get("zoom", (0.0, box[0], 0.0, box[1]))
        assert ax.get_xlim() == pytest.approx((x0, x1))
        assert ax.get_ylim() == pytest.approx((y0, y1))
        (cells,) = [c for c in ax.collections if isinstance(c, PolyCollection)]
        polys = [p.vertices for p in cells.get_paths()]
        geom = small_sim.geometry()
        nc = len(geom.area)
        for p in polys:  # every polygon drawn is a cell, and overlaps the window
            assert np.min(np.abs(geom.area - abs(_shoelace(p)))) < 1e-9
            assert p[:, 0].max() > x0 and p[:, 0].min() < x1
            assert p[:, 1].max() > y0 and p[:, 1].min() < y1
        if "zoom" not in kwargs:  # one polygon (at least) per cell: every area is drawn
            assert len(polys) >= nc
            drawn = np.array([abs(_shoelace(p)) for p in polys])
            assert all(np.min(np.abs(drawn - a)) < 1e-9 for a in geom.area)
        values = cells.get_array()
        if "color_by" in kwargs:
            assert values is not None and len(values) == len(polys)
            if kwargs["color_by"] == "sides":
                assert set(np.asarray(values).tolist()) <= set(range(3, 13))
        else:
            assert values is None
        lines = [c for c in ax.collections if isinstance(c, LineCollection)]
        tensions = [c for c in lines if c.get_array() is not None]
        directors = [c for c in lines if c.get_array() is None]
        assert len(tensions) == int(kwargs.get("show_tensions", False))
        if tensions:
            alive = int(np.count_nonzero(np.asarray(small_sim.tissue.junction_alive) == 1))
            assert len(tensions[0].get_segments()) >= alive
        assert len(directors) == int(kwargs.get("show_directors", True))
        if directors:
            segs = np.array(directors[0].get_segments())
            length = np.hypot(*(segs[:, 1] - segs[:, 0]).T)
            assert len(segs) > 0 and np.all(length <= 1.0 + 1e-12)  # elongation, capped at 1
        marks = [c for c in ax.collections if isinstance(c, PathCollection)]
        expected = [(x, y) for x, y, _ in kwargs.get("defects", [])]
        drawn = sorted(tuple(map(float, xy)) for m in marks for xy in m.get_offsets())
        assert np.array(drawn).reshape(-1, 2) == pytest.approx(np.array(sorted(expected))
                                                               .reshape(-1, 2))
    finally:
        plt.close(fig)


def test_plot_tissue_per_cell_array_and_errors(small_sim, tmp_path):
    nc = len(small_sim.tissue.cell_he)
    path = save_tissue_figure(small_sim, tmp_path / "t.png", color_by=np.arange(nc))
    _png(path)
    with pytest.raises(ValueError):
        plot_tissue(small_sim, color_by=np.arange(nc - 1))
    with pytest.raises(ValueError):
        plot_tissue(small_sim, color_by="volume")
