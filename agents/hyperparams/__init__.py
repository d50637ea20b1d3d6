"""Hyperparameters per task in YAML, in the format of rl-baselines3-zoo (``ppo.yml``,
``sac.yml`` beside this file).

``load(algo, env_id, path=None)`` returns the entry of ``env_id`` (or ``default``) split into
what ``train.py`` needs: ``{"n_envs", "n_timesteps", "policy", "normalize" (dict of
VecNormalize arguments or None), "env_kwargs", "algo_kwargs"}``. Strings in the zoo's small
language are understood: ``"dict(net_arch=[64, 64], log_std_init=-2)"`` (also
``net_arch=dict(pi=[..], vf=[..])`` and ``activation_fn=nn.ReLU`` / ``nn.Tanh``), and linear
schedules ``lin_3e-4`` (from the value down to 0 over training). Nothing is ``eval``-ed: the
strings are parsed with ``ast`` and only these forms are accepted.
"""
from __future__ import annotations

import ast
from pathlib import Path

HERE = Path(__file__).resolve().parent
META_KEYS = ("n_envs", "n_timesteps", "policy", "normalize", "env_kwargs")
ACTIVATIONS = {"nn.ReLU": "ReLU", "nn.Tanh": "Tanh", "nn.ELU": "ELU", "nn.LeakyReLU": "LeakyReLU"}


def _value(node):
    if isinstance(node, ast.Constant):
        return node.value
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
        return -_value(node.operand)
    if isinstance(node, (ast.List, ast.Tuple)):
        return [_value(e) for e in node.elts]
    if isinstance(node, ast.Dict):
        return {_value(k): _value(v) for k, v in zip(node.keys, node.values)}
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "dict":
        return {kw.arg: _value(kw.value) for kw in node.keywords}
    if isinstance(node, ast.Attribute) and ast.unparse(node) in ACTIVATIONS:
        import torch.nn as nn

        return getattr(nn, ACTIVATIONS[ast.unparse(node)])
    if isinstance(node, ast.Name) and node.id in ("True", "False", "None"):
        return {"True": True, "False": False, "None": None}[node.id]
    raise ValueError(f"hyperparameters: cannot read {ast.unparse(node)!r} (only numbers, "
                     f"strings, lists, dict(...) and {sorted(ACTIVATIONS)} are understood)")


def parse_dict(text: str) -> dict:
    """``"dict(a=1, b=[2, 3])"`` -> ``{"a": 1, "b": [2, 3]}`` (no eval)."""
    tree = ast.parse(text.strip(), mode="eval").body
    out = _value(tree)
    if not isinstance(out, dict):
        raise ValueError(f"hyperparameters: expected dict(...), got {text!r}")
    return out


def linear_schedule(initial: float):
    """SB3 schedule: ``initial * progress_remaining`` (1 at the start, 0 at the end)."""
    initial = float(initial)

    def schedule(progress_remaining: float) -> float:
        return progress_remaining * initial

    schedule.initial = initial
    return schedule


def _resolve(key, value):
    if isinstance(value, str) and value.startswith("lin_"):
        return linear_schedule(float(value[4:]))
    if key == "policy_kwargs" and isinstance(value, str):
        return parse_dict(value)
    return value


def path_for(algo: str) -> Path:
    return HERE / f"{algo.lower()}.yml"


def read(path) -> dict:
    import yaml

    with open(path) as f:
        data = yaml.safe_load(f) or {}
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a mapping of env ids to hyperparameters")
    return data


def load(algo: str, env_id: str, path=None, overrides: dict | None = None) -> dict:
    """The hyperparameters of ``env_id`` for ``algo`` (see the module docstring); ``overrides``
    replace single keys (``policy_kwargs`` and ``env_kwargs`` are merged key by key)."""
    path = Path(path) if path is not None else path_for(algo)
    data = read(path)
    entry = dict(data.get(env_id, data.get("default", {})))
    for key, value in (overrides or {}).items():
        if key in ("policy_kwargs", "env_kwargs") and isinstance(value, dict):
            base = entry.get(key, {})
            base = parse_dict(base) if isinstance(base, str) else dict(base or {})
            entry[key] = {**base, **value}
        else:
            entry[key] = value
    normalize = entry.get("normalize", False)
    if isinstance(normalize, str):
        normalize = parse_dict(normalize)
    elif normalize is True:
        normalize = {}
    elif not normalize:
        normalize = None
    out = {"n_envs": int(entry.get("n_envs", 1)),
           "n_timesteps": int(float(entry.get("n_timesteps", 1e5))),
           "policy": entry.get("policy", "MlpPolicy"),
           "normalize": normalize,
           "env_kwargs": dict(entry.get("env_kwargs") or {}),
           "algo_kwargs": {k: _resolve(k, v) for k, v in entry.items() if k not in META_KEYS},
           "source": str(path)}
    return out
