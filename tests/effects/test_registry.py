"""Every registered effect declares what ``vertex_env.effects`` asks for, and ``Scene``
enforces the ranges the effects declare (not a copy of them)."""
import dataclasses

import numpy as np
import pytest

from vertex_env import Scene
from vertex_env.effects import EFFECTS, PARAMETERS, REGISTRY, Parameter, compose
from vertex_env.scene import SceneError


def test_every_effect_declares_itself():
    for e in EFFECTS:
        assert isinstance(e.NAME, str) and REGISTRY[e.NAME].module is e
        assert e.FLAG > 0 and e.FLAG & (e.FLAG - 1) == 0
        assert all(isinstance(p, Parameter) for p in e.PARAMETERS)
        assert e.ENERGY in ("passive", "line", None)
        if e.ENERGY is not None:
            assert callable(e.energy)
    assert [e.NAME for e in EFFECTS] == ["area", "perimeter", "shape_tension", "t1"]


def test_compose_iterates_the_registry():
    assert [f for f, _ in compose.CELL_TERMS] == [REGISTRY["area"].bit,
                                                  REGISTRY["perimeter"].bit]
    assert [f for f, _ in compose.RESOLVE_HOOKS] == [REGISTRY["shape_tension"].bit]
    assert [f for f, _ in compose.LINE_ENERGIES] == [REGISTRY["shape_tension"].bit]


@pytest.mark.parametrize("spec", PARAMETERS, ids=lambda p: p.name)
def test_scene_enforces_each_declared_range(spec):
    fields = {f.name: f.default for f in dataclasses.fields(Scene)}
    assert fields[spec.name] == spec.default
    assert Scene(**{spec.name: spec.default}).kernel_params(Scene().box)[spec.slot] == spec.default
    with pytest.raises(SceneError, match=f"^{spec.name} must be finite"):
        Scene(**{spec.name: np.inf})
    if spec.low is not None:
        with pytest.raises(SceneError, match=f"^{spec.name} must be"):
            Scene(**{spec.name: spec.low - 1.0})
        edge = {spec.name: spec.low}
        if spec.low_open:
            with pytest.raises(SceneError):
                Scene(**edge)
        else:
            assert getattr(Scene(**edge), spec.name) == spec.low


def test_the_ranges_are_the_papers_model():
    # what the model needs, written out once more so that a changed declaration is seen
    rules = {p.name: (p.low, p.low_open) for p in PARAMETERS}
    assert rules == {"p0": (0.0, True), "k_p": (0.0, False), "zeta": (None, False),
                     "tau": (0.0, True), "l0": (0.0, True), "hold": (0.0, False),
                     "l_new": (0.0, True)}
