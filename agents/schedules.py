"""Open-loop schedules as data: functions of the step number that are written to and read from
JSON (``to_json`` / ``schedule_from_json``), so that a task's best open-loop schedule is stored
beside its models (``models/<task>/references.json``) and replayed; and the distances from
points to the action grid's region centres that spatial patterns and controllers use.

* ``Piecewise(actions, horizon)``: one action for every region, linear between knots;
* ``Pattern(actions)``: the same spatial action array at every step;
* ``Noise(shape, mean, amplitude, every, seed)``: a fixed sequence of random patterns.
"""
from __future__ import annotations

import numpy as np


def region_distances(spec, points) -> np.ndarray:
    """(len(points), ry, rx): minimum-image distance from each point (x, y) to every region
    centre of the action grid of ``spec`` (an ``EnvSpec``; row 0 at the bottom)."""
    from vertex_env.marl.local import region_centres

    box = np.asarray(spec.box, float)
    centres = region_centres(box, spec.regions)  # (n, 2), row-major
    d = centres[None, :, :] - np.asarray(points, float).reshape(-1, 1, 2)
    d -= box * np.round(d / box)
    return np.hypot(d[..., 0], d[..., 1]).reshape((-1, *spec.regions))


class Piecewise:
    """Schedule: the action of step ``n`` is linear between knots ``actions`` placed at steps
    ``0, ..., horizon - 1`` evenly (clipped to [-1, 1]), the same in every region."""

    def __init__(self, actions, horizon):
        self.actions = np.clip(np.asarray(actions, float).ravel(), -1.0, 1.0)
        self.horizon = int(horizon)
        if len(self.actions) == 0 or self.horizon < 1:
            raise ValueError("Piecewise needs at least one knot and a horizon of 1 step or more")
        self.steps = np.linspace(0.0, self.horizon - 1.0, len(self.actions))

    def __call__(self, n):
        if len(self.actions) == 1:
            return float(self.actions[0])
        return float(np.interp(n, self.steps, self.actions))

    def to_json(self) -> dict:
        return {"kind": "piecewise", "actions": self.actions.tolist(), "horizon": self.horizon}


class Pattern:
    """Schedule: the spatial action array ``actions`` (the env's action shape) at every step."""

    def __init__(self, actions):
        self.actions = np.clip(np.asarray(actions, np.float32), -1.0, 1.0)

    def __call__(self, n):
        return self.actions

    def to_json(self) -> dict:
        return {"kind": "pattern", "actions": self.actions.tolist()}


class Noise:
    """Schedule: every region's action drawn uniformly in [mean - amplitude, mean + amplitude]
    (clipped to [-1, 1]) and redrawn every ``every`` steps, from a generator seeded with
    ``seed``: a fixed sequence of patterns, the same whatever the tissue does (the random
    policy is ``Noise(shape, 0, 1, 1, s)`` with a seed of its own per episode)."""

    def __init__(self, shape, mean=0.0, amplitude=1.0, every=1, seed=0):
        self.shape, self.mean, self.amplitude = tuple(shape), float(mean), float(amplitude)
        self.every, self.seed = int(every), None if seed is None else int(seed)
        if self.every < 1 or self.amplitude < 0:
            raise ValueError("Noise needs every >= 1 and amplitude >= 0")
        self._drawn = []  # pattern k holds for steps [k every, (k + 1) every)
        self._rng = np.random.default_rng(self.seed)

    def __call__(self, n):
        k = int(n) // self.every
        while len(self._drawn) <= k:
            u = self._rng.uniform(-1.0, 1.0, self.shape)
            self._drawn.append(np.clip(self.mean + self.amplitude * u, -1.0, 1.0)
                               .astype(np.float32))
        return self._drawn[k]

    def to_json(self) -> dict:
        return {"kind": "noise", "shape": list(self.shape), "mean": self.mean,
                "amplitude": self.amplitude, "every": self.every, "seed": self.seed}


def schedule_from_json(data: dict):
    """The schedule ``to_json`` wrote."""
    if data["kind"] == "noise":
        return Noise(data["shape"], data["mean"], data["amplitude"], data["every"], data["seed"])
    if data["kind"] == "piecewise":
        return Piecewise(data["actions"], data["horizon"])
    if data["kind"] == "pattern":
        return Pattern(data["actions"])
    raise ValueError(f"unknown schedule kind {data['kind']!r}")
