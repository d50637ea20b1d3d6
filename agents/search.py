"""The open-loop basis of GlobalOrder-v1 and a black-box search (CMA-ES, the ``cma`` package)
over piecewise-linear schedules; the schedules themselves (``Piecewise``, ``Pattern``,
``Noise``, stored as data) are in ``agents.schedules`` and re-exported here.

An open-loop schedule fixes every action at reset: here a function of the step number (and of
nothing the tissue does).

* ``islands(spec, spacing, radius)``: passive disks on a lattice, a ``Pattern``.
* ``global_order_basis(spec, horizon)``: uniform levels, anneals, passive islands on a lattice
  (the open-loop counterpart of passivating the +1 cores) and noise schedules.
* ``cma_search``: CMA-ES over the knots of ``Piecewise`` by mean return on validation seeds.
"""
from __future__ import annotations

import numpy as np

from .baselines import EnvSpec
from .controllers import OpenLoop
from .rollouts import evaluate, make_env
from .schedules import Noise, Pattern, Piecewise, region_distances, schedule_from_json  # noqa: F401


def islands(spec: EnvSpec, spacing: float, radius: float, inside=1.0, outside=0.0) -> Pattern:
    """Regions within ``radius`` of the points of a square lattice of ``spacing`` (from the
    origin, as many as fit the box evenly) get ``inside`` (+1: passive), the others
    ``outside`` (0: zeta = -0.18)."""
    box = np.asarray(spec.box, float)
    nx, ny = (max(1, int(round(b / spacing))) for b in box)
    xs, ys = np.meshgrid((np.arange(nx) + 0.5) * box[0] / nx, (np.arange(ny) + 0.5) * box[1] / ny)
    d = region_distances(spec, np.stack([xs.ravel(), ys.ravel()], axis=1))
    return Pattern(np.where((d <= radius).any(axis=0), inside, outside))


def global_order_basis(spec: EnvSpec, horizon: int) -> dict:
    """GlobalOrder-v1's open-loop candidates, by name: uniform actions -1 to 1 in steps of 0.25
    (zeta -0.36 to 0), anneals between -0.5 and 0.5 and between 0 and +-1 (either way),
    passive islands of radius 2 and 3 on lattices of spacing 8 and 12 in zeta = -0.18, and six
    ``Noise`` schedules (seed 0) around -0.18 and +-0.09 of it."""
    out = {f"uniform({a:+.2f})": Piecewise([a], horizon) for a in np.arange(-1.0, 1.01, 0.25)}
    for a, b in ((-0.5, 0.5), (0.5, -0.5), (0.0, 1.0), (1.0, 0.0), (0.0, -1.0), (-1.0, 0.0)):
        out[f"anneal({a:+.2f}->{b:+.2f})"] = Piecewise([a, b], horizon)
    for spacing in (8.0, 12.0):
        for radius in (2.0, 3.0):
            out[f"islands(s{spacing:g},r{radius:g})"] = islands(spec, spacing, radius)
    # noise in the activity speeds coarsening (added after the first check, docs/control.md)
    for mean, amplitude, every in ((0.0, 1.0, 1), (0.0, 1.0, 4), (0.0, 1.0, 20), (0.0, 0.5, 1),
                                   (-0.5, 0.5, 1), (0.5, 0.5, 1)):
        out[f"noise(m{mean:+.2f},a{amplitude:.2f},e{every})"] = Noise(spec.action_shape, mean,
                                                                       amplitude, every, 0)
    return out


def cma_search(env_id, env_kwargs, seeds, horizon, knots=5, x0=0.0, sigma0=0.3, popsize=6,
               generations=6, seed=0, progress=None, by_index=False):
    """CMA-ES (``cma``) over the ``knots`` actions of a ``Piecewise`` schedule, maximising the
    mean return over ``seeds`` (``by_index``: bank states, ``rollouts.run_episode``); starts
    at ``x0`` everywhere with step ``sigma0`` (action units), bounds [-1, 1]. Returns
    ``(best Piecewise, its mean return, history)``, the history one row (generation, best mean
    so far, the generation's mean) per generation."""
    import cma

    env = make_env(env_id, env_kwargs)
    spec = EnvSpec.of(env)
    cache = {}

    def mean_return(x):
        key = tuple(np.round(np.clip(x, -1.0, 1.0), 6))
        if key not in cache:
            sched = Piecewise(key, horizon)
            res = evaluate(OpenLoop(spec, sched, "cma"), env_id, seeds=seeds, env=env,
                           by_index=by_index)
            cache[key] = res.summary["return"][0]
        return cache[key]

    es = cma.CMAEvolutionStrategy([float(x0)] * knots, sigma0,
                                  {"bounds": [-1.0, 1.0], "popsize": popsize, "seed": seed + 1,
                                   "verbose": -9})
    history = []
    try:
        for g in range(generations):
            xs = es.ask()
            values = [mean_return(x) for x in xs]
            es.tell(xs, [-v for v in values])
            best = max(cache, key=cache.get)
            history.append((g, cache[best], float(np.mean(values))))
            if progress is not None:
                progress(f"  CMA-ES generation {g}: best {cache[best]:.4f}, "
                         f"generation mean {np.mean(values):.4f}")
    finally:
        env.close()
    best = max(cache, key=cache.get)
    return Piecewise(best, horizon), cache[best], history
