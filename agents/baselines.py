"""Baseline controllers of the vertex-model tasks, all with one interface: ``act(observation) ->
action``.

* ``ConstantZeta``: the same zeta everywhere, at every step (default: the scene's zeta, the
  paper's unmodulated tissue, -0.18).
* ``RandomZeta``: uniform random actions (its own RNG, re-seeded by ``reset(seed)``).
* ``FeedbackController``: a hand-written rule that reads the observation: on the Nematic tasks,
  stronger activity where the local order is low (along the requested direction on
  NematicDirected); on DefectPlacement, a disk of strong activity around the target in passive
  tissue (the pattern of ``examples/scripted_defect.py``).
* ``SB3Policy``: a trained stable-baselines3 model behind the same interface.

A policy is built for an env (``make_policy(name, env)``), single-agent (a Gymnasium env of
``vertex_env.envs``, flat or Dict observations) or multi-agent (a ``vertex_env.marl`` parallel
env; then ``act`` takes one agent's observation and returns its ``(1,)`` action). What a policy
needs to know about the env (shapes, layout, zeta range, region geometry) is read once into an
``EnvSpec``; the policies never touch the simulation.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


# ---------------------------------------------------------------------------- what a policy sees
@dataclass
class EnvSpec:
    """The facts about an env a policy needs (``EnvSpec.of(env)``)."""

    route: str                      # "single" (Gymnasium env) or "marl" (parallel env)
    task: str                       # Gymnasium id, e.g. "vertex_env/Nematic-v1"
    action_shape: tuple
    zeta_range: tuple
    scene_zeta: float
    box: np.ndarray                 # box of the scene at make time (x, y)
    regions: tuple                  # (ry, rx)
    grid: tuple                     # (gy, gx)
    layout: dict | None             # key -> (slice, shape) of a flat observation; None for Dict
    window: int = 0                 # marl: bins around the region in the agent's window
    bins: tuple = (1, 1)            # marl: bins of the grid per region (by, bx)

    @classmethod
    def of(cls, env) -> "EnvSpec":
        if hasattr(env, "possible_agents"):  # a vertex_env.marl parallel env
            task = env.task
            lay = env.layout if env.marl_config["flat"] else None
            return cls("marl", env.task_name, (1,), tuple(task.config["zeta_range"]),
                       float(task.scene.zeta), np.asarray(task.scene.box, float),
                       tuple(task.config["regions"]), tuple(task.config["grid"]), lay,
                       env.window, tuple(env.bins))
        u = env.unwrapped
        lay = u.flat_layout if u.config["flat"] else None
        return cls("single", u.name, tuple(u.action_space.shape),
                   tuple(u.config["zeta_range"]), float(u.scene.zeta),
                   np.asarray(u.scene.box, float), tuple(u.config["regions"]),
                   tuple(u.config["grid"]), lay)

    def field(self, observation, key):
        """Entry ``key`` of an observation (flat or Dict)."""
        if self.layout is None:
            return np.asarray(observation[key])
        where, shape = self.layout[key]
        return np.asarray(observation)[where].reshape(shape)

    def action_for_zeta(self, zeta):
        """The action (clipped to [-1, 1]) that applies ``zeta`` (``vertex_env.envs.ZetaMap``)."""
        from vertex_env.envs.zeta import ZetaMap

        return ZetaMap(self.zeta_range).normalised(zeta)


class Policy:
    """The interface: ``act(observation) -> action``; ``reset(seed)`` at the start of an
    episode (optional state, RNG); ``name`` for tables."""

    name = "policy"

    def __init__(self, spec: EnvSpec):
        self.spec = spec

    def reset(self, seed=None):
        pass

    def act(self, observation):
        raise NotImplementedError

    def act_batch(self, observations):
        """Actions of many observations (the agents of a parallel env), stacked."""
        return np.stack([self.act(o) for o in observations])


# ---------------------------------------------------------------------------- baselines
class ConstantZeta(Policy):
    """The same ``zeta`` in every region at every step; default the scene's zeta (-0.18)."""

    name = "constant"

    def __init__(self, spec: EnvSpec, zeta: float | None = None):
        super().__init__(spec)
        self.zeta = spec.scene_zeta if zeta is None else float(zeta)
        a = spec.action_for_zeta(self.zeta)
        self._action = np.full(spec.action_shape, a, np.float32)

    def act(self, observation):
        return self._action.copy()


class RandomZeta(Policy):
    """Uniform actions in [-1, 1], from an RNG re-seeded by ``reset(seed)``."""

    name = "random"

    def __init__(self, spec: EnvSpec, seed: int = 0):
        super().__init__(spec)
        self._rng = np.random.default_rng(seed)

    def reset(self, seed=None):
        if seed is not None:
            self._rng = np.random.default_rng(seed)

    def act(self, observation):
        return self._rng.uniform(-1.0, 1.0, self.spec.action_shape).astype(np.float32)


