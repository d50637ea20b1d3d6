"""Profiles around +1 defects: normalisation, pooling and the angle-tension correlation."""
import numpy as np
import pytest
from obs_fields import torus_field

from vertex_env import Scene, Simulation
from vertex_env.observables import Defect, DefectProfiles, defect_profiles, defects


def _defect_at(x, y):
    return Defect(1.0, x, y, "vortex", np.zeros(3, np.int64), np.zeros(1, np.int64), -1.0)


def test_regular_lattice_profiles():
    sim = Simulation(Scene(nx=16, ny=16, perturbation=0.0))
    x, y = 7.0, 6.2
    prof = DefectProfiles(dr=0.2, r_max=6.0)
    prof.add(sim, found=[_defect_at(x, y)])
    res = prof.result()
    assert res.n_defects == 1 and len(res.r) == 30
    filled = res.cell_counts > 0
    assert np.allclose(res.area[filled], 1.0) and np.allclose(res.kappa[filled], 0.0)
    assert np.isnan(res.area[~filled]).all()
    # integral of f_6 over the annuli = six-sided cells within r_max (paper's normalisation)
    c = sim.geometry().centre - [x, y]
    c -= sim.box * np.round(c / sim.box)
    inside = np.count_nonzero(np.hypot(c[:, 0], c[:, 1]) < 6.0)
    annuli = np.pi * np.diff(res.r_edges ** 2)
    assert np.sum(res.f[6] * annuli) == pytest.approx(inside)
    assert np.sum(res.f[5] * annuli) == 0.0
    # cell density of the lattice is 1, so f_6 averages to about 1 over the disc
    assert np.sum(res.f[6] * annuli) / (np.pi * 36) == pytest.approx(1.0, rel=0.05)


def test_tension_equal_to_phi_gives_correlation_one(lattice16):
    sim = lattice16.copy()
    x, y = 6.0, 7.0
    t = sim.tissue
    g = sim.geometry()
    alive = t.junction_alive == 1
    a = t.he_origin[0::2]
    mid = t.pos[a] + 0.5 * g.edge
    r = mid - [x, y]
    r -= sim.box * np.round(r / sim.box)
    cosang = np.abs(np.sum(r * g.edge, axis=1)) / (np.hypot(*r.T) * g.length)
    phi = np.arccos(np.clip(cosang, 0.0, 1.0))
    t.tension[:] = np.where(alive, phi, 0.0)
    res = defect_profiles_with(sim, [_defect_at(x, y)], r_max=5.0)
    ok = res.junction_counts >= 3
    assert ok.sum() > 15
    assert np.allclose(res.C_phi_gamma[ok], 1.0)
    t.tension[:] = np.where(alive, 2.0 - 3.0 * phi, 0.0)
    res = defect_profiles_with(sim, [_defect_at(x, y)], r_max=5.0)
    assert np.allclose(res.C_phi_gamma[res.junction_counts >= 3], -1.0)


def defect_profiles_with(sim, found, r_max):
    acc = DefectProfiles(r_max=r_max)
    acc.add(sim, found=found)
    return acc.result()


def test_pooling_equals_merging(lattice16, ordered_run):
    psi = torus_field(lattice16, 5.3, 4.1, power=2, sign=-1.0)
    snapshots = [(lattice16, defects(lattice16, directors=psi)), (ordered_run, None)]
    pooled = DefectProfiles(r_max=6.0)
    parts = []
    for sim, found in snapshots:
        pooled.add(sim, found=found)
        part = DefectProfiles(r_max=6.0)
        part.add(sim, found=found)
        parts.append(part)
    merged = parts[0].merge(parts[1]).result()
    res = pooled.result()
    assert res.n_defects == merged.n_defects >= 3 and res.n_snapshots == 2
    for name in ("area", "q", "kappa", "C_phi_gamma"):
        assert np.allclose(getattr(res, name), getattr(merged, name), equal_nan=True)
    assert np.allclose(res.f[5], merged.f[5])


def test_profiles_of_a_run(ordered_run):
    res = defect_profiles([ordered_run, ordered_run])
    assert res.n_snapshots == 2 and res.n_defects >= 2 and res.n_defects % 2 == 0
    assert res.r_edges[-1] == pytest.approx(0.5 * min(ordered_run.box), abs=0.2)
    assert np.all(np.isfinite(res.area[res.cell_counts > 0]))
    finite = np.isfinite(res.C_phi_gamma)
    assert finite.sum() > 10 and np.all(np.abs(res.C_phi_gamma[finite]) <= 1.0)
