"""Authority of open-loop activity patterns on the paper's time scales (issue 27, item 1): what
fixed patterns of zeta in [-0.36, 0] do to +1 defects and nematic order over long horizons, so
that later work can see where feedback is needed.

    python scripts/authority.py all --out DIR [--workers N] [--seeds A-B] [--patterns a,b]
    python scripts/authority.py --report --out DIR           # markdown tables from DIR/*.jsonl
    python scripts/authority.py --figure FIGDIR --out DIR    # PNGs from the same files

Jobs (``JOBS``; ``all`` runs both): ``n24``, 24x24 to t = 3000, and ``n32``, 32x32 to t = 1000,
each every pattern of ``PATTERNS`` (a row = a pattern at a size) for seeds 0-9: 16 rows x 10
seeds x 2 sizes = 320 runs.

Each run: the paper's tissue (``Scene`` defaults p0 3.2, zeta -0.18, k_p 0.02, crossings
"repair"; dt 0.05) from lattice seed s, warmed up 300 time units at uniform -0.18 (the same
recipe for every run: no start state is selected or replaced), then the pattern for the
horizon. Every pattern is re-set once per time unit on the cells' current centres (cells move;
the moving disk moves in steps of ``speed`` per unit, the annealing schedules step once per
unit). Both phases advance one time unit per call, so a crossing is caught within a unit; a
warm-up or run that stops on ``NumericalInstabilityError`` (or fails ``Simulation.check`` at
its end) is recorded as stopped: phase, time (pattern time; warm-up time for the warm-up) and
reason, ``reached`` = the last whole unit completed. The target is the box centre (the same for
every seed; the perturbed lattice makes every point alike); distances are minimum-image, in
cell units sqrt(A0). Records every 10 time units from the pattern's start (t = 0): the +1
count, the count of all defects, S (``nematic_order``), the global order |<e^{2i psi}>|
(``observables.global_orders``), the distance of the nearest +1 to the target (to 0.1)
and whether it is within 2 (``NEAR``), for the moving disk the distance of the nearest +1 to
the disk centre, and the T1s and crossing repairs of each interval. One JSON line per finished
run in ``DIR/JOB.jsonl``, records stored column-wise (about 30 bytes a record: 9 kB for a
24x24 run, 3 kB for 32x32, 2 MB for the whole job); a second call runs only what is missing.

``--report`` prints ``coarsening_table``, ``order_table``, ``placement_table``,
``carry_table`` and ``events_table`` (functions returning markdown, for the docs): Student-t
95% intervals over seeds (``vertex_env.stats``) and paired-by-seed differences against uniform
-0.18 (``REFERENCE``); ``--figure`` writes ``plus1_over_time.png`` and ``placement.png``.
A trial of 3 seeds at 24x24 (warm-up 100, horizon 150) stopped every uniform -0.36 run by
t = 107 and 1-2 of 3 runs of the stripes, disk and ring of -0.36 by t = 150: expect those rows
to be mostly stopped runs (``events_table``; the placement and carry tables also give values
over the time each run reached).

Cost (this project's 2-core machine, 1 worker, numba cache warm): a 24x24 run of a 20-unit
warm-up and 50 units with its records took 0.61 s of CPU (8.7 ms per time unit, inflated by the
T1 burst of the fresh lattice); runs of 300 + 700 units took 3.3 ms per unit at 24x24 and
6.5 ms at 32x32. The whole job is 160 x 3000 + 10 x 300 units at 24x24 and 160 x 1000 + 10 x 300
at 32x32: about 45 core-minutes at the long runs' rates (less as the -0.36 rows stop early),
at most 110 at the short run's (plus about 100 s of compilation on a cold numba cache). The
warm-up is shared within a process by the patterns of a seed (runs go seed by seed; each run
starts from a copy of it).
"""
from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

