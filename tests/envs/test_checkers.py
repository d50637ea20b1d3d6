"""Gymnasium's and stable-baselines3's env checkers pass for every registered id.

Warnings left, and why:
* SB3 with the Dict observation: the grids (``nematic`` (2, gy, gx), ``elongation``, ``zeta``,
  ``charge`` (gy, gx), ``defects`` (max_defects, 4)) are float arrays of more than one
  dimension, which SB3 flags as "unconventional shape" / "image with float dtype" (its CnnPolicy
  wants uint8 images of at least 36 x 36). They are fields, not images; SB3's MultiInputPolicy
  flattens them, and ``flat=True`` gives the 1-D Box SB3 recommends, which passes with no
  warning at all.
* ``render_mode="human"`` without an interactive matplotlib backend (the test machines are
  headless): one RuntimeWarning of ours saying nothing can be shown.
"""
import warnings

import pytest
from conftest import IDS, make
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

SB3_DICT_ADVISORIES = ("unconventional shape", "is an image but its `dtype`",
                       "is an image but the upper and lower bounds",
                       "minimal resolution for an image")


@pytest.mark.parametrize("flat", [False, True])
@pytest.mark.parametrize("env_id", IDS)
def test_gymnasium_check_env(env_id, flat):
    env = make(env_id, flat=flat, render_mode="rgb_array")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        gym_check_env(env.unwrapped)
    # the checker also tries render_mode="human": headless, our one warning says so
    assert [str(w.message) for w in caught if "render_mode='human'" not in str(w.message)] == []


@pytest.mark.parametrize("env_id", IDS)
def test_sb3_check_env_flat_has_no_warning(env_id):
    env = make(env_id, flat=True)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sb3_check_env(env.unwrapped)
    assert [str(w.message) for w in caught] == []


@pytest.mark.parametrize("env_id", IDS)
def test_sb3_check_env_dict_only_shape_advisories(env_id):
    env = make(env_id)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sb3_check_env(env.unwrapped)
    unexplained = [str(w.message) for w in caught
                   if not any(s in str(w.message) for s in SB3_DICT_ADVISORIES)]
    assert unexplained == []


def test_the_ids_are_those_of_the_registry():
    import gymnasium as gym

    from vertex_env import registry

    assert IDS == tuple(registry.ENV_IDS) and len(IDS) == 6
    mine = {k for k in gym.registry if k.startswith("vertex_env/")}
    assert mine == set(IDS)  # nothing registered that the checkers would not see
