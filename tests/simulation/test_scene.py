"""Scene validation: every bad field is refused with a ``SceneError`` that names it."""
import math

import numpy as np
import pytest

from vertex_env import Scene, SceneError


def test_defaults_are_the_papers():
    s = Scene()
    assert (s.k_p, s.tau, s.dt, s.l0, s.hold, s.l_new) == (0.02, 1.0, 0.01, 0.01, 0.03, 0.001)
    assert (s.nx, s.ny) == (32, 32)
    assert set(s.effects) == {"area", "perimeter", "shape_tension", "t1"}
    assert s.box[0] * s.box[1] == pytest.approx(32 * 32, rel=1e-12)


@pytest.mark.parametrize("field,value", [
    ("dt", 0.0), ("dt", -0.01), ("dt", math.nan), ("dt", math.inf),
    ("ny", 5), ("ny", 7), ("nx", 3), ("ny", 2), ("nx", 0), ("nx", 4.0), ("seed", -1),
    ("p0", math.nan), ("zeta", math.nan), ("k_p", math.nan), ("tau", math.nan),
    ("l0", math.nan), ("hold", math.nan), ("l_new", math.nan), ("perturbation", math.nan),
    ("zeta", math.inf), ("p0", "3.6"), ("tau", 0.0), ("l0", -1.0), ("l_new", 0.0),
    ("hold", -0.01), ("k_p", -0.1), ("perturbation", 1.0), ("perturbation", -0.1),
    ("integrator", "rk5"), ("dtype", "float32"), ("threads", 0), ("threads", 1.5),
])
def test_bad_field_is_named(field, value):
    with pytest.raises(SceneError) as info:
        Scene(**{"nx": 4, "ny": 4, field: value})
    assert field in str(info.value)


@pytest.mark.parametrize("effects", [("area", "perimeter", "viscosity"), ("area", "t2")])
def test_unknown_effect_is_named(effects):
    with pytest.raises(SceneError) as info:
        Scene(nx=4, ny=4, effects=effects)
    msg = str(info.value)
    assert "effects" in msg and effects[-1] in msg


def test_effects_need_area_and_no_duplicates():
    with pytest.raises(SceneError, match="effects"):
        Scene(nx=4, ny=4, effects=("perimeter",))
    with pytest.raises(SceneError, match="effects"):
        Scene(nx=4, ny=4, effects=("area", "area"))


def test_scene_error_is_a_value_error_and_good_scenes_pass():
    assert issubclass(SceneError, ValueError)
    s = Scene(nx=4, ny=6, p0=3.8, zeta=0.0, dt=0.005, seed=3, effects=("area",))
    assert s.replace(zeta=-0.1).zeta == -0.1
    with pytest.raises(SceneError, match="dt"):
        s.replace(dt=-1.0)


def test_scene_round_trips_through_a_dict():
    s = Scene(nx=6, ny=4, p0=3.7, zeta=-0.2, seed=11, effects=("area", "perimeter", "t1"))
    assert Scene.from_dict(s.to_dict()) == s
    with pytest.raises(SceneError, match="bogus"):
        Scene.from_dict({**s.to_dict(), "bogus": 1})


def test_numpy_scalars_are_accepted():
    s = Scene(nx=np.int64(4), ny=np.int32(4), dt=np.float64(0.01))
    assert isinstance(s.nx, int) and s.dt == 0.01


def test_a_scene_beyond_the_extensile_limit_warns_naming_the_bound():
    import warnings

    from vertex_env import ExtensileWarning, extensile_limit
    from vertex_env.scene import EXTENSILE_FACTOR, P_HEX

    limit = extensile_limit(0.02, 3.2)
    assert limit == pytest.approx(EXTENSILE_FACTOR * 4 * 0.02 * (P_HEX - 3.2))
    with pytest.warns(ExtensileWarning, match=f"extensile limit {limit:.3g}"):
        Scene(zeta=0.3)
    with warnings.catch_warnings():
        warnings.simplefilter("error", ExtensileWarning)
        Scene(zeta=-0.5)  # contractile: no bound of this kind
        Scene(zeta=0.5 * limit)
    assert extensile_limit(0.02, 3.9) == 0.0  # past p_hex any extensile zeta is beyond it
    with pytest.warns(ExtensileWarning):
        Scene(p0=3.9, zeta=0.01)
