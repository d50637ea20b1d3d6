"""The crossing repair's contact (``vertex_env.contact``): a cell pinched until two of its sides
cross, with no junction passing through zero, is a crossing no T1 undoes. Under "repair" the
contact puts the vertex that passed least far back inside, logs it and leaves a tiling; the
other policies keep ("allow") or stop on ("raise") the crossing; one deeper than the contact's
reach still stops the run."""
import numpy as np
import pytest

from vertex_env import NumericalInstabilityError, Scene, Simulation
from vertex_env.contact import CONTACT_MARGIN, CONTACT_REACH
from vertex_env.mesh.build import hexagonal_lattice
from vertex_env.mesh.simplicity import crossing_cells, first_crossing, star_simple

L0 = 0.01
CELL = 5  # a cell of the 4 x 4 lattice; nothing special about it


def _lattice(crossings):
    """dt = 1e-4: the one update before a step's T1 phase does not undo what a test staged."""
    V, C, box = hexagonal_lattice(4, 4)
    scene = Scene(nx=4, ny=4, p0=3.6, zeta=0.0, dt=1e-4, hold=3e-4, crossings=crossings)
    return Simulation.from_cells(V, C, box, scene)


def _pinch(sim, overlap):
    """Move two opposite corners of CELL towards each other until each is ``overlap`` past the
    cell's centre: the sides at one corner cross the sides at the other, every junction stays
    about a hexagon side long. Returns the two vertices."""
    ring = sim.cells()[CELL]
    pos = sim.tissue.pos
    box = sim.box
    p = pos[ring] - np.round((pos[ring] - pos[ring[0]]) / box) * box  # unwrapped round the cell
    centre = p.mean(axis=0)
    a, b = ring[0], ring[3]
    u = (p[3] - p[0]) / np.linalg.norm(p[3] - p[0])
    pos[a] += centre + overlap * u - p[0]
    pos[b] += centre - overlap * u - p[3]
    return a, b


def test_a_pinched_cell_crosses_with_no_junction_through_zero():
    sim = _lattice("allow")
    _pinch(sim, 0.02)
    assert crossing_cells(sim.geometry()).tolist() == [CELL]
    assert np.nanmin(sim.geometry().length[sim.junction_alive]) > 0.3  # no T1 candidate
    sim.step(1)
    assert sim.t1_count == 0 and sim.contact_count == 0
    assert crossing_cells(sim.geometry()).tolist() == [CELL]  # "allow" keeps it


def test_raise_stops_on_it():
    sim = _lattice("raise")
    _pinch(sim, 0.02)
    with pytest.raises(NumericalInstabilityError, match="crosses itself"):
        sim.step(1)


def test_repair_puts_the_vertex_back_and_logs_the_contact():
    sim = _lattice("repair")
    a, b = _pinch(sim, 0.02)
    before = sim.vertices.copy()
    sim.step(1)
    sim.check()  # a tiling again: simple cells, areas summing to the box
    assert sim.t1_count == 0 and sim.contact_count >= 1
    ev = sim.contact_events
    assert len(ev) == sim.contact_count
    moved = set(ev["vertex"].tolist())
    assert moved <= {a, b} | set(sim.cells()[CELL].tolist())
    assert all(CELL in row for row in ev["cells"].tolist())
    # each contact moves its vertex by at most the reach (plus the margin); one step of
    # dt = 1e-4 moves the others by far less
    d = sim.vertices - before
    shift = np.linalg.norm(d - np.round(d / sim.box) * sim.box, axis=1)  # across the wrap
    assert shift[list(moved)].max() <= (CONTACT_REACH + CONTACT_MARGIN) * L0 * len(ev)
    others = np.setdiff1d(np.flatnonzero(sim.vertex_alive), list(moved))
    assert shift[others].max() < 1e-3


def test_a_crossing_deeper_than_the_reach_still_stops_the_run():
    sim = _lattice("repair")
    _pinch(sim, 0.2)  # each corner 0.2 past the centre: a corner lies 0.35 behind a side
    with pytest.raises(NumericalInstabilityError, match="crosses itself"):
        sim.step(1)


def _polygon(points):
    xy = np.zeros((2, 8))
    xy[:, :len(points)] = np.asarray(points, float).T
    return xy, len(points)


def test_star_and_first_crossing_on_four_polygons():
    square = [(0, 0), (1, 0), (1, 1), (0, 1)]
    notch = [(0, 0), (2, 0), (2, 2), (1, 1.7), (0, 2)]  # reflex at (1, 1.7), star from its mean
    bowtie = [(0, 0), (1, 1), (1, 0), (0, 1)]  # sides 0 and 2 cross
    xy, n = _polygon(square)
    assert star_simple(xy, n) and first_crossing(xy, n) == (-1, -1)
    xy, n = _polygon(notch)
    assert star_simple(xy, n) and first_crossing(xy, n) == (-1, -1)
    xy, n = _polygon(bowtie)
    assert not star_simple(xy, n) and first_crossing(xy, n) == (0, 2)
    xy, n = _polygon(square[::-1])  # clockwise: not a cell, and no star either
    assert not star_simple(xy, n)


def test_the_watch_changes_no_result():
    """The contact tests a cell again only when its corners may have moved by its slack
    (``contact.apply``). With the watch off (a travel of NaN: every cell tested every step) a
    run through a burst of contacts is bit-identical. The scene: twice the paper's activity
    after a warm-up (24x24, dt 0.01, seed 0), where contacts start near t = 340."""
    sim = Simulation(Scene(nx=24, ny=24, dt=0.01, seed=0))
    sim.run(300.0)
    sim.set_zeta(-0.36)
    sim.run(40.0)
    watched, every = sim.copy(), sim.copy()
    every._work.contact_travel[0] = np.nan
    watched.run(10.0)
    every.run(10.0)
    assert watched.contact_count - sim.contact_count > 100
    assert every.contact_count == watched.contact_count
    assert np.array_equal(every.vertices, watched.vertices)
    assert np.array_equal(every.tensions, watched.tensions)
