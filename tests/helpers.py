"""Shared helpers of the test suite (imported by ``conftest.py`` and the test modules).

Everything here goes through the public face of ``vertex_env`` (``Simulation``, ``Scene``,
``mesh.build``) plus the raw ``sim.tissue`` arrays, which tests read and, where a test says so,
write (tensions, positions) to stage a situation.
"""
from __future__ import annotations

import numpy as np

from vertex_env import Scene, Simulation
from vertex_env.mesh.build import hexagonal_lattice

# The paper's strongly active, fluid regime: many T1 transitions within a few thousand steps.
ACTIVE = dict(p0=3.6, zeta=-0.3)


def scene(nx=8, ny=8, **kw) -> Scene:
    return Scene(nx=nx, ny=ny, **kw)


def min_image(d, box):
    d = np.asarray(d, dtype=np.float64)
    return d - np.round(d / box) * box


# ---------------------------------------------------------------------------- reading the state
def lengths(sim) -> np.ndarray:
    """Length of every junction slot (NaN for free slots), at the current positions."""
    g = sim.geometry()
    out = np.array(g.length, dtype=np.float64, copy=True)
    out[~sim.junction_alive] = np.nan
    return out


def edges(sim) -> np.ndarray:
    """Edge vector of every junction slot (from its first to its second vertex)."""
    g = sim.geometry()
    out = np.array(g.edge, dtype=np.float64, copy=True)
    out[~sim.junction_alive] = np.nan
    return out


def degrees(sim) -> np.ndarray:
    """Number of live junctions at each vertex slot (0 for free slots)."""
    J = sim.junctions()[sim.junction_alive]
    return np.bincount(J.ravel(), minlength=len(sim.vertex_alive))


def sides(sim) -> np.ndarray:
    return np.array([len(c) for c in sim.cells()])


def shared_junctions(sim, c1, c2) -> np.ndarray:
    """Live junction slots separating cells c1 and c2."""
    JC = sim.junction_cells()
    alive = sim.junction_alive
    hit = alive & (((JC[:, 0] == c1) & (JC[:, 1] == c2)) | ((JC[:, 0] == c2) & (JC[:, 1] == c1)))
    return np.flatnonzero(hit)


def n_holds(sim) -> int:
    return int(np.sum(degrees(sim) == 4))


def n_events(sim) -> int:
    return len(sim.topology_events)


def cell_centre(sim, c, override=None):
    """Mean of cell c's vertices, unwrapped around the cell (``override``: {vertex: position})."""
    box = sim.box
    pos = np.array(sim.tissue.pos, copy=True)
    for v, p in (override or {}).items():
        pos[v] = p
    ring = sim.cells()[c]
    pts = [pos[ring[0]]]
    for v in ring[1:]:
        pts.append(pts[-1] + min_image(pos[v] - pts[-1], box))
    return np.mean(pts, axis=0)


def state_arrays(sim) -> dict:
    """Every array of the tissue (topology, positions, tensions, clock, counters...)."""
    t = sim.tissue
    return {name: np.array(getattr(t, name), copy=True) for name in t._fields}


def assert_same_state(a, b):
    """Bit-identical tissues and T1 histories."""
    sa, sb = state_arrays(a), state_arrays(b)
    for name in sa:
        if name == "events":  # the raw log buffer: drained between calls, compare the history
            continue
        assert sa[name].dtype == sb[name].dtype, name
        assert np.array_equal(sa[name], sb[name]), f"tissue.{name} differs"
    ea, eb = a.topology_events, b.topology_events
    assert ea.shape == eb.shape, "different numbers of topology events"
    assert np.array_equal(ea, eb), "different topology events"
    assert a.t == b.t and a.steps == b.steps


# ---------------------------------------------------------------------------- finite differences
def fd_forces(sim, h=1e-6) -> np.ndarray:
    """-grad of sim.energy().total by central differences, for every live vertex coordinate."""
    pos = sim.tissue.pos
    out = np.zeros_like(pos)
    for v in np.flatnonzero(sim.vertex_alive):
        for d in range(2):
            x = pos[v, d]
            pos[v, d] = x + h
            ep = sim.energy().total
            pos[v, d] = x - h
            em = sim.energy().total
            pos[v, d] = x
            out[v, d] = -(ep - em) / (2.0 * h)
    return out


def relative_error(f, ref) -> float:
    return float(np.max(np.abs(f - ref)) / np.max(np.abs(ref)))