REFERENCE = "u-0.18"  # paired differences are taken against this pattern
NEAR = 2.0  # a +1 "at" a point: within this distance (cell units)
STRIPE_PERIOD = 8.0  # nominal; the box holds a whole number of periods (see ``zeta_of``)

#: name -> pattern; zeta in [-0.36, 0] everywhere (positive zeta is beyond the model's regime)
PATTERNS = {
    "u0": dict(kind="uniform", level=0.0, text="uniform 0 (passive)"),
    "u-0.09": dict(kind="uniform", level=-0.09, text="uniform -0.09"),
    "u-0.18": dict(kind="uniform", level=-0.18, text="uniform -0.18 (the paper's)"),
    "u-0.27": dict(kind="uniform", level=-0.27, text="uniform -0.27"),
    "u-0.36": dict(kind="uniform", level=-0.36, text="uniform -0.36"),
    "disk-0.36": dict(kind="disk", level=-0.36, background=0.0, radius=3.0,
                      text="disk r 3 of -0.36 in passive tissue"),
    "disk-0.18": dict(kind="disk", level=-0.18, background=0.0, radius=3.0,
                      text="disk r 3 of -0.18 in passive tissue"),
    "ring-0.36": dict(kind="ring", level=-0.36, background=0.0, inner=2.0, outer=4.0,
                      text="ring r 2-4 of -0.36 in passive tissue"),
    "ring-0.18": dict(kind="ring", level=-0.18, background=0.0, inner=2.0, outer=4.0,
                      text="ring r 2-4 of -0.18 in passive tissue"),
    "island": dict(kind="disk", level=0.0, background=-0.18, radius=3.0,
                   text="passive disk r 3 in -0.18 tissue"),
    "stripes-0.36": dict(kind="stripes", level=-0.36, background=0.0, duty=0.5,
                         text="stripes of -0.36 (width 4.3, period 8.6) in passive tissue"),
    "move0.01": dict(kind="disk", level=-0.36, background=0.0, radius=3.0, speed=0.01,
                     text="disk r 3 of -0.36 moving along x at 0.01"),
    "move0.03": dict(kind="disk", level=-0.36, background=0.0, radius=3.0, speed=0.03,
                     text="disk r 3 of -0.36 moving along x at 0.03"),
    "move0.1": dict(kind="disk", level=-0.36, background=0.0, radius=3.0, speed=0.1,
                    text="disk r 3 of -0.36 moving along x at 0.1"),
    "anneal-up": dict(kind="anneal", start=-0.30, end=-0.10,
                      text="uniform, -0.30 to -0.10 linearly over the horizon"),
    "anneal-down": dict(kind="anneal", start=-0.10, end=-0.30,
                        text="uniform, -0.10 to -0.30 linearly over the horizon"),
}

_COMMON = dict(dt=0.05, warmup=300.0, every=10, seeds=range(10), patterns=tuple(PATTERNS))
JOBS = {
    "n24": dict(nx=24, horizon=3000, **_COMMON),
    "n32": dict(nx=32, horizon=1000, **_COMMON),
}
COARSENING_TIMES = (100, 1000)  # +1 counts shown at these pattern times (and at the end)


# ----------------------------------------------------------------------------- patterns
def disk_centre(pattern, target, tau, box):
    """Centre of a disk or ring pattern at pattern time ``tau`` (a moving disk: the target
    moved by ``speed * tau`` along x), in the box."""
    from vertex_env.periodic import wrap

    shift = np.array([pattern.get("speed", 0.0) * tau, 0.0])
    return wrap(np.asarray(target, float) + shift, box)


