"""Builders: the hexagonal lattice, ``Simulation.from_cells`` on valid tilings, and the clear
``InvalidTilingError`` (naming the cell or vertex at fault) on bad ones."""
import math
import re

import numpy as np
import pytest
from helpers import brick_tiling, collapse_edge, degrees, min_image, sides

from vertex_env import InvalidTilingError, Scene, Simulation
from vertex_env.mesh.build import HEX_SIDE, hexagonal_lattice

SCENE = Scene(nx=4, ny=4)


def _lattice(nx=4, ny=4):
    V, C, box = hexagonal_lattice(nx, ny)
    return V, [list(c) for c in C], box


# ---------------------------------------------------------------------------- valid input
@pytest.mark.parametrize("nx,ny", [(4, 4), (5, 6), (8, 8)])
def test_hexagonal_lattice_cells_have_unit_area(nx, ny):
    V, C, box = hexagonal_lattice(nx, ny)
    assert box == pytest.approx([nx * math.sqrt(3) * HEX_SIDE, ny * 1.5 * HEX_SIDE], rel=1e-15)
    assert box[0] * box[1] == pytest.approx(nx * ny, rel=1e-12)
    assert len(C) == nx * ny and len(V) == 2 * nx * ny
    sim = Simulation.from_cells(V, C, box, SCENE)
    sim.check()
    g = sim.geometry()
    assert np.allclose(g.area, 1.0, atol=1e-12)
    assert np.allclose(g.perimeter, 6 * HEX_SIDE, atol=1e-12)
    assert np.all(sides(sim) == 6)
    assert np.all(degrees(sim) == 3)
    assert np.allclose(g.length, HEX_SIDE, atol=1e-12)


def test_cells_come_back_counter_clockwise_as_given():
    V, C, box = _lattice()
    sim = Simulation.from_cells(V, C, box, SCENE)
    for given, got in zip(C, sim.cells()):
        k = list(got).index(given[0])  # same cyclic order (any starting vertex)
        assert list(np.roll(got, -k)) == given
    assert np.allclose(sim.vertices, np.mod(V, box))


def test_vertices_given_in_any_periodic_image():
    V, C, box = _lattice()
    rng = np.random.default_rng(0)
    shifted = V + rng.integers(-2, 3, size=V.shape) * box
    a = Simulation.from_cells(V, C, box, SCENE)
    b = Simulation.from_cells(shifted, C, box, SCENE)
    b.check()
    assert np.allclose(a.vertices, b.vertices, atol=1e-12)
    assert np.allclose(a.geometry().area, b.geometry().area, atol=1e-12)


def test_perturbed_lattice_of_the_scene_is_seeded():
    a = Simulation(Scene(nx=6, ny=6, seed=7))
    b = Simulation(Scene(nx=6, ny=6, seed=7))
    c = Simulation(Scene(nx=6, ny=6, seed=8))
    assert np.array_equal(a.tissue.pos, b.tissue.pos)
    assert not np.array_equal(a.tissue.pos, c.tissue.pos)
    V, C, box = hexagonal_lattice(6, 6)
    d = min_image(a.tissue.pos - V, box)
    r = np.linalg.norm(d, axis=1)
    assert r.max() <= 0.1 + 1e-12 and r.max() > 0.05  # dr ~ U[0, 0.1]
    a.check()
    assert np.all(a.tensions == 0.0)


def test_a_brick_wall_is_a_valid_tiling():
    V, C, box = brick_tiling([(0.0, 0.5), (0.25, 0.75)] * 2, 1.0, 0.25)
    sim = Simulation.from_cells(V, C, box, SCENE)
    sim.check()
    assert sorted(sides(sim)) == [6] * 8
    assert np.sum(sim.geometry().area) == pytest.approx(1.0, rel=1e-12)


def test_a_tiling_with_a_four_fold_vertex_is_accepted_and_held():
    V, C, box = _lattice()
    V1, C1, a = collapse_edge(V, C, box, 0, 5)
    sim = Simulation.from_cells(V1, C1, box, SCENE)
    sim.check()
    assert degrees(sim)[a] == 4


def test_a_four_fold_vertex_from_input_is_resolved_after_the_hold():
    V, C, box = _lattice()
    V1, C1, a = collapse_edge(V, C, box, 0, 5)
    sim = Simulation.from_cells(V1, C1, box, Scene(nx=4, ny=4, zeta=0.0))
    sim.step(2)  # t = 0.02: still held (the hold is 0.03)
    assert degrees(sim)[a] == 4
    sim.step(1)  # t = 0.03: the step that reaches the release time ends with the resolution
    sim.check()
    assert np.all(degrees(sim)[sim.vertex_alive] == 3)


# ---------------------------------------------------------------------------- bad input
def _rejects(V, C, box, *patterns):
    with pytest.raises(InvalidTilingError) as info:
        Simulation.from_cells(V, C, box, SCENE)
    msg = str(info.value)
    for p in patterns:
        assert re.search(p, msg), f"{p!r} not in: {msg}"
    return msg


