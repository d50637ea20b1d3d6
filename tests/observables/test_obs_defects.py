"""The paper's defect finder on synthetic director fields with known defects."""
import numpy as np
import pytest

from vertex_env import Scene, Simulation
from vertex_env.observables import defect_table, defects, ring_charges, tables_for, total_charge

from obs_fields import torus_distance, torus_field, zeros_of_torus_field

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


def test_own_directors_match_explicit_angles(ordered_run):
    sim = ordered_run
    d = sim.geometry().director
    psi = np.where((d[:, 0] == 0) & (d[:, 1] == 0), np.nan, 0.5 * np.arctan2(d[:, 1], d[:, 0]))
    a = defect_table(sim)
    b = defect_table(sim, directors=psi)
    assert np.array_equal(a, b)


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