def zeta_of(pattern, centres, box, target, tau, horizon):
    """The zeta of every cell (centres ``(nc, 2)``) under ``pattern`` at pattern time ``tau``."""
    from vertex_env.periodic import distance, minimum_image

    kind = pattern["kind"]
    nc = len(centres)
    if kind == "uniform":
        return np.full(nc, pattern["level"])
    if kind == "anneal":
        a, b = pattern["start"], pattern["end"]
        return np.full(nc, a + (b - a) * tau / horizon)
    level, bg = pattern["level"], pattern["background"]
    if kind == "stripes":  # bands across x, one centred on the target: a whole number fit
        lx = float(box[0])
        period = lx / max(1, round(lx / STRIPE_PERIOD))
        dx = minimum_image(np.column_stack([centres[:, 0] - target[0], np.zeros(nc)]), box)[:, 0]
        inside = np.mod(dx + 0.5 * pattern["duty"] * period, period) < pattern["duty"] * period
        return np.where(inside, level, bg)
    r = distance(centres, disk_centre(pattern, target, tau, box)[None, :], box)
    if kind == "disk":
        return np.where(r <= pattern["radius"], level, bg)
    if kind == "ring":
        return np.where((r >= pattern["inner"]) & (r <= pattern["outer"]), level, bg)
    raise ValueError(f"unknown pattern kind {kind!r}")


# ----------------------------------------------------------------------------- runs
_WARM: dict = {}  # the last warm-up of this process: its key -> (sim, stop)


def warmed(spec, seed):
    """(the warmed-up simulation of job ``spec`` and lattice seed ``seed``, None), or (None,
    stop record) if the warm-up stopped. The caller copies it; it is kept for the next pattern
    of the same seed (every run starts from a copy, so results do not depend on the order of
    the runs). ``spec["scene"]`` (optional, none in ``JOBS``): more ``Scene`` fields."""
    from vertex_env import NumericalInstabilityError, Scene, Simulation

    extra = dict(spec.get("scene", {}))
    key = (spec["nx"], spec["dt"], spec["warmup"], seed, tuple(sorted(extra.items())))
    if key not in _WARM:
        _WARM.clear()
        sim = Simulation(Scene(nx=spec["nx"], ny=spec["nx"], dt=spec["dt"], seed=seed, **extra))
        try:
            for _ in range(int(round(spec["warmup"]))):  # checked once per unit, as the runs
                sim.run(1.0)
            _WARM[key] = (sim, None)
        except NumericalInstabilityError as err:
            _WARM[key] = (None, dict(phase="warmup", t=round(err.time, 4), reason=err.reason,
                                     t1=sim.t1_count, repairs=sim.repair_count))
    return _WARM[key]


def _rounded(x, digits):
    """``x`` rounded, None for NaN (strict JSON)."""
    return round(float(x), digits) if math.isfinite(x) else None


def observe(sim, target, disk=None):
    """One record: +1 and defect counts, S, |<e^{2i psi}>|, +1 near the target (and disk)."""
    from vertex_env.observables import defect_table, global_orders, nematic_order
    from vertex_env.periodic import distance

    table = defect_table(sim)
    plus = table[table["charge"] == 1.0]
    xy = np.column_stack([plus["x"], plus["y"]])
    box = sim.box

    def nearest(point):  # to 0.1, as stored: ``near`` is read from the stored distance
        return round(float(distance(xy, point, box).min()), 1) if len(plus) else None

    d = nearest(target)
    rec = dict(n_plus1=len(plus), n_defects=len(table), S=_rounded(nematic_order(sim), 3),
               order=_rounded(global_orders(sim)[1], 3), near=int(d is not None and d <= NEAR),
               d_target=d)
    if disk is not None:
        rec["d_disk"] = nearest(disk)
    return rec


