"""The paper's defect finder on synthetic director fields with known defects."""
import numpy as np
import pytest
from obs_fields import torus_distance, torus_field, zeros_of_torus_field

from vertex_env import Scene, Simulation
from vertex_env.observables import (
    clear_cache,
    defect_table,
    defects,
    ring_charges,
    tables_for,
    total_charge,
)

X0, Y0 = 5.3, 4.1  # a generic point, not on a vertex or a cell centre


def _only(found, charge):
    return [d for d in found if d.charge == charge]


def _assert_found_at(sim, found, where, charge, tol=1.0):
    near = [d for d in found if torus_distance(sim, (d.x, d.y), where) < tol]
    assert len(near) == 1, (where, charge, found)
    assert near[0].charge == charge
    return near[0]


@pytest.mark.parametrize("sign, kind", [(-1.0, "vortex"), (1.0, "aster")])
def test_plus_one_vortex_and_aster(lattice16, sign, kind):
    sim = lattice16
    psi = torus_field(sim, X0, Y0, power=2, sign=sign)
    found = defects(sim, directors=psi)
    z = zeros_of_torus_field(sim, X0, Y0)
    for name in ("origin", "antipode"):
        d = _assert_found_at(sim, found, z[name], 1.0)
        assert d.kind == kind
        assert abs(d.alignment) > 0.8 and np.sign(d.alignment) == sign
        assert 3 <= len(d.cells) <= 4
        # the core cells are the ones nearest the defect
        centres = sim.geometry().centre[d.cells]
        assert all(torus_distance(sim, c, (d.x, d.y)) < 1.2 for c in centres)
    assert len(found) == 4  # two +1, two -1, no fringes
    assert total_charge(found) == 0.0


def test_minus_one(lattice16):
    sim = lattice16
    found = defects(sim, directors=torus_field(sim, X0, Y0, power=2, sign=-1.0))
    z = zeros_of_torus_field(sim, X0, Y0)
    for name in ("x_half", "y_half"):
        d = _assert_found_at(sim, found, z[name], -1.0)
        assert d.kind is None
    assert len(_only(found, -1.0)) == 2


def test_pair_of_half_defects(lattice16):
    sim = lattice16
    found = defects(sim, directors=torus_field(sim, X0, Y0, power=1))
    z = zeros_of_torus_field(sim, X0, Y0)
    plus = [_assert_found_at(sim, found, z[n], 0.5) for n in ("origin", "antipode")]
    minus = [_assert_found_at(sim, found, z[n], -0.5) for n in ("x_half", "y_half")]
    assert all(d.kind is None for d in plus + minus)
    assert len(found) == 4


def test_uniform_field_has_no_defect(lattice16):
    sim = lattice16
    nc = len(sim.tissue.cell_he)
    for angle in (0.0, 0.7, np.pi / 2):
        assert defects(sim, directors=np.full(nc, angle)) == []
        assert not np.any(ring_charges(sim, directors=np.full(nc, angle)))


def test_directorless_cells_are_skipped(lattice16):
    sim = lattice16
    psi = torus_field(sim, X0, Y0, power=2, sign=-1.0)
    z = zeros_of_torus_field(sim, X0, Y0)
    centres = sim.geometry().centre
    dist = np.array([torus_distance(sim, c, z["origin"]) for c in centres])
    psi[dist < 1.0] = np.nan  # the core cells lose their director
    psi[np.argsort(dist)[10:12]] = np.nan  # and two cells of the surrounding rings
    d = _assert_found_at(sim, defects(sim, directors=psi), z["origin"], 1.0)
    assert d.kind == "vortex"


def test_nematic_pairs_and_angles_agree(lattice16):
    sim = lattice16
    psi = torus_field(sim, X0, Y0, power=2, sign=-1.0)
    pairs = np.column_stack([np.cos(2 * psi), np.sin(2 * psi)])
    a = defect_table(sim, directors=psi)
    b = defect_table(sim, directors=pairs)
    assert np.array_equal(a["charge"], b["charge"])
    assert np.allclose(a["x"], b["x"]) and np.allclose(a["y"], b["y"])


def _reference_ring_charges(sim, psi):
    """The paper's vertex charge written out from its definition, in plain Python: the
    distance-3 ring of cells around each vertex (distance 1: the cells at the vertex; k + 1:
    edge neighbours of distance-k cells not counted yet), ordered by the angle (atan2) of the
    minimum-image vector from the vertex to the cell centre (mean of the cell's vertices), the
    headless differences of consecutive directors wrapped into [-pi/2, pi/2] and summed around
    the ring / 2pi; director-less cells skipped, 0 with fewer than 3 left."""
    box = sim.box
    pos = sim.vertices
    cells = sim.cells()
    neighbours = {c: set() for c in range(len(cells))}
    for a, b in sim.junction_cells()[sim.junction_alive]:
        neighbours[a].add(b)
        neighbours[b].add(a)
    at_vertex = {}
    centres = np.zeros((len(cells), 2))
    for c, ring in enumerate(cells):
        for v in ring:
            at_vertex.setdefault(int(v), set()).add(c)
        pts = [pos[ring[0]]]
        for v in ring[1:]:
            d = pos[v] - pts[-1]
            pts.append(pts[-1] + d - box * np.round(d / box))
        centres[c] = np.mean(pts, axis=0)
    charge = np.zeros(len(pos))
    for v, layer in at_vertex.items():
        seen = set(layer)
        for _ in range(2):
            layer = {e for c in layer for e in neighbours[c]} - seen
            seen |= layer
        d = centres[sorted(layer)] - pos[v]
        d -= box * np.round(d / box)
        ring = np.array(sorted(layer))[np.argsort(np.arctan2(d[:, 1], d[:, 0]), kind="stable")]
        values = [psi[c] for c in ring if not np.isnan(psi[c])]
        if len(values) < 3:
            continue
        wrapped = [b - a - np.pi * np.round((b - a) / np.pi)
                   for a, b in zip(values, values[1:] + values[:1])]
        charge[v] = np.round(sum(wrapped) / np.pi) / 2.0
    return charge