class FeedbackController(Policy):
    """A hand-written rule that reads the observation (no learning).

    Nematic tasks: per region, the local order ``q`` = norm of the mean of the (Qxx, Qxy) bins
    of the region (NematicDirected: their projection on the requested direction, negative read
    as 0); ``zeta = zeta_active + (zeta_calm - zeta_active) * min(1, q / q_saturation)``: the
    most active end of the range where the tissue is disordered, the calm value (default the
    scene's zeta) once it is ordered.

    DefectPlacement: the regions whose centre lies within ``radius`` of the target get
    ``zeta_active``; the others the passive end of the range (so the active disk wraps its
    directors into a +1 defect at its centre).
    """

    name = "feedback"

    def __init__(self, spec: EnvSpec, q_saturation: float = 0.5, zeta_active=None,
                 zeta_calm=None, radius: float = 4.0):
        super().__init__(spec)
        lo, hi = spec.zeta_range
        self.zeta_active = lo if zeta_active is None else float(zeta_active)
        self.zeta_calm = spec.scene_zeta if zeta_calm is None else float(zeta_calm)
        self.zeta_passive = hi
        self.q_saturation = float(q_saturation)
        self.radius = float(radius)
        self.placement = "DefectPlacement" in spec.task
        ry, rx = spec.regions
        i, j = np.divmod(np.arange(ry * rx), rx)
        self._centres = np.stack([(j + 0.5) / rx, (i + 0.5) / ry], axis=1)  # box fractions

    def _zeta_from_order(self, q):
        f = np.clip(q / self.q_saturation, 0.0, 1.0)
        return self.zeta_active + (self.zeta_calm - self.zeta_active) * f

    def _order(self, nem, observation):
        """``nem``: (2, ..., bins) -> local order over the last axis."""
        mean = nem.mean(axis=-1)
        try:
            u = self.spec.field(observation, "direction")
        except (KeyError, IndexError):
            return np.hypot(mean[0], mean[1])
        return np.maximum(0.0, mean[0] * u[0] + mean[1] * u[1])

    def act(self, observation):
        spec = self.spec
        if spec.route == "marl":
            return self._act_agent(observation)
        if self.placement:
            target = spec.field(observation, "target")
            d = self._centres - target
            d -= np.round(d)
            dist = np.hypot(d[:, 0] * spec.box[0], d[:, 1] * spec.box[1])
            zeta = np.where(dist <= self.radius, self.zeta_active, self.zeta_passive)
            return spec.action_for_zeta(zeta.reshape(spec.regions)).astype(np.float32)
        nem = spec.field(observation, "nematic")  # (2, gy, gx)
        (gy, gx), (ry, rx) = spec.grid, spec.regions
        by, bx = gy // ry, gx // rx
        # (2, ry, by, rx, bx) -> (2, ry, rx, by * bx)
        blocks = nem[:, : ry * by, : rx * bx].reshape(2, ry, by, rx, bx)
        blocks = blocks.transpose(0, 1, 3, 2, 4).reshape(2, ry, rx, by * bx)
        zeta = self._zeta_from_order(self._order(blocks, observation))
        return spec.action_for_zeta(zeta).astype(np.float32)

    def _act_agent(self, observation):
        spec = self.spec
        if self.placement:
            off = spec.field(observation, "target_offset") * spec.box / 2.0
            inside = np.hypot(off[0], off[1]) <= self.radius
            zeta = self.zeta_active if inside else self.zeta_passive
            return np.array([spec.action_for_zeta(zeta)], np.float32)
        w, (by, bx) = spec.window, spec.bins
        nem = spec.field(observation, "nematic")[:, w:w + by, w:w + bx].reshape(2, -1)
        zeta = self._zeta_from_order(self._order(nem, observation))
        return np.array([spec.action_for_zeta(zeta)], np.float32).reshape(1)


class SB3Policy(Policy):
    """A trained stable-baselines3 model (``model.predict``, deterministic by default).

    ``normalizer``: the ``VecNormalize`` statistics the model was trained with (saved beside
    it as ``vecnormalize.pkl``); observations are normalised with them before ``predict``."""

    name = "sb3"

    def __init__(self, spec: EnvSpec, model, deterministic: bool = True, name: str | None = None,
                 normalizer=None):
        super().__init__(spec)
        self.model = model
        self.deterministic = deterministic
        self.normalizer = normalizer
        if name is not None:
            self.name = name

    def _normalise(self, observation):
        return observation if self.normalizer is None else \
            self.normalizer.normalize_obs(observation)

    def act(self, observation):
        action, _ = self.model.predict(self._normalise(observation),
                                       deterministic=self.deterministic)
        return np.asarray(action, np.float32)

    def act_batch(self, observations):
        action, _ = self.model.predict(self._normalise(np.stack(observations)),
                                       deterministic=self.deterministic)
        return np.asarray(action, np.float32)


BASELINES = {"constant": ConstantZeta, "random": RandomZeta, "feedback": FeedbackController}


def make_policy(name: str, env, **kwargs) -> Policy:
    """A baseline by name (``constant``, ``random``, ``feedback``) for ``env``."""
    if name not in BASELINES:
        raise ValueError(f"unknown baseline {name!r}; baselines are {sorted(BASELINES)}")
    return BASELINES[name](EnvSpec.of(env), **kwargs)