def one_run(job, pattern_name, seed):
    """One run of a row: its JSON line (``records`` column-wise, at pattern times 0, every,
    2 every, ... up to the horizon or the stop)."""
    from vertex_env import NumericalInstabilityError, TopologyError

    spec, pattern = JOBS[job], PATTERNS[pattern_name]
    start = time.process_time()
    horizon, every = int(spec["horizon"]), int(spec["every"])
    row = dict(job=job, pattern=pattern_name, seed=seed, nx=spec["nx"], dt=spec["dt"],
               warmup=spec["warmup"], horizon=horizon, every=every)
    warm, stop = warmed(spec, seed)
    moving = pattern.get("speed", 0.0) != 0.0
    records = {k: [] for k in ("n_plus1", "n_defects", "S", "order", "near", "d_target")
               + (("d_disk",) if moving else ()) + ("t1", "repairs")}
    if stop is not None:
        row.update(target=None, reached=0, stopped=stop, t1=0, repairs=0, warm_t1=stop["t1"],
                   warm_repairs=stop["repairs"], records=records,
                   cpu_s=round(time.process_time() - start, 2))
        return row
    sim = warm.copy()
    box = sim.box
    target = 0.5 * box
    t1_0, rep_0 = sim.t1_count, sim.repair_count
    last = [t1_0, rep_0]

    def record(tau):
        disk = disk_centre(pattern, target, tau, box) if moving else None
        for k, v in observe(sim, target, disk).items():
            records[k].append(v)
        t1, rep = sim.t1_count, sim.repair_count
        records["t1"].append(t1 - last[0])
        records["repairs"].append(rep - last[1])
        last[:] = [t1, rep]

    record(0)
    t0, stopped, reached = sim.t, None, 0
    try:
        for k in range(horizon):
            centres = sim.geometry().centre.copy()
            sim.set_zeta(zeta_of(pattern, centres, box, target, k, horizon))
            sim.run(1.0)
            reached = k + 1
            if reached % every == 0:
                record(reached)
        sim.check()
    except NumericalInstabilityError as err:
        stopped = dict(phase="main", t=round(err.time - t0, 4), reason=err.reason)
    except TopologyError as err:
        stopped = dict(phase="main", t=float(reached), reason=str(err)[:120])
    row.update(target=[round(float(x), 4) for x in target], reached=reached, stopped=stopped,
               t1=sim.t1_count - t1_0, repairs=sim.repair_count - rep_0, warm_t1=t1_0,
               warm_repairs=rep_0, records=records, cpu_s=round(time.process_time() - start, 2))
    return row


def run_jobs(jobs, out, workers=1, seeds=None, patterns=None):
    """Run what is missing of ``jobs`` into ``out/JOB.jsonl`` (one line per finished run)."""
    from vertex_env.jobs import done_keys, run_rows

    out = Path(out)
    todo = []
    for job in jobs:
        spec = JOBS[job]
        done = done_keys(out / f"{job}.jsonl", lambda r: (r["pattern"], r["seed"]))
        todo += [(job, p, s) for s in spec["seeds"] if seeds is None or s in seeds
                 for p in spec["patterns"] if (patterns is None or p in patterns)
                 and (p, s) not in done]
    return run_rows(one_run, todo, lambda row: out / f"{row['job']}.jsonl",
                    ("job", "pattern", "seed", "reached", "stopped", "cpu_s"), workers)


# ----------------------------------------------------------------------------- analysis
def load(out):
    """Every run in ``out/*.jsonl``, as ``{(job, pattern): {seed: row}}`` (jobs, then
    patterns, in the order of ``JOBS`` and ``PATTERNS``)."""
    rows = {}
    for path in sorted(Path(out).glob("*.jsonl")):
        for r in map(json.loads, path.read_text().splitlines()):
            rows.setdefault((r["job"], r["pattern"]), {})[r["seed"]] = r
    jobs, pats = list(JOBS), list(PATTERNS)

    def rank(key):
        return (jobs.index(key[0]) if key[0] in jobs else len(jobs), key[0],
                pats.index(key[1]) if key[1] in pats else len(pats), key[1])

    return {k: rows[k] for k in sorted(rows, key=rank)}


def ended(r):
    return r["stopped"] is None


def at(r, key, tau):
    """The record ``key`` at pattern time ``tau`` (None if the run had stopped before)."""
    i = int(round(tau / r["every"]))
    values = r["records"][key]
    return values[i] if i < len(values) and i * r["every"] == tau else None