def test_ring_charges_match_the_definition_written_out(ordered_run):
    """After 200 time units of T1s (irregular rings, four-fold vertices possible), with a
    random field and some director-less cells, and with the cells' own directors."""
    sim = ordered_run
    nc = len(sim.tissue.cell_he)
    rng = np.random.default_rng(7)
    psi = rng.uniform(-np.pi / 2, np.pi / 2, nc)
    psi[rng.choice(nc, 20, replace=False)] = np.nan
    ref = _reference_ring_charges(sim, psi)
    assert np.count_nonzero(ref) > 20  # a random field is full of charges
    assert np.array_equal(ring_charges(sim, directors=psi), ref)
    d = sim.geometry().director
    own = np.where((d[:, 0] == 0) & (d[:, 1] == 0), np.nan, 0.5 * np.arctan2(d[:, 1], d[:, 0]))
    assert np.array_equal(ring_charges(sim), _reference_ring_charges(sim, own))


def _point_reflected(sim):
    """The same tissue turned by 180 degrees about the box centre (x -> L - x): the same
    topology and cached tables, every direction from a vertex to a cell reversed."""
    other = sim.copy()
    t = other.tissue
    t.pos[:] = t.box - t.pos
    t.he_shift[:] = -t.he_shift  # edge vectors reverse with the positions
    return other


def test_results_do_not_depend_on_earlier_calls(ordered_run):
    """The same state gives the same bits whatever the finder saw before: a fresh cache,
    against caches last used at other positions of the same topology (the tissue turned by
    180 degrees, and moved by the dynamics without T1)."""
    sim = ordered_run.copy()
    turned = _point_reflected(sim)
    moved = sim.copy(sim.scene.replace(effects=("area", "perimeter", "shape_tension")))
    moved.step(200)
    for other in (turned, moved):
        assert np.array_equal(other.tissue.he_next, sim.tissue.he_next)  # same tables

    def results():
        return (defect_table(sim).tobytes(), ring_charges(sim).tobytes(),
                repr(defects(sim)), defect_table(sim, directors=np.zeros(len(sim.zeta))).tobytes())

    clear_cache()
    fresh = results()
    assert len(defect_table(sim)) > 0
    for other in (turned, moved, turned):
        clear_cache()
        defect_table(other)
        assert results() == fresh
        defect_table(other)
        assert results() == fresh
    # the turned tissue has the same defects, turned
    a, b = defect_table(sim), defect_table(turned)
    assert np.array_equal(np.sort(a["charge"]), np.sort(b["charge"]))


def test_fringes_are_the_only_difference(lattice16):
    sim = lattice16
    psi = torus_field(sim, X0, Y0, power=2, sign=-1.0)
    literal = defects(sim, directors=psi, absorb_fringes=False, join_stragglers=False)
    absorbed = defects(sim, directors=psi)
    extra = [d for d in literal if abs(d.charge) == 0.5]
    assert len(extra) > 0 and len(literal) == len(absorbed) + len(extra)
    assert [d.charge for d in literal if abs(d.charge) >= 1] == [d.charge for d in absorbed]


def test_ring_tables_on_the_lattice():
    sim = Simulation(Scene(nx=12, ny=12))
    tab = tables_for(sim.tissue)
    sizes = np.diff(tab.layer_off, axis=1)
    assert np.all(sizes == [3, 9, 15])  # 3 (2k - 1) cells at distance k around a vertex
    assert np.all(tab.sides == 6)
    assert tables_for(sim.tissue) is tab  # cached while the topology holds


def test_tables_follow_t1s():
    sim = Simulation(Scene(nx=12, ny=12, p0=3.2, zeta=-0.18))
    before = tables_for(sim.tissue)
    sim.run(10)
    assert len(sim.t1_events) > 0
    after = tables_for(sim.tissue)
    assert after is not before
    fresh = type(after)(*[np.copy(a) for a in after])
    from vertex_env.observables.topology import build_tables
    rebuilt = build_tables(sim.tissue)
    assert np.array_equal(rebuilt.sides, fresh.sides)
    assert np.array_equal(rebuilt.layer_off, fresh.layer_off)


def test_stragglers_join_their_defect(ordered_run):
    sim = ordered_run
    literal = defect_table(sim, absorb_fringes=False, join_stragglers=False)
    joined = defect_table(sim, absorb_fringes=False)
    assert len(joined) <= len(literal)
    assert joined["n_vertices"].sum() == literal["n_vertices"].sum()  # every vertex kept
    # each joined defect keeps the position of one of the paper's groups
    pts = {(round(x, 9), round(y, 9)) for x, y in zip(literal["x"], literal["y"])}
    assert all((round(x, 9), round(y, 9)) in pts for x, y in zip(joined["x"], joined["y"]))