# ---------------------------------------------------------------------------- staging
def shorten_junction(sim, j, length):
    """Move both ends of junction j symmetrically towards its midpoint (positions written)."""
    e = edges(sim)[j]
    L = np.linalg.norm(e)
    a, b = sim.junctions()[j]
    move = 0.5 * (L - length) / L * e
    sim.tissue.pos[a] += move
    sim.tissue.pos[b] -= move


def hex_with_short_junction(nx, ny, j, length, scene_):
    """The regular hexagonal lattice as a tiling, with junction j shortened to ``length``."""
    V, C, box = hexagonal_lattice(nx, ny)
    probe = Simulation.from_cells(V, C, box, scene_)
    shorten_junction(probe, j, length)
    return probe.vertices, C, box


def compact_tiling(sim):
    """(vertices, cells, box) of the live tissue, vertex slots renumbered densely."""
    alive = np.flatnonzero(sim.vertex_alive)
    index = -np.ones(len(sim.vertex_alive), np.int64)
    index[alive] = np.arange(len(alive))
    cells = [index[c].tolist() for c in sim.cells()]
    return sim.vertices[alive], cells, sim.box


def step_until(sim, condition, max_steps, chunk=1):
    """Step until ``condition(sim)`` holds; returns the number of steps taken (fails if never)."""
    for k in range(0, max_steps, chunk):
        if condition(sim):
            return k
        sim.step(chunk)
    if condition(sim):
        return max_steps
    raise AssertionError(f"condition not reached within {max_steps} steps")


def importable(sim) -> bool:
    """Whether ``from_cells`` accepts the current state as a tiling (no four-fold vertex, and
    every cell a simple polygon: the dynamics can leave a cell briefly self-intersecting)."""
    from vertex_env import InvalidTilingError

    if n_holds(sim):
        return False
    try:
        Simulation.from_cells(*compact_tiling(sim), scene(4, 4))
    except InvalidTilingError:
        return False
    return True


def active_tissue_after_t1s(nx=8, ny=8, seed=0, min_t1=20, want_holds=None, max_steps=20000):
    """A tissue at p0 = 3.6, zeta = -0.3 after at least ``min_t1`` T1s; ``want_holds`` True asks
    for a four-fold vertex held at that moment, False for a state ``from_cells`` accepts."""
    sim = Simulation(scene(nx, ny, seed=seed, **ACTIVE))

    def ready(s):
        if len(s.t1_events) < min_t1:
            return False
        if want_holds is None:
            return True
        return n_holds(s) > 0 if want_holds else importable(s)

    step_until(sim, ready, max_steps, chunk=1)
    return sim


# ---------------------------------------------------------------------------- hand-made tilings
def collapse_edge(vertices, cells, box, a, b):
    """Merge vertex b into vertex a (placed at the edge's midpoint); returns (V, cells, new a)."""
    V = np.array(vertices, dtype=np.float64, copy=True)
    V[a] = V[a] + 0.5 * min_image(V[b] - V[a], box)
    out = []
    for c in cells:
        c = [a if x == b else int(x) for x in c]
        out.append([x for i, x in enumerate(c) if x != c[i - 1]])
    keep = [i for i in range(len(V)) if i != b]
    idx = {o: n for n, o in enumerate(keep)}
    return V[keep], [[idx[x] for x in c] for c in out], idx[a]


def brick_tiling(rows, lx, h):
    """A brick wall on the box (lx, len(rows) * h): the bricks of row r have their corners at the
    x positions ``rows[r]``; a brick's vertices are its corners and the corners of the rows above
    and below that fall on its top and bottom sides (all vertices of degree 3)."""
    n = len(rows)
    index, pts = {}, []

    def vid(line, x):
        key = (line % n, round(x % lx, 12))
        if key not in index:
            index[key] = len(pts)
            pts.append((key[1], key[0] * h))
        return index[key]

    def line_xs(line):
        return sorted(set(rows[line % n]) | set(rows[(line - 1) % n]))

    cells = []
    for r in range(n):
        cs = sorted(rows[r])
        for i in range(len(cs)):
            a = cs[i]
            b = cs[(i + 1) % len(cs)] + (lx if i + 1 == len(cs) else 0.0)

            def between(line):
                xs = [xx for x in line_xs(line) for xx in (x, x + lx)
                      if a - 1e-12 <= xx <= b + 1e-12]
                return sorted(set(round(v, 12) for v in xs))

            cells.append([vid(r, x) for x in between(r)]
                         + [vid(r + 1, x) for x in reversed(between(r + 1))])
    return np.array(pts, dtype=np.float64), cells, np.array([lx, n * h])