def horizon_mean(r, key):
    """Mean of ``key`` over the records after the start (None unless the run ended)."""
    values = [v for v in r["records"][key][1:] if v is not None]
    return float(np.mean(values)) if ended(r) and values else None


def placement_share(r, key="near", until_stop=False):
    """Share of the horizon (records after the start) with a +1 within ``NEAR`` of the target
    (``key="near"``) or of the moving disk (``"d_disk"``); None unless the run ended (with
    ``until_stop``: over the records up to the stop, for every run that has one)."""
    if not (ended(r) or until_stop):
        return None
    values = r["records"][key][1:]
    if key == "d_disk":
        values = [d is not None and d <= NEAR for d in values]
    return float(np.mean(values)) if values else None


def carry(r):
    """How a moving disk carries +1 defects, from the records after the start (up to the stop
    of a run that stopped: a carry it cut short counts as far as it got): a +1 is held at a
    record when one lies within ``NEAR`` of the disk centre, and a carry is a run of
    consecutive held records (m records count m x every time units). Returns a dict:
    ``caught`` (time of the first held record, None if never), ``first`` (how long the first
    carry lasted before its +1 was lost, or until the horizon or the stop; 0 if never held),
    ``longest`` (the longest carry); every value None for a run with no record after its
    start."""
    held = [d is not None and d <= NEAR for d in r["records"]["d_disk"][1:]]
    if not held:
        return dict(caught=None, first=None, longest=None)
    every = r["every"]
    stretches, length, caught = [], 0, None
    for i, h in enumerate(held + [False]):
        if h:
            caught = (i + 1) * every if caught is None else caught
            length += 1
        elif length:
            stretches.append(length * every)
            length = 0
    return dict(caught=caught, first=stretches[0] if stretches else 0,
                longest=max(stretches, default=0))


def by_seed(rows, fn):
    return {s: fn(r) for s, r in rows.items()}


def paired(rows, ref_rows, fn, ref_fn=None):
    """Paired-by-seed interval of ``fn(row) - ref_fn(reference row)`` (``ref_fn``: ``fn``)."""
    from vertex_env.stats import paired_difference_ci

    a, b = by_seed(rows, fn), by_seed(ref_rows, fn if ref_fn is None else ref_fn)
    seeds = sorted(set(a) & set(b))
    return paired_difference_ci([a[s] for s in seeds], [b[s] for s in seeds])


def mean(rows, fn):
    from vertex_env.stats import mean_ci

    return mean_ci(list(by_seed(rows, fn).values()))


def fmt(iv, digits=2, sign=False, n_expected=None):
    """``estimate [low, high]`` (``(n = k)`` when fewer values than ``n_expected``)."""
    if iv.n == 0:
        return "-"
    f = f"{{:{'+' if sign else ''}.{digits}f}}"
    text = f.format(iv.estimate)
    if iv.n > 1:
        text += f" [{f.format(iv.low)}, {f.format(iv.high)}]"
    if n_expected is not None and iv.n != n_expected:
        text += f" (n = {iv.n})"
    return text


def _table(header, lines):
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(str(c) for c in line) + " |" for line in lines]
    return "\n".join(out)


def _label(job, pattern, rows):
    r = next(iter(rows.values()))
    return f"{r['nx']}x{r['nx']}", PATTERNS[pattern]["text"] if pattern in PATTERNS else pattern


def _rows(out):
    data = load(out)
    for (job, pattern), rows in data.items():
        yield job, pattern, rows, data.get((job, REFERENCE), {})


