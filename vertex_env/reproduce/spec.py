"""What a run set is: parameter points x seeds, the times at which each run records, the presets.

A ``RunSpec`` is one seeded run: its ``Scene``, its end time, and the rules that say when it
records the observables, takes snapshots and pools the profiles around +1 defects. Every time
is a whole number of steps of ``scene.dt``. The record times are a log-spaced grid fixed once
and for all (``record_per_decade`` a decade from ``record_first`` steps), cut at the end time,
plus the end time itself; snapshot and profile times beyond the end are kept in the spec and
wait for a longer run. So the spec minus its end time, its ``identity``, is the same for a run
to t = 4e4 and one to t = 4e5, and ``--resume`` with a larger end time continues the stored
run from where it stopped instead of redoing it: the first 4e4 are bit for bit what a run
straight to 4e5 would have given (``tests/reproduce``).

A ``RunSet`` is the list of runs that go into one HDF5 file (one *part* of the reproduction).
``Part`` describes a part by its parameter points, size, seeds and times; ``PRESETS`` holds the
parts of ``tiny`` (the tests), ``quick`` (minutes) and ``paper`` (the paper's sizes and times).
The model and its parameters: docs/model.md.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from dataclasses import dataclass, field

import numpy as np

from ..scene import Scene

#: The parameter sets of the paper's Fig. 2: (label, p0, zeta). The paper gives B (p0 = 3.2,
#: zeta = -0.1) and the zeta of A; A's p0 = 3.2 is inferred (it is the paper's Fig. 1, 3, 4
#: scene) and C's p0 = 3.5 is a guess (the ``setc`` part scans p0 at zeta = -0.1).
FIG2_SETS = (("A", 3.2, -0.18), ("B", 3.2, -0.10), ("C", 3.5, -0.10))
#: What is known about each Fig. 2 set, printed beside it in figures and claims.
SET_NOTES = {"A": "p0 inferred", "B": "as in the paper", "C": "p0 = 3.5 is a guess"}

#: The parts of a reproduction, in the order ``vertex-env reproduce`` runs them.
PARTS = ("profiles", "snapshots", "setc", "zetac", "dynamics")

#: Cost of the full physics (paper scene) in CPU nanoseconds per cell and step, one core, from
#: ``vertex-env bench --clock cpu`` (docs/bench/sizes.csv, row "full"): 9,585 steps/s at 32x32,
#: 2,417 at 64x64. Other sizes are interpolated in log(cells).
BENCH_NS_PER_CELL_STEP = {64: 147.5, 256: 111.1, 1024: 101.9, 4096: 101.0, 16384: 110.2}
#: What recording costs on top of the stepping, CPU seconds (one core, measured on the paper
#: scene at 16x16, 32x32 and 64x64, README "Reproducing the paper"): one MSD look (a step call
#: and the centres, every t = 1: 0.4-0.5 ms), one record (defects, orders, T1 log: 3.0, 10.9 and
#: 33.9 ms), one snapshot or profile (at most 105 ms at 64x64), building the initial tissue
#: (0.09, 0.33 and 1.35 s).
LOOK_S = 0.45e-3
RECORD_S_PER_CELL = 10e-6
SNAPSHOT_S_PER_CELL = 25e-6
BUILD_S_PER_CELL = 0.33e-3


def log_grid(n_end: int, per_decade: int = 12, first: int = 10) -> np.ndarray:
    """Steps round(first * 10^(k / per_decade)), k = 0, 1, ..., up to ``n_end``; unique.

    The grid does not depend on ``n_end`` (it is only cut there), so a longer run records at
    the same steps as a shorter one, and more.
    """
    if per_decade < 1 or first < 1:
        raise ValueError("per_decade and first must be >= 1")
    if n_end < first:
        return np.zeros(0, np.int64)
    k = np.arange(int(math.floor(per_decade * math.log10(n_end / first) + 1e-9)) + 2)
    steps = np.unique(np.round(first * 10.0 ** (k / per_decade)).astype(np.int64))
    return steps[steps <= n_end]


def ns_per_cell_step(cells: int) -> float:
    """Bench cost of one cell-step of the full physics (``BENCH_NS_PER_CELL_STEP``)."""
    sizes = np.array(sorted(BENCH_NS_PER_CELL_STEP), float)
    ns = np.array([BENCH_NS_PER_CELL_STEP[int(s)] for s in sizes])
    return float(np.interp(math.log(cells), np.log(sizes), ns))


#: ``RunSpec`` fields of older versions, ignored when read: the crossing grace of the paper
#: preset's runs under ``crossings="collapse"`` (a run stepped over a crossing for up to 20
#: time units), gone since the scene's default crossing repair.
LEGACY_FIELDS = ("crossing_grace", "while_crossed")


@dataclass(frozen=True)
class RunSpec:
    """One seeded run.

    Attributes:
        name: unique name inside its run set (the HDF5 group is ``/runs/<name>``).
        label: the parameter point it belongs to (runs of one label differ only in the seed).
        scene: the ``Scene`` as a dict (``Scene.to_dict``).
        t_end: simulated time to reach; a whole number of tracking intervals.
        record_per_decade, record_first: the log grid of record steps (``log_grid``).
        snapshot_steps: steps at which the whole tissue is stored (those past the end wait).
        profile_steps: steps at which the profiles around +1 defects are pooled.
        track_steps: interval (steps) at which the cell centres are followed for the MSD
            unwrapping; at most t = 1, so no cell moves half a box between two looks.
        profile_dr: bin width of the profiles (the paper's 0.2).
        undo_window: a T1 counts as undone when a later T1 within this time restores the
            contact it removed (``observables.undone_fraction``).

    A run that stops on a numerical instability (a cell crossing itself that the scene's
    crossing policy did not undo) stops there and is stored as stopped (``store``).
    """

    name: str
    label: str
    scene: dict
    t_end: float
    record_per_decade: int = 12
    record_first: int = 10
    snapshot_steps: tuple = ()
    profile_steps: tuple = ()
    track_steps: int = 100
    profile_dr: float = 0.2
    undo_window: float = 0.1

    def __post_init__(self):
        for key in ("snapshot_steps", "profile_steps"):
            object.__setattr__(self, key, tuple(int(s) for s in sorted(set(getattr(self, key)))))
            bad = [s for s in getattr(self, key) if s < 0]
            if bad:
                raise ValueError(f"{self.name}: {key} {bad} are negative")
        if self.track_steps < 1:
            raise ValueError("track_steps must be >= 1")
        if not self.t_end >= 0:
            raise ValueError(f"{self.name}: t_end must be >= 0, got {self.t_end}")
        object.__setattr__(self, "_scene", Scene.from_dict(self.scene))  # validates it
        if self.n_steps % self.track_steps:
            raise ValueError(
                f"{self.name}: t_end = {self.t_end:g} is not a whole number of tracking "
                f"intervals ({self.track_steps} steps): a run extended from it would unwrap "
                "the MSD at other steps than a run straight through")
        if not self.profile_dr > 0 or not self.undo_window > 0:
            raise ValueError("profile_dr and undo_window must be > 0")

    @property
    def scene_obj(self) -> Scene:
        return self._scene

    @property
    def dt(self) -> float:
        return float(self.scene["dt"])

    @property
    def n_steps(self) -> int:
        return self.scene_obj.steps_in(self.t_end)

    @property
    def cells(self) -> int:
        return int(self.scene["nx"] * self.scene["ny"])

    @property
    def snapshots_due(self) -> tuple:
        """Snapshot steps this run reaches."""
        return tuple(s for s in self.snapshot_steps if s <= self.n_steps)

    @property
    def profiles_due(self) -> tuple:
        return tuple(s for s in self.profile_steps if s <= self.n_steps)

    @property
    def record_steps(self) -> np.ndarray:
        """0, the log grid up to the end, the end, and every snapshot and profile step."""
        n = self.n_steps
        return np.unique(np.concatenate([
            [0, n], log_grid(n, self.record_per_decade, self.record_first),
            self.snapshots_due, self.profiles_due]).astype(np.int64))

    @property
    def cost(self) -> int:
        """Cell-steps: what the run costs, up to a constant."""
        return self.cells * self.n_steps

    def core_seconds(self, from_step: int = 0) -> float:
        """Estimated CPU seconds from ``from_step`` to the end: the bench rate of the stepping
        plus the measured cost of every look, record, snapshot and profile (``LOOK_S`` ...)."""
        start = int(from_step)
        n = max(0, self.n_steps - start)
        stepping = self.cells * n * ns_per_cell_step(self.cells) * 1e-9
        looks = n // self.track_steps
        records = int(np.count_nonzero(self.record_steps > start)) + (0 if start else 1)
        pictures = sum(1 for s in self.snapshots_due + self.profiles_due if s > start)
        return (stepping + LOOK_S * looks + records * RECORD_S_PER_CELL * self.cells
                + pictures * SNAPSHOT_S_PER_CELL * self.cells
                + (0.0 if start else BUILD_S_PER_CELL * self.cells))

    def to_dict(self) -> dict:
        """The spec as JSON-able values."""
        d = dataclasses.asdict(self)
        for key in ("snapshot_steps", "profile_steps"):
            d[key] = list(d[key])
        return d

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), sort_keys=True)

    @property
    def digest(self) -> str:
        """SHA-1 of the whole spec: a stored run with this digest is exactly this run."""
        return hashlib.sha1(self.to_json().encode()).hexdigest()

    @property
    def identity(self) -> str:
        """SHA-1 of the spec without its end time: runs of one identity are one trajectory,
        and a stored run can be extended to any later end time of the same identity."""
        d = self.to_dict()
        d.pop("t_end")
        return hashlib.sha1(json.dumps(d, sort_keys=True).encode()).hexdigest()

    def with_t_end(self, t_end: float) -> "RunSpec":
        return dataclasses.replace(self, t_end=float(t_end))

    @classmethod
    def from_dict(cls, d: dict) -> "RunSpec":
        """The spec of ``to_dict``; the fields of older versions (``LEGACY_FIELDS``) are
        ignored, so a stored run of an older spec still reads (its ``identity`` attribute,
        not this spec's, is the one it was run under)."""
        known = {f.name for f in dataclasses.fields(cls)}
        d = {k: v for k, v in d.items() if k not in LEGACY_FIELDS}
        unknown = sorted(set(d) - known)
        if unknown:
            raise ValueError(f"unknown RunSpec fields {unknown}")
        return cls(**d)


@dataclass(frozen=True)
class RunSet:
    """The runs that go into one HDF5 file; ``kind`` (a ``PARTS`` name) says which figures
    read it."""

    name: str
    kind: str
    runs: tuple
    description: str = ""
    meta: dict = field(default_factory=dict)

    @property
    def labels(self) -> list:
        seen = []
        for r in self.runs:
            if r.label not in seen:
                seen.append(r.label)
        return seen

    def core_seconds(self, done_steps=None) -> float:
        """Estimated CPU seconds of the runs, less what ``done_steps`` {name: step} holds."""
        done_steps = done_steps or {}
        return sum(r.core_seconds(done_steps.get(r.name, 0)) for r in self.runs)


def make_run(label, seed, *, nx, ny, p0, zeta, t_end, dt=0.01, per_decade=12,
             snapshot_times=(), profile_times=(), name=None, **scene_fields) -> RunSpec:
    """A ``RunSpec`` from physical parameters; records log-spaced from t = 0.1. The scene has
    ``Scene``'s defaults but for the fields given, so the scene's own crossing policy (the
    crossing repair) unless ``crossings`` is given."""
    scene = Scene(nx=nx, ny=ny, p0=p0, zeta=zeta, seed=seed, dt=dt, **scene_fields)
    track = max(1, scene.steps_in(1.0)) if dt <= 1.0 else 1
    return RunSpec(name=name or f"{label}_s{seed}", label=str(label), scene=scene.to_dict(),
                   t_end=float(t_end), record_per_decade=int(per_decade),
                   record_first=max(1, scene.steps_in(0.1)) if dt <= 0.1 else 1,
                   snapshot_steps=tuple(scene.steps_in(t) for t in snapshot_times),
                   profile_steps=tuple(scene.steps_in(t) for t in profile_times),
                   track_steps=track)


def differences(stored: dict, spec: RunSpec) -> list:
    """What a stored run's spec (its JSON as a dict) has that ``spec`` has not, but the end
    time: ``["scene.crossings: 'collapse' -> 'repair'", "crossing_grace: 20 -> none"]``."""
    out = []

    def show(value):
        return "none" if value is _NONE else repr(value)

    def walk(a, b, where):
        for key in sorted(set(a) | set(b)):
            if not where and key == "t_end":
                continue
            x, y = a.get(key, _NONE), b.get(key, _NONE)
            if isinstance(x, dict) and isinstance(y, dict):
                walk(x, y, f"{where}{key}.")
            elif x != y:
                out.append(f"{where}{key}: {show(x)} -> {show(y)}")

    walk(stored, json.loads(spec.to_json()), "")
    return out


_NONE = object()


def parse_sets(text: str) -> list:
    """``"A=3.2:-0.18,B=3.2:-0.1"`` or ``"3.2:-0.18,3.5:-0.1"`` -> [(label, p0, zeta), ...]."""
    out = []
    for i, item in enumerate(s.strip() for s in text.split(",") if s.strip()):
        label, _, body = item.rpartition("=")
        try:
            p0, zeta = (float(v) for v in body.split(":"))
        except ValueError:
            raise ValueError(f"parameter set {item!r} must read p0:zeta or LABEL=p0:zeta") from None
        out.append((label or "ABCDEFGHIJ"[i % 10], p0, zeta))
    labels = [o[0] for o in out]
    if len(set(labels)) != len(labels):
        raise ValueError(f"parameter set labels must be distinct, got {labels}")
    return out


# --------------------------------------------------------------------------- parts and presets
@dataclass(frozen=True)
class Part:
    """One part of a reproduction: parameter points x seeds at one size, to one end time.

    ``points``: (label, p0, zeta) for every parameter point; ``None`` for the dynamics and
    snapshot parts, which take the Fig. 2 sets (or ``--sets``; snapshots the first set only).
    """

    name: str
    size: int
    seeds: int
    t_end: float
    points: tuple | None = None
    snapshot_times: tuple = ()
    profile_times: tuple = ()
    per_decade: int = 12
    figures: str = ""


def _grid(p0s, zetas):
    return tuple((f"p{p:g}_z{z:g}", float(p), float(z)) for p in p0s for z in zetas)


#: The zeta grid of the paper's zeta_c scan: steps of 0.01 from 0 to -0.1, where the T1 onset
#: lies for every p0 in the quick sweep (-0.0125 to -0.0875 at 16x16, t = 300; a larger tissue
#: or a later time can only move it towards 0), then coarser to -0.2.
ZETAC_ZETA = tuple(np.round(np.concatenate([np.arange(0.0, -0.1001, -0.01),
                                            [-0.12, -0.15, -0.2]]), 3).tolist())
ZETAC_P0 = (3.0, 3.2, 3.4, 3.6, 3.8)
SETC_P0 = (3.4, 3.5, 3.6, 3.8)


def _setc(p0s, zeta=-0.1):
    return tuple((f"C{p:g}", float(p), float(zeta)) for p in p0s)


_PROFILE_POINT = (("P", 3.2, -0.18),)

PRESETS = {
    # the paper's sizes, run counts and times; resumable, each part alone with --only
    "paper": dict(
        resume_default=True,
        note="the paper's sizes and times: 64x64 profiles (20 runs, t = 1e3), 32x32 snapshots "
             "(t = 1e3, 1e4), 32x32 set-C scan (3 runs a p0, t = 1e4), 32x32 zeta_c scan "
             "(3 runs a point, t = 3e3), 32x32 Fig. 2 (3 sets x 10 runs, t = 4e4)",
        parts=dict(
            profiles=Part("profiles", 64, 20, 1000.0, _PROFILE_POINT, profile_times=(1000.0,),
                          per_decade=6, figures="Figs. 4, 5b"),
            snapshots=Part("snapshots", 32, 1, 1.0e4, None, snapshot_times=(1.0e3, 1.0e4),
                           figures="Figs. 1b, 1c, 3"),
            setc=Part("setc", 32, 3, 1.0e4, _setc(SETC_P0), figures="set-C scan"),
            zetac=Part("zetac", 32, 3, 3000.0, _grid(ZETAC_P0, ZETAC_ZETA), per_decade=6,
                       figures="phase diagram, zeta_c(p0)"),
            dynamics=Part("dynamics", 32, 10, 4.0e4, None, figures="Figs. 1c, 2"),
        )),
    # minutes on two cores: the same parts, smaller and shorter
    "quick": dict(
        resume_default=False,
        note="24x24 profiles (4 runs, t = 300, 1e3), 24x24 snapshots (t = 300, 2e3), 16x16 set-C "
             "scan (2 runs a p0, t = 1e3), 16x16 zeta_c scan (2 runs a point, t = 300), 24x24 "
             "Fig. 2 (3 sets x 4 runs, t = 2e3)",
        parts=dict(
            profiles=Part("profiles", 24, 4, 1000.0, _PROFILE_POINT,
                          profile_times=(300.0, 1000.0), per_decade=6, figures="Figs. 4, 5b"),
            snapshots=Part("snapshots", 24, 1, 2000.0, None, snapshot_times=(300.0, 2000.0),
                           figures="Figs. 1b, 1c, 3"),
            setc=Part("setc", 16, 2, 1000.0, _setc(SETC_P0), figures="set-C scan"),
            zetac=Part("zetac", 16, 2, 300.0,
                       _grid((3.0, 3.4, 3.8), (0.0, -0.02, -0.04, -0.06, -0.08, -0.1, -0.15)),
                       per_decade=6, figures="phase diagram, zeta_c(p0)"),
            dynamics=Part("dynamics", 24, 4, 2000.0, None, figures="Figs. 1c, 2"),
        )),
    # the tests' ensembles: seconds
    "tiny": dict(
        resume_default=False, note="8x8 tissues, t <= 5: for the tests",
        parts=dict(
            profiles=Part("profiles", 8, 2, 5.0, (("P", 3.6, -0.3),), profile_times=(3.0, 5.0),
                          per_decade=6, figures="Figs. 4, 5b"),
            snapshots=Part("snapshots", 8, 1, 5.0, None, snapshot_times=(2.0, 5.0),
                           figures="Figs. 1b, 1c, 3"),
            setc=Part("setc", 8, 2, 3.0, _setc((3.4, 3.8), -0.3), figures="set-C scan"),
            zetac=Part("zetac", 8, 2, 3.0, _grid((3.2, 3.8), (0.0, -0.3, -0.6)), per_decade=6,
                       figures="phase diagram, zeta_c(p0)"),
            dynamics=Part("dynamics", 8, 2, 5.0, None, figures="Figs. 1c, 2"),
        )),
}


def part_set(preset: str, part: str, sets=FIG2_SETS, t_end: float | None = None) -> RunSet:
    """The ``RunSet`` of one part of a preset; ``t_end`` overrides the part's end time."""
    if preset not in PRESETS:
        raise ValueError(f"unknown preset {preset!r}; known are {sorted(PRESETS)}")
    if part not in PARTS:
        raise ValueError(f"unknown part {part!r}; known are {PARTS}")
    p = PRESETS[preset]["parts"][part]
    t_end = p.t_end if t_end is None else float(t_end)
    points = p.points
    if points is None:
        points = tuple(sets) if part == "dynamics" else tuple(sets[:1])
    runs = []
    for label, p0, zeta in points:
        for seed in range(p.seeds):
            runs.append(make_run(label, seed, nx=p.size, ny=p.size, p0=p0, zeta=zeta,
                                 t_end=t_end, per_decade=p.per_decade,
                                 snapshot_times=p.snapshot_times,
                                 profile_times=p.profile_times))
    point_text = ", ".join(f"{lab}: p0={a:g}, zeta={b:g}" for lab, a, b in points[:6])
    if len(points) > 6:
        point_text += f", ... ({len(points)} points)"
    desc = (f"{p.figures} ({part}): {len(points)} parameter point(s) ({point_text}) x "
            f"{p.seeds} seed(s), {p.size}x{p.size} cells, t = 0..{t_end:g}")
    meta = dict(preset=preset, part=part, points=[list(x) for x in points], size=p.size,
                seeds=p.seeds, t_end=t_end, figures=p.figures,
                snapshot_times=list(p.snapshot_times), profile_times=list(p.profile_times))
    if part == "zetac":
        meta.update(p0=sorted({x[1] for x in points}),
                    zeta=sorted({x[2] for x in points}, reverse=True))
    return RunSet(part, part, tuple(runs), desc, meta)


def preset_sets(name: str, sets=FIG2_SETS, which=PARTS, t_end=None) -> list:
    """The run sets of a preset, in ``PARTS`` order; ``t_end``: {part: end time} overrides."""
    t_end = t_end or {}
    return [part_set(name, part, sets, t_end.get(part)) for part in PARTS if part in which]
