"""An effect is one module plus one line in the registry: a uniform line tension
``e = Lambda sum_j l_j`` is added to a copy of the package by writing its module and adding its
name to ``effects.REGISTERED``, nothing else; the copy then runs it with forces equal to minus
the finite-difference gradient of its energy, and ``Scene`` validates its parameter from the
declaration. (A fresh process on a copy: the registry is compile-time structure of the kernels,
so the copy compiles its own, about a minute of CPU.)"""
import json
import re
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

LINE_TENSION = '''"""Uniform line tension: e = Lambda sum_j l_j. Each junction is a side of
two cells, so sum_j l_j = (1/2) sum_c p_c and the cell term is de/dp_c = Lambda / 2."""
from vertex_env._jit import inline_kernel, kernel

from ..parameters import N_PARAMS
from . import Parameter

NAME = "line_tension"
FLAG = 16
NEEDS_SHAPE = False
DESCRIPTION = "uniform line tension Lambda sum_j l_j"
LAMBDA = N_PARAMS  # the first slot past the core's
PARAMETERS = (Parameter("line_tension", 0.0, LAMBDA, low=0.0, doc="Lambda"),)
ENERGY = "passive"


@inline_kernel
def cell_coefficients(tissue, geom, params, c):
    return 0.0, 0.5 * params[LAMBDA]


@kernel
def energy(tissue, geom, params, tension):
    e = 0.0
    for j in range(tissue.junction_alive.shape[0]):
        if tissue.junction_alive[j] != 0:
            e += geom.length[j]
    return params[LAMBDA] * e
'''

SCRIPT = textwrap.dedent('''
    import json
    import numpy as np
    import vertex_env as ve
    from vertex_env.scene import SceneError

    out = {"file": ve.__file__}
    try:
        ve.Scene(nx=6, ny=6, effects=("area", "line_tension"), line_tension=-0.1)
    except SceneError as e:
        out["refused"] = str(e)
    kw = dict(nx=6, ny=6, seed=4, perturbation=0.2)
    sim = ve.Simulation(ve.Scene(**kw, effects=("area", "line_tension"), line_tension=0.3))
    base = ve.Simulation(ve.Scene(**kw, effects=("area",)))
    F = sim.forces()
    pos = sim.tissue.pos
    fd = np.zeros_like(pos)
    h = 1e-6
    for v in np.flatnonzero(sim.vertex_alive):
        for d in range(2):
            x = pos[v, d]
            pos[v, d] = x + h
            ep = sim.energy().total
            pos[v, d] = x - h
            em = sim.energy().total
            pos[v, d] = x
            fd[v, d] = -(ep - em) / (2 * h)
    # by hand: each junction pulls its two ends together with force Lambda
    box = sim.box
    pull = np.zeros_like(pos)
    length = 0.0
    for j, (a, b) in enumerate(sim.junctions()):
        if not sim.junction_alive[j]:
            continue
        e = pos[b] - pos[a]
        e -= np.round(e / box) * box
        n = np.linalg.norm(e)
        length += n
        pull[a] += 0.3 * e / n
        pull[b] -= 0.3 * e / n
    out["fd_error"] = float(np.abs(F - fd).max() / np.abs(fd).max())
    out["by_hand_error"] = float(np.abs((F - base.forces()) - pull).max())
    out["energy"] = sim.energy().passive - base.energy().passive
    out["lambda_l"] = 0.3 * length
    out["max_pull"] = float(np.abs(pull).max())
    sim.step(50)
    out["steps"] = sim.steps
    print(json.dumps(out))
''')


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("pkg")
    shutil.copytree(ROOT / "vertex_env", tmp / "vertex_env",
                    ignore=shutil.ignore_patterns("__pycache__"))
    (tmp / "vertex_env" / "effects" / "line_tension.py").write_text(LINE_TENSION)
    registry = tmp / "vertex_env" / "effects" / "__init__.py"
    text = registry.read_text()
    new = re.sub(r'^(REGISTERED = \(.*)\)$', r'\1, "line_tension")', text, count=1, flags=re.M)
    assert sum(a != b for a, b in zip(text.splitlines(), new.splitlines())) == 1
    registry.write_text(new)
    env = {"PYTHONPATH": str(tmp), "NUMBA_CACHE_DIR": str(tmp / "cache"),
           "PATH": "/usr/bin:/bin"}
    # cwd: ``python -c`` puts it first on the path, before PYTHONPATH
    run = subprocess.run([sys.executable, "-c", SCRIPT], env=env, cwd=tmp, capture_output=True,
                         text=True, timeout=1800)
    assert run.returncode == 0, run.stderr[-3000:]
    out = json.loads(run.stdout.strip().splitlines()[-1])
    assert out["file"].startswith(str(tmp))
    return out


def test_scene_validates_the_new_parameter_from_its_declaration(result):
    assert result["refused"] == "line_tension must be >= 0, got -0.1"


def test_new_effect_forces_are_minus_the_gradient_of_its_energy(result):
    assert result["fd_error"] < 1e-6


def test_new_effect_force_and_energy_match_a_hand_computation(result):
    # independent of the kernels: Lambda times the unit vector of every junction, and
    # Lambda times the sum of the minimum-image junction lengths
    assert result["max_pull"] > 0.1
    assert result["by_hand_error"] < 1e-12
    assert abs(result["energy"] - result["lambda_l"]) < 1e-9 * result["lambda_l"]


def test_a_scene_with_the_new_effect_runs(result):
    assert result["steps"] == 50