def coarsening_table(out):
    """+1 count per row: at ``COARSENING_TIMES`` (runs alive then), at the end and averaged
    over the horizon (runs that ended), with the paired differences against ``REFERENCE``."""
    lines = []
    for job, pattern, rows, ref in _rows(out):
        size, text = _label(job, pattern, rows)
        n = len(rows)
        h = next(iter(rows.values()))["horizon"]
        times = [fmt(mean(rows, lambda r, t=t: at(r, "n_plus1", t)), 1, n_expected=n)
                 if t < h else "" for t in COARSENING_TIMES]
        end = fmt(mean(rows, lambda r: at(r, "n_plus1", h) if ended(r) else None), 1,
                  n_expected=n)
        avg = fmt(mean(rows, lambda r: horizon_mean(r, "n_plus1")), 2, n_expected=n)
        if pattern == REFERENCE or not ref:
            d_end = d_avg = ""
        else:
            d_end = fmt(paired(rows, ref, lambda r: at(r, "n_plus1", h) if ended(r) else None),
                        1, sign=True, n_expected=n)
            d_avg = fmt(paired(rows, ref, lambda r: horizon_mean(r, "n_plus1")), 2, sign=True,
                        n_expected=n)
        ok = sum(ended(r) for r in rows.values())
        lines.append([size, text, f"{ok}/{n}", *times, end, d_end, avg, d_avg])
    header = ["size", "pattern", "ended", *[f"+1 at t = {t:g}" for t in COARSENING_TIMES],
              "+1 at the end", f"end - {REFERENCE}", "+1 over the horizon",
              f"horizon - {REFERENCE}"]
    return _table(header, lines)


def order_table(out):
    """S and the global order |<e^{2i psi}>| at the end (runs that ended), with paired
    differences."""
    lines = []
    for job, pattern, rows, ref in _rows(out):
        size, text = _label(job, pattern, rows)
        n = len(rows)
        h = next(iter(rows.values()))["horizon"]
        cells = []
        for key in ("S", "order"):
            def fn(r, key=key):
                return at(r, key, h) if ended(r) else None
            cells.append(fmt(mean(rows, fn), 3, n_expected=n))
            cells.append("" if pattern == REFERENCE or not ref
                         else fmt(paired(rows, ref, fn), 3, sign=True, n_expected=n))
        lines.append([size, text, *cells])
    header = ["size", "pattern", "S at the end", f"S - {REFERENCE}",
              "global order at the end", f"global order - {REFERENCE}"]
    return _table(header, lines)


def placement_table(out):
    """Share of the horizon with a +1 within ``NEAR`` of the target (runs that ended), paired
    against ``REFERENCE``; the same share over the time each run reached (every run with a
    record after its start: the rows whose runs stop); the runs with a +1 there at the end
    (Wilson interval); the mean distance of the nearest +1 to the target."""
    from vertex_env.stats import wilson_interval

    lines = []
    for job, pattern, rows, ref in _rows(out):
        size, text = _label(job, pattern, rows)
        n = len(rows)
        share = fmt(mean(rows, placement_share), 2, n_expected=n)
        diff = "" if pattern == REFERENCE or not ref else \
            fmt(paired(rows, ref, placement_share), 2, sign=True, n_expected=n)
        reached = fmt(mean(rows, lambda r: placement_share(r, until_stop=True)), 2,
                      n_expected=n)
        fin = [r["records"]["near"][-1] for r in rows.values() if ended(r)]
        w = wilson_interval(sum(fin), len(fin))
        end = f"{sum(fin)}/{len(fin)} [{w.low:.2f}, {w.high:.2f}]" if fin else "-"
        dist = fmt(mean(rows, lambda r: horizon_mean(r, "d_target")), 1, n_expected=n)
        lines.append([size, text, share, diff, reached, end, dist])
    header = ["size", "pattern", f"share with a +1 within {NEAR:g} of the target",
              f"share - {REFERENCE}", "share until the stop (every run)", "at the end (runs)",
              "nearest +1 to the target (mean)"]
    return _table(header, lines)


