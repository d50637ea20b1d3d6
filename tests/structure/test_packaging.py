"""What ``import vertex_env`` and ``vertex-env run`` load, and the install's dependencies."""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
HEAVY = ("gymnasium", "pettingzoo", "torch", "stable_baselines3", "tensorboard", "dask",
         "distributed", "h5py", "imageio")


def _loaded_after(code):
    """Top-level modules in ``sys.modules`` after running ``code`` in a fresh interpreter."""
    probe = code + ("\nimport sys, json\n"
                    "print(json.dumps(sorted({m.split('.')[0] for m in sys.modules})))")
    env = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, env=env,
                         cwd=ROOT, timeout=600, check=True)
    return set(json.loads(out.stdout.strip().splitlines()[-1]))


def test_import_vertex_env_loads_no_rl_or_cluster_package():
    loaded = _loaded_after("import vertex_env, vertex_env.observables")
    assert "vertex_env" in loaded and "numba" in loaded
    assert not loaded & set(HEAVY), loaded & set(HEAVY)


def test_import_vertex_env_envs_registers_the_ids():
    # the documented one-liner; ``import vertex_env`` alone registers nothing
    code = ("import vertex_env, gymnasium\n"
            "assert not any(k.startswith('vertex_env/') for k in gymnasium.registry)\n"
            "import vertex_env.envs\n"
            "assert 'vertex_env/Nematic-v1' in gymnasium.registry\n"
            "assert 'vertex_env/DefectPlacement-v1' in gymnasium.registry\n"
            "assert callable(vertex_env.parallel_env) and callable(vertex_env.env)\n")
    loaded = _loaded_after(code)
    assert "pettingzoo" in loaded  # vertex_env.parallel_env was looked up: marl loaded then


def test_gymnasium_make_with_the_module_prefix_needs_no_import():
    _loaded_after("import gymnasium\n"
                  "env = gymnasium.make('vertex_env.envs:vertex_env/Nematic-v1', nx=4, ny=4, "
                  "start='lattice', warmup=0.0)\n"
                  "assert 'vertex_env/TwoDisturbances-v1' in gymnasium.registry\n")


def test_the_registry_is_light_and_below_the_envs():
    loaded = _loaded_after("import vertex_env.registry as r\n"
                           "assert r.task_id('Nematic-v1') == 'vertex_env/Nematic-v1'\n")
    assert not loaded & set(HEAVY), loaded & set(HEAVY)


def test_vertex_env_run_loads_only_the_base_dependencies(tmp_path):
    code = ("from vertex_env.cli import main\n"
            f"assert main(['run', '--nx', '4', '--ny', '4', '--t', '0.05', '--no-progress', "
            f"'--out', {str(tmp_path)!r}]) == 0\n")
    loaded = _loaded_after(code)
    assert {"matplotlib", "numba"} <= loaded
    assert not loaded & set(HEAVY), loaded & set(HEAVY)
    assert (tmp_path / "tissue.png").exists() and (tmp_path / "summary.json").exists()


def test_dependencies_and_extras():
    tomllib = pytest.importorskip("tomllib")
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    base = {d.split(">")[0].split("=")[0].split("[")[0].strip().lower()
            for d in project["dependencies"]}
    assert base == {"numpy", "numba", "matplotlib", "tqdm", "scipy"}
    extras = project["optional-dependencies"]
    assert set(extras) >= {"envs", "rl", "reproduce", "test", "all"}
    assert any(d.startswith("torch") for d in extras["rl"])
    assert any(d.startswith("vertex_env[") and "rl" in d and "reproduce" in d
               for d in extras["test"])
    eps = project["entry-points"]["gymnasium.envs"]
    assert eps == {"vertex_env": "vertex_env.envs:register_envs"}
    assert "torch==2.13.0" in (ROOT / "constraints.txt").read_text().split()


def test_the_ids_are_registered_when_gymnasium_came_first():
    _loaded_after("import gymnasium\nimport vertex_env.envs\n"
                  "assert 'vertex_env/NematicDirected-v1' in gymnasium.registry\n")
