"""Open-loop schedules and hand-written state-feedback controllers of the control suite, and the
search that picks the best open-loop schedule on validation seeds.

The test a task of the suite must pass (``docs/control.md``): on validation seeds a
state-feedback controller beats the best open-loop schedule, with the paired 95% interval of the
per-seed difference above 0. An open-loop schedule is an action sequence fixed at reset: here a
function of the step number only (``OpenLoop``), since the tasks draw nothing the agent observes
at reset except a target, which the schedules may use.

* ``OpenLoop``: the action of step ``n`` is ``schedule(n)``; ``open_loop_basis`` the candidates
  of a task (constants, and switches from one uniform zeta to another at a step), and
  ``best_open_loop`` the one with the best mean return on given seeds.
* ``DisturbanceFeedback``: Disturbance-v1's controller: it finds the patch by the rate at which
  the elongation grid rises (box-filtered over 3 x 3 bins, the patch's size, and taken relative to
  the tissue's mean rise) and guards the regions around it with the strongest contraction.
"""
from __future__ import annotations

import itertools

import numpy as np

from .baselines import EnvSpec, Policy
from .rollouts import evaluate, make_env
from .schedules import Noise, region_distances, schedule_from_json


class OpenLoop(Policy):
    """The action sequence ``schedule(n)`` (n = 0, 1, ... steps since reset), whatever the
    tissue does: a uniform action ``a`` is ``lambda n: a``."""

    def __init__(self, spec: EnvSpec, schedule, name="open-loop"):
        super().__init__(spec)
        self.schedule = schedule
        self.name = name
        self.n = 0

    def reset(self, seed=None):
        self.n = 0

    def act(self, observation):
        a = np.broadcast_to(np.asarray(self.schedule(self.n), np.float32),
                            self.spec.action_shape).copy()
        self.n += 1
        return a


def uniform(a):
    """Schedule: action ``a`` everywhere at every step."""
    return lambda n: a


def switch(a_before, a_after, at):
    """Schedule: ``a_before`` everywhere for steps < ``at``, ``a_after`` from then on."""
    return lambda n: a_before if n < at else a_after


def open_loop_basis(levels=(-1.0, -0.5, 0.0, 0.5, 1.0), switch_steps=(5, 10, 15)) -> dict:
    """The candidate schedules, by name: every uniform level, and every switch from a level to
    a lower one (stronger contraction, since action -1 is zeta = -0.36) at each of
    ``switch_steps`` (a schedule that spends activity only from when a disturbance can have
    come)."""
    out = {f"uniform({a:+.2f})": uniform(a) for a in levels}
    for a, b in itertools.combinations(sorted(levels, reverse=True), 2):
        for k in switch_steps:
            out[f"switch({a:+.2f}->{b:+.2f}@{k})"] = switch(a, b, k)
    return out


def best_open_loop(env_id, env_kwargs, seeds, candidates=None, progress=None, by_index=False,
                   known=None):
    """(name, schedule, {name: mean return}) of the candidate (``open_loop_basis()``) with the
    best mean return over ``seeds``: the search is done on validation seeds only. ``known``:
    means already measured on the same seeds (by name), not run again."""
    candidates = open_loop_basis() if candidates is None else candidates
    known = {k: v for k, v in (known or {}).items() if k in candidates}
    env = make_env(env_id, env_kwargs)
    spec = EnvSpec.of(env)
    means = dict(known)
    try:
        items = [(k, v) for k, v in candidates.items() if k not in known]
        if progress is not None:
            items = progress(items, total=len(items))
        for name, sched in items:
            res = evaluate(OpenLoop(spec, sched, name), env_id, seeds=seeds, env=env,
                           by_index=by_index)
            means[name] = res.summary["return"][0]
    finally:
        env.close()
    best = max(means, key=means.get)
    return best, candidates[best], means


def _box3(x):
    """Mean over the periodic 3 x 3 neighbourhood of each bin."""
    return sum(np.roll(np.roll(x, i, 0), j, 1) for i in (-1, 0, 1) for j in (-1, 0, 1)) / 9.0