def carry_table(out):
    """The moving disks: share of the horizon with a +1 within ``NEAR`` of the disk centre
    (paired against the ``REFERENCE`` runs' share at the fixed target: by symmetry the chance
    that a +1 sits near a given point), both over the runs that ended; over every run, up to
    its stop (``carry``): when a +1 is first held (the runs that held one), how long the first
    carry lasts, and the longest carry (time, and length = speed x time)."""
    from vertex_env.stats import Interval

    def part(name):
        return lambda r: carry(r)[name]

    lines = []
    for job, pattern, rows, ref in _rows(out):
        speed = PATTERNS.get(pattern, {}).get("speed", 0.0)
        if not speed:
            continue
        size, text = _label(job, pattern, rows)
        n = len(rows)

        def share(r):
            return placement_share(r, "d_disk")

        diff = fmt(paired(rows, ref, share, placement_share), 2, sign=True,
                   n_expected=n) if ref else ""
        longest = mean(rows, part("longest"))
        length = Interval(*(speed * x for x in longest[:3]), longest.n)
        lines.append([size, text, fmt(mean(rows, share), 2, n_expected=n), diff,
                      fmt(mean(rows, part("caught")), 0, n_expected=n),
                      fmt(mean(rows, part("first")), 0, n_expected=n),
                      fmt(longest, 0, n_expected=n), fmt(length, 1)])
    header = ["size", "pattern", f"share with a +1 within {NEAR:g} of the disk",
              f"share - {REFERENCE} (at the target)", "first held at t",
              "first carry lasts", "longest carry (time)", "longest carry (length)"]
    return _table(header, lines)


def events_table(out):
    """Per row: runs that stopped (Wilson interval), when and why; T1s and crossing repairs."""
    from vertex_env.stats import wilson_interval

    lines = []
    for job, pattern, rows, ref in _rows(out):
        size, text = _label(job, pattern, rows)
        rs = list(rows.values())
        stops = [r["stopped"] for r in rs if not ended(r)]
        w = wilson_interval(len(stops), len(rs))
        when = ", ".join(f"{s['t']:g}" + (" (warm-up)" if s["phase"] == "warmup" else "")
                         for s in sorted(stops, key=lambda s: (s["phase"] != "warmup", s["t"])))
        why = "; ".join(sorted({s["reason"].split(" (")[0] for s in stops}))
        t1 = sum(r["t1"] for r in rs)
        rep = sum(r["repairs"] for r in rs)
        lines.append([size, text, f"{len(stops)}/{len(rs)} [{w.low:.2f}, {w.high:.2f}]",
                      when or "-", why or "-", f"{t1 / len(rs):.0f}", rep,
                      f"{sum(r['cpu_s'] for r in rs) / 60:.2f}"])
    header = ["size", "pattern", "stopped (runs)", "stopped at t", "reason",
              "T1s per run (pattern)", "repairs (pattern, all runs)", "core-minutes"]
    return _table(header, lines)


def report(out):
    sections = [("+1 defects (coarsening)", coarsening_table), ("Nematic order", order_table),
                ("Placement at the target", placement_table), ("Moving disks", carry_table),
                ("Stops and events", events_table)]
    return "\n\n".join(f"### {title}\n\n{fn(out)}" for title, fn in sections)


def family(pattern):
    """The panel of ``pattern`` in ``plus1_over_time.png``."""
    p = PATTERNS.get(pattern, {})
    if p.get("kind") in ("uniform", "anneal"):
        return "uniform and annealed"
    return "moving disks" if p.get("speed") else "static patterns"


FAMILIES = ("uniform and annealed", "static patterns", "moving disks")


