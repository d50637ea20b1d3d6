"""Configuration of the environments: one flat ``dict`` per env, validated in one place.

Owns the rules every option must satisfy and the merging of make-time kwargs and
``reset(options=...)`` into an env's ``default_config()`` (HighwayEnv style). It knows nothing of
the simulation; it only builds the ``Scene`` from the ``"scene"`` entry.

How options are merged (``merge_config``):

* keys of the env's config (``control_interval``, ``regions``, ...) replace the default;
  ``reward_weights`` is merged key by key;
* ``scene`` may be a ``vertex_env.Scene`` or a dict of its fields; any scene field (``nx``,
  ``p0``, ``zeta``, ``dt``, ...) may also be given at the top level; both are merged field by field
  into the scene of the default config (a top-level field wins over the same field in ``scene``);
* an unknown key, a value out of range or of the wrong type raises ``ConfigError`` (a
  ``ValueError``) naming the key, the value and what is allowed.
"""
from __future__ import annotations

import dataclasses
import math
import os
from numbers import Integral, Real

import numpy as np

from ..registry import ConfigError  # defined there, below the envs and the marl layer
from ..scene import Scene

SCENE_FIELDS = tuple(f.name for f in dataclasses.fields(Scene))


# ---------------------------------------------------------------------------- small validators
def _is_int(v):
    return isinstance(v, Integral) and not isinstance(v, bool)


def _is_real(v):
    return isinstance(v, Real) and not isinstance(v, bool)


def check_int(name, v, lo=None, hi=None):
    if not _is_int(v):
        raise ConfigError(f"{name} must be an integer, got {v!r}")
    v = int(v)
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        raise ConfigError(f"{name} must be in [{lo}, {hi}], got {v}")
    return v


def check_float(name, v, lo=None, hi=None, lo_open=False):
    if not _is_real(v) or not math.isfinite(float(v)):
        raise ConfigError(f"{name} must be a finite number, got {v!r}")
    v = float(v)
    if lo is not None and (v < lo or (lo_open and v == lo)):
        raise ConfigError(f"{name} must be {'>' if lo_open else '>='} {lo}, got {v}")
    if hi is not None and v > hi:
        raise ConfigError(f"{name} must be <= {hi}, got {v}")
    return v


def check_pair(name, v, check):
    try:
        a, b = v
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be a pair, got {v!r}") from None
    return (check(f"{name}[0]", a), check(f"{name}[1]", b))


def check_bool(name, v):
    if not isinstance(v, bool):
        raise ConfigError(f"{name} must be True or False, got {v!r}")
    return v


def check_choice(name, v, choices):
    if v not in choices:
        raise ConfigError(f"{name} must be one of {list(choices)}, got {v!r}")
    return v


def whole_steps(name, duration, dt, minimum):
    """Number of integrator steps in ``duration``; refuse a duration that is not a multiple."""
    n = int(round(duration / dt))
    if abs(n * dt - duration) > 1e-9 * max(1.0, duration) or n < minimum:
        raise ConfigError(f"{name} = {duration} must be a whole number (>= {minimum}) of "
                          f"integrator steps dt = {dt}")
    return n


# ---------------------------------------------------------------------------- the common rules
def _regions(name, v):
    return check_pair(name, v, lambda n, x: check_int(n, x, 1, 64))


def _grid(name, v):
    return check_pair(name, v, lambda n, x: check_int(n, x, 1, 128))


def _zeta_range(name, v):
    lo, hi = check_pair(name, v, lambda n, x: check_float(n, x, -1.0, 1.0))
    if not lo < hi:
        raise ConfigError(f"{name} must be (low, high) with low < high, got {v!r}")
    return (lo, hi)


def _failure_dir(name, v):
    if v is None:
        return None
    if not isinstance(v, (str, os.PathLike)):
        raise ConfigError(f"{name} must be None or a folder path, got {v!r}")
    return os.fspath(v)


COMMON_RULES = {
    "control_interval": lambda n, v: check_float(n, v, 0.0, 1e6, lo_open=True),
    "warmup": lambda n, v: check_float(n, v, 0.0, 1e7),
    "action_mode": lambda n, v: check_choice(n, v, ("regions", "cells")),
    "regions": _regions,
    "region_update": lambda n, v: check_choice(n, v, ("step", "reset")),
    "zeta_range": _zeta_range,
    "grid": _grid,
    "max_defects": lambda n, v: check_int(n, v, 1, 1024),
    "observe_defects": check_bool,
    "flat": check_bool,
    "failure_penalty": lambda n, v: check_float(n, v, 0.0, 1e9),
    "failure_dir": _failure_dir,
    "render_width": lambda n, v: None if v is None else check_int(n, v, 64, 4096),
}


def scene_dict(value, where="scene"):
    """The fields of a ``Scene`` or of a dict of scene fields (unknown fields refused)."""
    if isinstance(value, Scene):
        return value.to_dict()
    if isinstance(value, dict):
        unknown = sorted(set(value) - set(SCENE_FIELDS))
        if unknown:
            raise ConfigError(f"{where}: unknown scene fields {unknown}; scene fields are "
                              f"{list(SCENE_FIELDS)}")
        return dict(value)
    raise ConfigError(f"{where} must be a vertex_env.Scene or a dict of its fields, "
                      f"got {type(value).__name__}")


def merge_config(base: dict, changes: dict | None, rules: dict, where: str) -> dict:
    """``base`` updated by ``changes`` (see the module docstring), every changed value checked.

    ``rules`` maps each env key to a validator ``(name, value) -> value``; ``reward_weights``
    (a dict of known terms) and ``scene`` are handled here.
    """
    out = dict(base)
    out["scene"] = dict(base["scene"])
    out["reward_weights"] = dict(base["reward_weights"])
    if not changes:
        return out
    if not isinstance(changes, dict):
        raise ConfigError(f"{where} must be a dict, got {type(changes).__name__}")
    scene_changes = {}
    for key, value in changes.items():
        if key == "scene":
            scene_changes = {**scene_dict(value, f"{where}['scene']"), **scene_changes}
        elif key in SCENE_FIELDS:
            scene_changes[key] = value
        elif key == "reward_weights":
            if not isinstance(value, dict):
                raise ConfigError(f"reward_weights must be a dict of term -> weight, got {value!r}")
            for term, w in value.items():
                if term not in out["reward_weights"]:
                    raise ConfigError(f"reward_weights: unknown term {term!r}; terms are "
                                      f"{sorted(out['reward_weights'])}")
                out["reward_weights"][term] = check_float(f"reward_weights[{term!r}]", w,
                                                          -1e6, 1e6)
        elif key in rules:
            out[key] = rules[key](key, value)
        else:
            raise ConfigError(f"{where}: unknown option {key!r}. Options are "
                              f"{sorted(set(rules) | {'scene', 'reward_weights'})}, and the "
                              f"scene fields {list(SCENE_FIELDS)}")
    out["scene"].update(scene_changes)
    return out


def build_scene(cfg: dict) -> Scene:
    """The ``Scene`` of a config (raises ``vertex_env.SceneError`` naming a bad field)."""
    return Scene.from_dict(cfg["scene"])


def flat_layout(dict_space) -> dict:
    """Where each entry of a Dict space sits in its flattened vector: ``{key: (slice, shape)}``."""
    out, start = {}, 0
    for key, sp in dict_space.spaces.items():
        n = int(np.prod(sp.shape))
        out[key] = (slice(start, start + n), sp.shape)
        start += n
    return out
