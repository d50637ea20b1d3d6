"""Short horizon: trajectory error against a fine RK4 reference over a window without topology
changes, for every scheme and step size, and the convergence order each scheme reaches.

Two windows:

* ``smooth_window``: an affinely stretched hexagonal tissue (every cell clearly elongated, so no
  director can flip) with the coupling on and no T1: the right-hand side is smooth, and each
  scheme shows its nominal order.
* ``paper_window`` (named ``paper-<seed>``): the paper's scene (p0 = 3.2, zeta = -0.18) run
  with its own numerics (Euler, dt = 0.01, T1 on) to some time, then continued without T1 over
  a window in which no junction of the reference gets shorter than l0 (so the paper's model
  would make no T1 there either).
  Many cells are close to isotropic; a director turns through 90 degrees when its cell passes
  through isotropy, so the active right-hand side is not smooth, and every scheme falls to
  order ~1. The window search and a probe run (RK4 at ``probe_dt``, sampled every 0.01) record
  how many such director jumps the window holds.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..mesh.build import hexagonal_lattice
from ..scene import Scene
from ..simulation import NumericalInstabilityError, Simulation
from .common import NOMINAL_ORDER, cpu_seconds, fit_order, position_error, tension_error, warm_up

NO_T1 = ("area", "perimeter", "shape_tension")
# errors count towards an order only above this multiple of the reference's own error
# |ref(dt_ref) - ref(2 dt_ref)| (for a first-order reference that is about its true error)
FLOOR_FACTOR = 3.0
SAMPLE = 0.01  # sampling interval of the probe runs
JUMP = math.pi / 4  # a director turning by more than this within one sample is a "jump"

SHORT_COLUMNS = ("window", "scheme", "dt", "tolerance", "steps", "mean_step", "position_error",
                 "tension_error", "cpu_s_per_t", "cpu_s", "repeats", "cells", "status")
ORDER_COLUMNS = ("window", "scheme", "nominal_order", "position_order", "tension_order",
                 "points", "fitted_against", "floor")
WINDOW_COLUMNS = ("window", "description", "cells", "t_start", "duration", "reference_dt",
                  "reference_self_error", "min_junction_length", "min_elongation",
                  "director_jumps", "cells_with_jumps")


@dataclass
class Window:
    """A start state (a simulation without T1) and the length of the window that follows."""

    name: str
    start: Simulation
    duration: float
    description: str
    t_start: float = 0.0
    min_junction_length: float = float("nan")
    min_elongation: float = float("nan")
    director_jumps: int = 0
    cells_with_jumps: int = 0

    def scene(self, scheme, dt, tolerance=None) -> Scene:
        fields = dict(integrator=scheme, dt=dt)
        if tolerance is not None:
            fields["tolerance"] = tolerance
        return self.start.scene.replace(**fields)


def probe(start: Simulation, duration: float, dt: float = 1e-3):
    """Run RK4 at ``dt`` from ``start`` for ``duration``, sampling every 0.01: the shortest live
    junction, the least elongated cell, the director jumps (> 45 degrees within one sample),
    and the number of cells that jumped."""
    sim = start.copy(start.scene.replace(integrator="rk4", dt=dt))
    geom = sim.geometry()
    min_len = float(geom.length[sim.junction_alive].min())
    min_kappa = float(geom.elongation.min())
    psi = 0.5 * np.arctan2(geom.director[:, 1], geom.director[:, 0])
    jumps = 0
    jumped = np.zeros(len(psi), bool)
    n = int(round(duration / SAMPLE))
    sample = duration / n
    for _ in range(n):
        sim.step(sim.scene.steps_in(sample))
        geom = sim.geometry()
        min_len = min(min_len, float(geom.length[sim.junction_alive].min()))
        min_kappa = min(min_kappa, float(geom.elongation.min()))
        new = 0.5 * np.arctan2(geom.director[:, 1], geom.director[:, 0])
        d = new - psi
        d -= math.pi * np.rint(d / math.pi)
        big = np.abs(d) > JUMP
        jumps += int(big.sum())
        jumped |= big
        psi = new
    return min_len, min_kappa, jumps, int(jumped.sum())


def stretched_tiling(n: int = 12, stretch: float = 1.3, noise: float = 0.03, seed: int = 1):
    """A hexagonal n x n tiling stretched by ``stretch`` along x (and 1/stretch along y, so
    every cell keeps area 1), every vertex moved by up to ``noise``."""
    vertices, cells, box = hexagonal_lattice(n, n)
    factor = np.array([stretch, 1.0 / stretch])
    rng = np.random.default_rng(seed)
    vertices = vertices * factor + rng.uniform(-noise, noise, vertices.shape)
    return vertices, cells, box * factor


def smooth_window(n: int = 12, stretch: float = 1.3, zeta: float = -0.3, p0: float = 3.2,
                  duration: float = 1.0, seed: int = 1, probe_dt: float = 1e-3) -> Window:
    """The smooth window of ``tests/integrators``: every cell elongated, coupling on, no T1."""
    vertices, cells, box = stretched_tiling(n, stretch, seed=seed)
    scene = Scene(nx=n, ny=n, p0=p0, zeta=zeta, effects=NO_T1)
    start = Simulation.from_cells(vertices, cells, box, scene)
    w = Window("smooth", start, duration,
               f"{n}x{n} hexagonal tissue stretched {stretch:g}x along x, p0 = {p0:g}, "
               f"zeta = {zeta:g}, no T1")
    w.min_junction_length, w.min_elongation, w.director_jumps, w.cells_with_jumps = probe(
        start, duration, probe_dt)
    return w


def paper_window(n: int = 16, seed: int = 0, p0: float = 3.2, zeta: float = -0.18,
                 t_start: float = 50.0, search_step: float = 5.0, max_tries: int = 40,
                 duration: float = 1.0, probe_dt: float = 1e-3, log=None) -> Window:
    """The paper's scene at the first time >= ``t_start`` (in steps of ``search_step``) after
    which the no-T1 continuation keeps every junction longer than l0 for ``duration``.

    Falls back to the candidate with the longest shortest junction if none qualifies within
    ``max_tries`` (the description says so).
    """
    base = Simulation(Scene(nx=n, ny=n, p0=p0, zeta=zeta, seed=seed))
    l0 = base.scene.l0
    base.run(t_start)
    best = None
    for _ in range(max_tries):
        start = base.copy(base.scene.replace(effects=NO_T1))
        stats = probe(start, duration, probe_dt)
        if best is None or stats[0] > best[1][0]:
            best = (start, stats, base.t)
        if log:
            log(f"  paper window: t = {base.t:g}, shortest junction {stats[0]:.4f} "
                f"({'clean' if stats[0] > l0 else 'a junction collapses'})")
        if stats[0] > l0:
            break
        base.run(search_step)
    start, stats, t0 = best
    clean = stats[0] > l0
    w = Window(f"paper-{seed}", start, duration,
               f"{n}x{n} paper scene (p0 = {p0:g}, zeta = {zeta:g}, seed {seed}) after t = {t0:g} "
               f"of Euler dt = 0.01 with T1, continued without T1"
               + ("" if clean else "; NO window without a junction below l0 was found"),
               t_start=t0)
    w.min_junction_length, w.min_elongation, w.director_jumps, w.cells_with_jumps = stats
    return w


def _timed_window(window: Window, scene: Scene, min_cpu=0.2, max_repeats=5):
    """Run the window under ``scene``; median CPU seconds over repeats (at least 3 unless one
    run takes over 2 s). Returns (simulation, median cpu, repeats, status)."""
    times = []
    result = None
    while True:
        sim = window.start.copy(scene)
        try:
            _, c = cpu_seconds(lambda: sim.run(window.duration))
        except NumericalInstabilityError as exc:
            return None, float("nan"), len(times) + 1, f"failed at t = {exc.time:.4g}: {exc.reason}"
        times.append(c)
        result = result or sim
        if c > 2.0 or len(times) >= max_repeats or (len(times) >= 3 and sum(times) >= min_cpu):
            break
    return result, float(np.median(times)), len(times), "ok"


def run_window(window: Window, dts, tolerances=(), reference_dt=1e-4,
               schemes=("euler", "heun", "rk4"), adaptive_dt=0.1, log=None):
    """Rows (dicts of ``SHORT_COLUMNS``) for every scheme and step size in one window, and the
    window's description row (``WINDOW_COLUMNS``)."""
    warm_up()
    ref = window.start.copy(window.scene("rk4", reference_dt)).run(window.duration)
    check = window.start.copy(window.scene("rk4", 2 * reference_dt)).run(window.duration)
    self_error = max(position_error(ref, check), tension_error(ref, check))
    cells = window.start.scene.n_cells
    runs = [(s, dt, None) for s in schemes for dt in dts]
    runs += [("adaptive", adaptive_dt, tol) for tol in tolerances]
    rows = []
    for scheme, dt, tol in runs:
        sim, cpu, repeats, status = _timed_window(window, window.scene(scheme, dt, tol))
        ok = sim is not None
        steps = sim.steps - window.start.steps if ok else -1
        row = dict(window=window.name, scheme=scheme, dt=dt,
                   tolerance=tol if tol is not None else float("nan"), steps=steps,
                   mean_step=window.duration / steps if ok and steps > 0 else float("nan"),
                   position_error=position_error(sim, ref) if ok else float("nan"),
                   tension_error=tension_error(sim, ref) if ok else float("nan"),
                   cpu_s_per_t=cpu / window.duration, cpu_s=cpu, repeats=repeats, cells=cells,
                   status=status)
        rows.append(row)
        if log:
            label = f"tol {tol:g}" if tol is not None else f"dt {dt:g}"
            log(f"  {window.name:>6} {scheme:>8} {label:>10}: position error "
                f"{row['position_error']:.3g}, tension error {row['tension_error']:.3g}, "
                f"{row['cpu_s_per_t']:.3g} cpu s per unit t ({status})")
    meta = dict(window=window.name, description=window.description, cells=cells,
                t_start=window.t_start, duration=window.duration, reference_dt=reference_dt,
                reference_self_error=self_error, min_junction_length=window.min_junction_length,
                min_elongation=window.min_elongation, director_jumps=window.director_jumps,
                cells_with_jumps=window.cells_with_jumps)
    return rows, meta