def figure(out, dest):
    """``plus1_over_time.png`` (mean +1 count over time per pattern, one row of panels per
    size and one panel per ``family``, ``REFERENCE`` in black in each; a line stops once fewer
    than half its runs are alive) and ``placement.png`` (the placement share per row, runs
    that ended, with its interval) in ``dest``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    data = load(out)
    jobs = list(dict.fromkeys(job for job, _ in data))
    colours = plt.get_cmap("tab10")
    fig, axes = plt.subplots(len(jobs), len(FAMILIES), figsize=(13, 3.6 * len(jobs)),
                             squeeze=False, sharey="row")
    for row, job in zip(axes, jobs):
        keys = [k for k in data if k[0] == job]
        for col, (ax, fam) in enumerate(zip(row, FAMILIES)):
            mine = [k for k in keys if family(k[1]) == fam and k[1] != REFERENCE]
            for i, key in enumerate(([(job, REFERENCE)] if (job, REFERENCE) in data else [])
                                    + mine):
                series = [r["records"]["n_plus1"] for r in data[key].values()]
                n = max(len(x) for x in series)
                alive = [sum(len(x) > k for x in series) for k in range(n)]
                n = sum(a * 2 >= len(series) for a in alive)
                y = [np.mean([x[k] for x in series if len(x) > k]) for k in range(n)]
                every = next(iter(data[key].values()))["every"]
                ref = key[1] == REFERENCE
                ax.plot(np.arange(n) * every, y, color="k" if ref else colours(i % 10),
                        lw=2.0 if ref else 1.2, label=key[1])
            r0 = next(iter(data[keys[0]].values()))
            ax.set_title(f"{r0['nx']}x{r0['nx']}: {fam}", fontsize=9)
            ax.set_xlabel("time since the pattern started")
            if col == 0:
                ax.set_ylabel("+1 defects (mean over runs alive)")
            ax.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(dest / "plus1_over_time.png", dpi=120)
    plt.close(fig)

    fig, axes = plt.subplots(1, len(jobs), figsize=(5 * len(jobs), 4.5), squeeze=False)
    for ax, job in zip(axes[0], jobs):
        keys = [k for k in data if k[0] == job]
        ivs = [mean(data[k], placement_share) for k in keys]
        y = np.arange(len(keys))
        est = np.array([iv.estimate for iv in ivs])
        err = np.array([[iv.estimate - iv.low, iv.high - iv.estimate] for iv in ivs]).T
        ax.errorbar(est, y, xerr=np.nan_to_num(err), fmt="o", capsize=3)
        ax.set_yticks(y, [k[1] for k in keys], fontsize=7)
        ax.invert_yaxis()
        r0 = next(iter(data[keys[0]].values()))
        ax.set_title(f"{r0['nx']}x{r0['nx']}")
        ax.set_xlim(-0.05, 1.05)
        ax.set_xlabel(f"share of the horizon with a +1 within {NEAR:g} of the target")
    fig.tight_layout()
    fig.savefig(dest / "placement.png", dpi=120)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("job", nargs="?", choices=sorted(JOBS) + ["all"])
    ap.add_argument("--out", required=True)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--seeds", help="A-B (or A), a sub-range of the jobs' seeds")
    ap.add_argument("--patterns", help="comma-separated names, a subset of PATTERNS")
    ap.add_argument("--report", action="store_true")
    ap.add_argument("--figure", metavar="DIR", help="write the PNGs into DIR")
    args = ap.parse_args(argv)
    if args.report or args.figure or args.job is None:
        if args.figure:
            figure(args.out, args.figure)
        if args.report or not args.figure:
            print(report(args.out))
        return
    seeds = None
    if args.seeds:
        lo, _, hi = args.seeds.partition("-")
        seeds = set(range(int(lo), int(hi or lo) + 1))
    patterns = None
    if args.patterns:
        patterns = set(args.patterns.split(","))
        unknown = patterns - set(PATTERNS)
        if unknown:
            ap.error(f"unknown patterns {sorted(unknown)}; known are {list(PATTERNS)}")
    jobs = list(JOBS) if args.job == "all" else [args.job]
    run_jobs(jobs, args.out, args.workers, seeds, patterns)


if __name__ == "__main__":
    main()