def test_rejects_a_clockwise_cell():
    V, C, box = _lattice()
    C[5] = C[5][::-1]
    _rejects(V, C, box, r"\bcell 5\b", "clockwise")


def test_rejects_a_self_intersecting_cell():
    V, C, box = _lattice()
    C[6][1], C[6][2] = C[6][2], C[6][1]  # a bow tie that still has positive signed area
    _rejects(V, C, box, r"\bcell 6\b", "self-intersecting")


def test_rejects_overlapping_cells():
    V, C, box = _lattice()
    C.append(list(C[3]))
    _rejects(V, C, box, r"cells 3 and 16\b", "overlap")


def test_rejects_a_tiling_with_a_hole():
    V, C, box = _lattice()
    removed = C.pop(7)
    msg = _rejects(V, C, box, "hole|cover")
    m = re.search(r"edge (\d+)->(\d+) of cell (\d+)", msg)
    assert m, msg
    a, b, c = map(int, m.groups())
    # the named cell is a neighbour of the missing one, across the named edge
    ring = removed + removed[:1]
    assert any(ring[k] == b and ring[k + 1] == a for k in range(len(removed)))
    assert a in C[c] and b in C[c]


def test_rejects_a_tiling_that_covers_the_box_twice():
    V, C, box = _lattice(4, 4)
    # the same polygons on a box of half the width: every cell is there twice over
    _rejects(V, C, box * np.array([0.5, 1.0]), "area|overlap")


def test_rejects_a_vertex_of_degree_five():
    V, C, box = _lattice()
    V1, C1, a = collapse_edge(V, C, box, 0, 5)
    probe = Simulation.from_cells(V1, C1, box, SCENE)
    J = probe.junctions()
    other = [int(x) for j in J if a in j for x in j if x != a][0]
    V2, C2, a2 = collapse_edge(V1, C1, box, a, other)
    _rejects(V2, C2, box, rf"vertex {a2}\b", "5 junctions")


def test_a_vertex_no_cell_names_is_a_free_slot():
    """Rows no cell names (the simulator's export has them during a four-fold hold) are kept
    as free slots: indices are preserved, and the extra row is not a vertex of the tissue."""
    V, C, box = _lattice()
    sim = Simulation.from_cells(np.vstack([V, [[0.1, 0.1]]]), C, box, SCENE)
    assert sim.vertex_alive.tolist() == [True] * len(V) + [False]
    assert np.array_equal(sim.vertices[: len(V)], Simulation.from_cells(V, C, box, SCENE).vertices)
    sim.check()


@pytest.mark.parametrize("bad", ["short", "range", "repeat", "nan", "box"])
def test_rejects_malformed_input(bad):
    V, C, box = _lattice()
    if bad == "short":
        C[2] = C[2][:2]
        _rejects(V, C, box, r"\bcell 2\b")
    elif bad == "range":
        C[2][0] = len(V)
        _rejects(V, C, box, r"\bcell 2\b")
    elif bad == "repeat":
        C[2][3] = C[2][0]
        _rejects(V, C, box, r"\bcell 2\b", "twice")
    elif bad == "nan":
        V = V.copy()
        V[4, 1] = np.nan
        _rejects(V, C, box, r"vertex 4\b")
    else:
        _rejects(V, C, np.array([box[0], -1.0]), "box")


def test_brick_wall_with_edges_longer_than_half_the_box_is_rejected():
    # bricks of width 0.6 in a box 1 wide: their long sides are more than half the box
    V, C, box = brick_tiling([(0.0, 0.7), (0.05, 0.65)] * 2, 1.0, 0.25)
    with pytest.raises(InvalidTilingError) as info:
        Simulation.from_cells(V, C, box, SCENE)
    assert re.search(r"\bcells? \d+", str(info.value)), str(info.value)


def test_edges_longer_than_half_the_box_get_a_clear_message():
    V, C, box = brick_tiling([(0.0, 0.7), (0.05, 0.65)] * 2, 1.0, 0.25)
    with pytest.raises(InvalidTilingError, match="half the box"):
        Simulation.from_cells(V, C, box, SCENE)


def test_edge_longer_than_half_the_short_side_of_the_box_is_rejected():
    # box 1.3 x 1.0: the 0.6 edges are below half the width but above half the height
    V, C, box = brick_tiling([(0.0, 0.7), (0.05, 0.65)] * 2, 1.3, 0.25)
    with pytest.raises(InvalidTilingError, match="half the box"):
        Simulation.from_cells(V, C, box, SCENE)


def test_edge_longer_than_half_the_short_side_names_the_cell():
    V, C, box = brick_tiling([(0.0, 0.7), (0.05, 0.65)] * 2, 1.3, 0.25)
    with pytest.raises(InvalidTilingError, match=r"\bcells? \d+|vertex \d+"):
        Simulation.from_cells(V, C, box, SCENE)