def convergence_orders(rows, metas):
    """Measured order per window and scheme: the slope of log(error) against log(dt) (fixed
    steps) or against log(mean accepted step) (adaptive), over the points whose error is above
    ``FLOOR_FACTOR`` times the reference's own error (and 1e-12). With two or more paper
    windows, a row "paper (median)" gives the median order over them."""
    out = []
    for meta in metas:
        floor = max(FLOOR_FACTOR * meta["reference_self_error"], 1e-12)
        for scheme in NOMINAL_ORDER:
            mine = [r for r in rows if r["window"] == meta["window"] and r["scheme"] == scheme
                    and r["status"] == "ok"]
            if len(mine) < 2:
                continue
            x = [r["mean_step"] if scheme == "adaptive" else r["dt"] for r in mine]
            p, n_p = fit_order(x, [r["position_error"] for r in mine], floor)
            g, _ = fit_order(x, [r["tension_error"] for r in mine], floor)
            out.append(dict(window=meta["window"], scheme=scheme,
                            nominal_order=NOMINAL_ORDER[scheme], position_order=p,
                            tension_order=g, points=n_p,
                            fitted_against="mean accepted step" if scheme == "adaptive" else "dt",
                            floor=floor))
    paper = [o for o in out if o["window"].startswith("paper")]
    if len({o["window"] for o in paper}) >= 2:
        for scheme in NOMINAL_ORDER:
            mine = [o for o in paper if o["scheme"] == scheme]
            p = [o["position_order"] for o in mine if np.isfinite(o["position_order"])]
            g = [o["tension_order"] for o in mine if np.isfinite(o["tension_order"])]
            if mine:
                out.append(dict(window="paper (median)", scheme=scheme,
                                nominal_order=NOMINAL_ORDER[scheme],
                                position_order=float(np.median(p)) if p else float("nan"),
                                tension_order=float(np.median(g)) if g else float("nan"),
                                points=len(p), fitted_against=f"median over {len(p)} windows",
                                floor=float("nan")))
    return out


def _kind(window_name):
    return window_name.split("-")[0]


def short_horizon(windows, dts, tolerances=None, reference_dt=1e-4, log=None):
    """Run every window. ``tolerances`` maps a window kind ("smooth", "paper") to its adaptive
    tolerances; ``reference_dt`` is one step or such a mapping. Returns (rows, window rows,
    order rows)."""
    tolerances = tolerances or {}
    rows, metas = [], []
    for w in windows:
        ref_dt = reference_dt.get(_kind(w.name), 1e-4) if isinstance(reference_dt, dict) \
            else reference_dt
        r, m = run_window(w, dts, tolerances.get(_kind(w.name), ()), ref_dt, log=log)
        rows += r
        metas.append(m)
    return rows, metas, convergence_orders(rows, metas)
