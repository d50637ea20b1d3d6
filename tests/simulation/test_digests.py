"""Trajectories stay bit-identical to the stored ones: the sha256 of the vertex positions after
10,000 (and 2,000) steps of the 16x16 paper scene, for every integrator, serial and threaded.

The digests in ``tests/data/digests.json`` were computed on main before the issue-12
refactoring (the commit is in the file). Any change to the core's arithmetic changes them: if
that change is intended, recompute them and say so in the commit.
"""
import hashlib
import json
from pathlib import Path

import pytest

from vertex_env import Scene, Simulation

STORED = json.loads((Path(__file__).parents[1] / "data" / "digests.json").read_text())
INTEGRATORS = ("euler", "heun", "rk4", "adaptive")


def _digest(steps, integrator, threads=1):
    sim = Simulation(Scene(**STORED["scene"], integrator=integrator, threads=threads))
    sim.step(steps)
    assert sim.steps == steps
    return hashlib.sha256(sim.vertices.tobytes()).hexdigest()


def test_the_fixture_covers_every_integrator():
    assert set(STORED["digests"]) == set(INTEGRATORS)
    assert all(set(d) == {"2000", "10000"} for d in STORED["digests"].values())


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_serial_10000_steps_match_the_stored_digest(integrator):
    # about 0.4 (euler) to 1.7 (adaptive) CPU seconds each
    assert _digest(10000, integrator) == STORED["digests"][integrator]["10000"]


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_threaded_2000_steps_match_the_stored_digest(integrator):
    # threads=2 at 16x16 costs 5-10x the serial CPU time (fork and join of every pass)
    assert _digest(2000, integrator, threads=2) == STORED["digests"][integrator]["2000"]


@pytest.mark.slow
@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_threaded_10000_steps_match_the_stored_digest(integrator):
    assert _digest(10000, integrator, threads=2) == STORED["digests"][integrator]["10000"]