class DisturbanceFeedback(Policy):
    """Guard where the tissue stretches (Disturbance-v1).

    Every step: ``r`` = the elongation grid now minus ``lag`` steps ago, averaged over 3 x 3
    bins, minus its mean over the grid; where ``r`` exceeds ``delta`` the regions holding the
    bins within ``reach`` bins of its maximum are guarded (action ``guard``) for the rest of the
    episode, or for ``hold`` steps after their last trigger (a patch that moves); every other
    region gets ``free``. With ``unguarded_only`` the rise is looked for among the unguarded
    bins only, relative to their mean (a guarded region relaxes, and against the whole grid's
    mean the others would seem to rise: more than one patch, TwoDisturbances-v1). Its
    parameters are chosen on validation seeds (``docs/control.md``)."""

    name = "feedback"

    def __init__(self, spec: EnvSpec, delta=0.05, lag=2, free=1.0, guard=-1.0, reach=1,
                 hold=None, unguarded_only=False):
        super().__init__(spec)
        self.delta, self.lag, self.free, self.guard, self.reach = delta, lag, free, guard, reach
        self.hold, self.unguarded_only = hold, unguarded_only
        gy, gx = spec.grid
        ry, rx = spec.regions
        if gy % ry or gx % rx:
            raise ValueError(f"grid {spec.grid} must be a multiple of the regions {spec.regions}")
        self.by, self.bx = gy // ry, gx // rx
        self.reset()

    def reset(self, seed=None):
        self.history = []
        self.guarded = np.zeros(self.spec.regions, bool)
        self.last_trigger = np.full(self.spec.regions, -1)
        self.triggers = []  # the steps (since reset) at which it guarded
        self.n = -1

    def act(self, observation):
        self.n += 1
        e = self.spec.field(observation, "elongation").astype(float)
        self.history.append(e)
        if len(self.history) > self.lag:
            r = _box3(e - self.history[-1 - self.lag])
            if self.unguarded_only and self.guarded.any():
                # guarded regions relax, which would make the rest look as if it rose: look for
                # a rise among the unguarded bins only, relative to their own mean
                free = ~np.kron(self.guarded, np.ones((self.by, self.bx), bool))
                r = np.where(free, r - r[free].mean(), -np.inf) if free.any() else \
                    np.full_like(r, -np.inf)  # everything guarded: nothing left to find
            else:
                r -= r.mean()
            if r.max() > self.delta:
                gy, gx = r.shape
                y, x = np.unravel_index(int(np.argmax(r)), r.shape)
                self.triggers.append(self.n)
                for dy in range(-self.reach, self.reach + 1):
                    for dx in range(-self.reach, self.reach + 1):
                        region = ((y + dy) % gy) // self.by, ((x + dx) % gx) // self.bx
                        self.guarded[region] = True
                        self.last_trigger[region] = self.n
            self.history = self.history[-self.lag:]
        if self.hold is not None:
            self.guarded &= self.n - self.last_trigger < self.hold
        return np.where(self.guarded, self.guard, self.free).astype(np.float32)


class PlusCoreFeedback(Policy):
    """Passivate the +1 defects' cores (GlobalOrder-v1).

    Every step it reads the finder's table of the observation and gives action ``core``
    (default +1: zeta = 0, passive) to every region whose centre lies within ``radius`` of a
    +1 defect, and ``background`` (default 0: zeta = -0.18, the paper's) to every other region,
    with ``noise`` > 0 plus a uniform draw in [-noise, noise] per region, redrawn every
    ``noise_every`` steps from a generator seeded at ``reset(seed)``. A passive core slows the
    +1 defect's own active flow while the tissue around it keeps coarsening. Its parameters
    are chosen on validation seeds (``docs/control.md``)."""

    name = "feedback"

    def __init__(self, spec: EnvSpec, radius=3.0, core=1.0, background=0.0, noise=0.0,
                 noise_every=1):
        super().__init__(spec)
        if spec.route != "single":
            raise ValueError("PlusCoreFeedback reads the whole tissue's defect table: it runs "
                             "on the single-agent env only")
        self.radius, self.core, self.background = float(radius), float(core), float(background)
        self.noise, self.noise_every = float(noise), int(noise_every)
        self.reset()

    def reset(self, seed=None):
        self._n = 0
        self._bg = None if self.noise == 0 else \
            Noise(self.spec.regions, self.background, self.noise, self.noise_every, seed)

    def act(self, observation):
        if self._bg is None:
            out = np.full(self.spec.regions, self.background, np.float32)
        else:
            out = self._bg(self._n).copy()
        self._n += 1
        table = self.spec.field(observation, "defects")
        mask = self.spec.field(observation, "defect_mask") > 0
        plus = table[mask & (table[:, 0] > 0.5)]
        if len(plus):
            d = region_distances(self.spec, plus[:, 1:3] * np.asarray(self.spec.box))
            out[(d <= self.radius).any(axis=0)] = self.core
        return out


FEEDBACK = {"DisturbanceFeedback": DisturbanceFeedback, "PlusCoreFeedback": PlusCoreFeedback}


def reference_policies(path) -> dict:
    """``{name: env -> Policy}`` of a task folder's ``references.json`` (``models/<task>/``):
    ``open_loop`` (a name of ``open_loop_basis()``, or any name with its schedule as data in
    ``open_loop_schedule``) and ``feedback`` (``{"class": ...,
    "params": {...}}``), both chosen on validation seeds; ``{}`` if there is no such file."""
    import json
    from pathlib import Path

    path = Path(path)
    if not path.exists():
        return {}
    ref = json.loads(path.read_text())
    out = {}
    if "open_loop" in ref:
        name = ref["open_loop"]
        if "open_loop_schedule" in ref:  # stored as data (agents.schedules)
            sched = schedule_from_json(ref["open_loop_schedule"])
        else:
            sched = open_loop_basis()[name]
        out[f"best open-loop {name}"] = lambda env: OpenLoop(EnvSpec.of(env), sched, name)
    if "feedback" in ref:
        cls, params = FEEDBACK[ref["feedback"]["class"]], ref["feedback"]["params"]
        out["feedback"] = lambda env: cls(EnvSpec.of(env), **params)
    return out
