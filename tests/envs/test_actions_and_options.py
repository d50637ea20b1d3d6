"""Bad actions and bad options are refused with clear errors."""
import numpy as np
import pytest
from conftest import make

from vertex_env import SceneError
from vertex_env.envs import ConfigError


@pytest.fixture
def env():
    e = make()
    e.reset(seed=0)
    return e


@pytest.mark.parametrize("bad, match", [
    (np.zeros((16,), np.float32), r"shape \(4, 4\)"),
    (np.zeros((4, 5), np.float32), r"shape \(4, 4\)"),
    (np.zeros((4, 4), np.int64), "dtype int64"),
    (np.zeros((4, 4), bool), "dtype bool"),
    (np.full((4, 4), np.nan, np.float32), "NaN or inf"),
    (np.full((4, 4), np.inf), "NaN or inf"),
    ("zeros", "must be an array"),
])
def test_bad_actions_raise(env, bad, match):
    with pytest.raises(ValueError, match=match):
        env.unwrapped.step(bad)


def test_cells_mode_action_shape():
    env = make(action_mode="cells")
    env.reset(seed=0)
    assert env.action_space.shape == (64,)
    with pytest.raises(ValueError, match=r"shape \(64,\).*one value per cell"):
        env.unwrapped.step(np.zeros((4, 4), np.float32))
    env.step(np.zeros(64, np.float64))  # float64 and lists of floats are accepted
    env.unwrapped.step([0.0] * 64)


def test_out_of_range_actions_are_clipped(env):
    env.step(np.full((4, 4), 7.0, np.float32))
    assert np.all(env.unwrapped.sim.zeta == 0.0)  # the top of zeta_range


@pytest.mark.parametrize("kw, match", [
    ({"bogus": 1}, "unknown option 'bogus'"),
    ({"control_interval": 0.0}, "control_interval must be > 0"),
    ({"control_interval": 0.015}, "whole number"),
    ({"episode_steps": 0}, r"episode_steps must be in \[1"),
    ({"zeta_range": (0.0, -0.3)}, "low < high"),
    ({"zeta_range": (-3.0, 0.0)}, r"zeta_range\[0\] must be >= -1"),
    ({"regions": (0, 4)}, r"regions\[0\] must be in \[1, 64\]"),
    ({"regions": (9, 4)}, "more regions than cells"),
    ({"grid": (8,)}, "grid must be a pair"),
    ({"action_mode": "pixels"}, "action_mode must be one of"),
    ({"reward_weights": {"speed": 1.0}}, "unknown term 'speed'"),
    ({"direction": "north"}, "direction must be a finite number"),
    ({"flat": 1}, "flat must be True or False"),
    ({"scene": {"q0": 3}}, "unknown scene fields"),
])
def test_bad_options_refused(kw, match):
    with pytest.raises(ConfigError, match=match):
        make(**kw)


def test_bad_scene_fields_refused_by_the_scene():
    with pytest.raises(SceneError, match="ny must be even"):
        make(ny=7)
    with pytest.raises(SceneError, match="p0 must be > 0"):
        make(p0=-1.0)


@pytest.mark.parametrize("kw, match", [
    ({"target": (1.5, 0.2)}, r"target\[0\] must be <= 1"),
    ({"target_kind": "spiral"}, "target_kind must be one of"),
    ({"observe_defects": False}, "always observes the defects"),
    ({"target_sigma": 0.0}, "target_sigma must be > 0"),
])
def test_bad_defect_placement_options(kw, match):
    with pytest.raises(ConfigError, match=match):
        make("vertex_env/DefectPlacement-v0", **kw)


@pytest.mark.parametrize("opts, match", [
    ({"grid": (4, 4)}, "'grid' defines the spaces"),
    ({"flat": True}, "'flat' defines the spaces"),
    ({"direction": 0.5}, "cannot switch between None"),
    ({"episode_steps": -2}, "episode_steps must be in"),
    ({"zeta": float("nan")}, "zeta must be finite"),
])
def test_bad_reset_options_refused(env, opts, match):
    with pytest.raises(ValueError, match=match):
        env.reset(seed=0, options=opts)


def test_cells_mode_refuses_size_change_at_reset():
    env = make(action_mode="cells")
    with pytest.raises(ConfigError, match="cannot change at reset in action_mode='cells'"):
        env.reset(options={"nx": 10})


def test_step_before_reset_and_bad_render_mode():
    from vertex_env.envs import NematicEnv

    with pytest.raises(RuntimeError, match="reset"):
        NematicEnv(nx=8, ny=8).step(np.zeros((4, 4), np.float32))
    with pytest.raises(ConfigError, match="render_mode"):
        NematicEnv(render_mode="ansi")
