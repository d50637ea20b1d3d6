"""What a run set is: parameter sets x seeds, the times at which each run records, and the presets.

A ``RunSpec`` is one seeded run: its ``Scene``, its end time, and the simulated times at which it
records the observables (log-spaced, plus t = 0), takes snapshots (for tissue pictures) and
pools the profiles around +1 defects. A ``RunSet`` is the list of runs that go into one HDF5
file. Every time is a whole number of steps of ``scene.dt``; specs are plain data (JSON), so the
same spec always gives the same run and ``--resume`` can tell whether a stored run is the one
asked for.

Presets (``preset(name)``) return the run sets of the reproduction:

``dynamics``  Figs. 1b, 1c, 2 and 3: the three parameter sets of Fig. 2 x seeds.
``profiles``  Figs. 4 and 5b: p0 = 3.2, zeta = -0.18, profiles around +1 defects at t = 1000.
``phase``     the sweep over p0 x zeta that locates zeta_c(p0).
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from dataclasses import dataclass, field

import numpy as np

from ..scene import Scene

#: The parameter sets of the paper's Fig. 2: (label, p0, zeta).
FIG2_SETS = (("A", 3.2, -0.18), ("B", 3.2, -0.10), ("C", 3.5, -0.10))


def steps_of(t: float, dt: float) -> int:
    """The whole number of steps of ``dt`` in ``t`` (raises if ``t`` is not one)."""
    n = int(round(float(t) / dt))
    if abs(n * dt - float(t)) > 1e-9 * max(1.0, abs(float(t))):
        raise ValueError(f"time {t} is not a whole number of steps of dt = {dt}")
    return n


def log_record_steps(n_end: int, per_decade: int = 12, first: int = 10) -> np.ndarray:
    """Step counts 0, then log-spaced from ``first`` to ``n_end`` (``per_decade`` a decade), unique."""
    if n_end <= 0:
        return np.zeros(1, np.int64)
    first = max(1, min(first, n_end))
    decades = math.log10(n_end / first)
    k = max(2, int(math.ceil(decades * per_decade)) + 1)
    steps = np.round(np.logspace(math.log10(first), math.log10(n_end), k)).astype(np.int64)
    return np.unique(np.concatenate([[0], steps, [n_end]]))


@dataclass(frozen=True)
class RunSpec:
    """One seeded run.

    Attributes:
        name: unique name inside its run set (the HDF5 group is ``/runs/<name>``).
        label: the parameter set it belongs to (runs of the same label are averaged together).
        scene: the ``Scene`` as a dict (``Scene.to_dict``).
        t_end: simulated time to reach.
        record_steps: steps at which the time series are recorded (0 and ``t_end`` included).
        snapshot_steps: steps at which the whole tissue is stored (for pictures).
        profile_steps: steps at which the profiles around +1 defects are pooled.
        track_steps: interval (steps) at which the cell centres are followed for the MSD
            unwrapping; at most t = 1, so no cell moves half a box between two looks.
        profile_dr: bin width of the profiles (the paper's 0.2).
    """

    name: str
    label: str
    scene: dict
    t_end: float
    record_steps: tuple
    snapshot_steps: tuple = ()
    profile_steps: tuple = ()
    track_steps: int = 100
    profile_dr: float = 0.2

    def __post_init__(self):
        for key in ("record_steps", "snapshot_steps", "profile_steps"):
            object.__setattr__(self, key, tuple(int(s) for s in sorted(set(getattr(self, key)))))
        n_end = self.n_steps
        for key in ("record_steps", "snapshot_steps", "profile_steps"):
            bad = [s for s in getattr(self, key) if not 0 <= s <= n_end]
            if bad:
                raise ValueError(f"{self.name}: {key} {bad} outside [0, {n_end}]")
        if self.track_steps < 1:
            raise ValueError("track_steps must be >= 1")

    @property
    def scene_obj(self) -> Scene:
        return Scene.from_dict(self.scene)

    @property
    def dt(self) -> float:
        return float(self.scene["dt"])

    @property
    def n_steps(self) -> int:
        return steps_of(self.t_end, self.dt)

    @property
    def cost(self) -> int:
        """Cell-steps: what the run costs, up to a constant."""
        return int(self.scene["nx"] * self.scene["ny"]) * self.n_steps

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        for key in ("record_steps", "snapshot_steps", "profile_steps"):
            d[key] = list(d[key])
        return d

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), sort_keys=True)

    @property
    def digest(self) -> str:
        """SHA-1 of the spec: a stored run counts as done only for the very same spec."""
        return hashlib.sha1(self.to_json().encode()).hexdigest()

    @classmethod
    def from_dict(cls, d: dict) -> "RunSpec":
        return cls(**d)


@dataclass(frozen=True)
class RunSet:
    """The runs that go into one HDF5 file; ``kind`` says which figures read it."""

    name: str
    kind: str  # "dynamics", "profiles" or "phase"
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


def make_run(label, seed, *, nx, ny, p0, zeta, t_end, dt=0.01, per_decade=12,
             snapshot_times=(), profile_times=(), name=None, **scene_fields) -> RunSpec:
    """A ``RunSpec`` from physical parameters; record times are log-spaced from t = 0.1."""
    scene = Scene(nx=nx, ny=ny, p0=p0, zeta=zeta, seed=seed, dt=dt, **scene_fields)
    n_end = steps_of(t_end, dt)
    record = log_record_steps(n_end, per_decade=per_decade, first=max(1, steps_of(0.1, dt)))
    snaps = [steps_of(t, dt) for t in snapshot_times if t <= t_end]
    profs = [steps_of(t, dt) for t in profile_times if t <= t_end]
    # every snapshot and profile time is also a record time, so the figures can quote S etc.
    record = np.unique(np.concatenate([record, snaps, profs]).astype(np.int64))
    track = max(1, min(steps_of(1.0, dt) if 1.0 >= dt else 1, n_end or 1))
    name = name or f"{label}_p{p0:g}_z{zeta:g}_s{seed}"
    return RunSpec(name=name, label=str(label), scene=scene.to_dict(), t_end=float(t_end),
                   record_steps=tuple(record.tolist()), snapshot_steps=tuple(snaps),
                   profile_steps=tuple(profs), track_steps=track)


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


# --------------------------------------------------------------------------- presets
@dataclass(frozen=True)
class Preset:
    """Sizes, times and run counts of one reproduction (see ``PRESETS``)."""

    name: str
    dyn_size: int
    dyn_seeds: int
    dyn_t: float
    snapshot_times: tuple  # Fig. 1b (and Fig. 3 from the first)
    prof_size: int
    prof_seeds: int
    prof_t: tuple  # times at which the profiles are pooled
    prof_from_dynamics: bool  # pool the profiles in the dynamics runs of set A (no extra runs)
    phase_size: int
    phase_seeds: int
    phase_t: float
    phase_p0: tuple
    phase_zeta: tuple
    resume_default: bool
    note: str = ""


PRESETS = {
    # about 1.8e9 cell-steps: ~2 minutes on 2 idle cores (measured: docs/reproducing.md)
    "quick": Preset(
        name="quick", dyn_size=24, dyn_seeds=4, dyn_t=2000.0, snapshot_times=(300.0, 2000.0),
        prof_size=24, prof_seeds=4, prof_t=(300.0, 1000.0), prof_from_dynamics=True,
        phase_size=16, phase_seeds=1, phase_t=300.0,
        phase_p0=(3.0, 3.2, 3.4, 3.6, 3.8),
        phase_zeta=(0.0, -0.025, -0.05, -0.075, -0.1, -0.125, -0.15, -0.2, -0.25, -0.3),
        resume_default=False,
        note="24x24 dynamics (4 runs a set, t = 2000), profiles from set A at t = 300 and 1000, "
             "16x16 sweep (1 run a point, t = 300)"),
    # the paper's sizes, run counts and times: hours to days of CPU, resumable
    "paper": Preset(
        name="paper", dyn_size=32, dyn_seeds=10, dyn_t=4.0e5, snapshot_times=(1.0e3, 1.0e4),
        prof_size=64, prof_seeds=20, prof_t=(1000.0,), prof_from_dynamics=False,
        phase_size=32, phase_seeds=3, phase_t=1.0e4,
        phase_p0=tuple(np.round(np.arange(3.0, 3.81, 0.1), 2).tolist()),
        phase_zeta=tuple(np.round(np.arange(0.0, -0.301, -0.02), 3).tolist()),
        resume_default=True,
        note="32x32 dynamics (10 runs a set, t = 4e5), 64x64 profiles (20 runs, t = 1000), "
             "32x32 sweep (3 runs a point, t = 1e4)"),
    # the tests' ensemble: seconds
    "tiny": Preset(
        name="tiny", dyn_size=8, dyn_seeds=2, dyn_t=5.0, snapshot_times=(2.0, 5.0),
        prof_size=8, prof_seeds=2, prof_t=(5.0,), prof_from_dynamics=True,
        phase_size=8, phase_seeds=1, phase_t=5.0, phase_p0=(3.2, 3.6), phase_zeta=(0.0, -0.3),
        resume_default=False, note="8x8 tissues, t = 5: for the tests"),
}


def dynamics_set(p: Preset, sets=FIG2_SETS) -> RunSet:
    runs = []
    for label, p0, zeta in sets:
        for seed in range(p.dyn_seeds):
            prof = p.prof_t if (p.prof_from_dynamics and label == sets[0][0]) else ()
            runs.append(make_run(label, seed, nx=p.dyn_size, ny=p.dyn_size, p0=p0, zeta=zeta,
                                 t_end=p.dyn_t, snapshot_times=p.snapshot_times,
                                 profile_times=prof))
    desc = (f"Figs. 1b, 1c, 2, 3 of Rozman et al. (PRL 2023): {len(sets)} parameter sets "
            f"({', '.join(f'{l}: p0={a:g}, zeta={b:g}' for l, a, b in sets)}) x {p.dyn_seeds} "
            f"seeds, {p.dyn_size}x{p.dyn_size} cells, t = 0..{p.dyn_t:g}")
    return RunSet("dynamics", "dynamics", tuple(runs), desc,
                  dict(sets=[list(s) for s in sets], preset=p.name,
                       profile_label=sets[0][0] if p.prof_from_dynamics else None))


def profiles_set(p: Preset, p0=3.2, zeta=-0.18) -> RunSet:
    runs = tuple(make_run("P", seed, name=f"P_s{seed}", nx=p.prof_size, ny=p.prof_size, p0=p0, zeta=zeta,
                          t_end=max(p.prof_t), snapshot_times=p.prof_t, profile_times=p.prof_t,
                          per_decade=6)
                 for seed in range(p.prof_seeds))
    desc = (f"Figs. 4, 5b: profiles around +1 defects, {p.prof_seeds} runs of "
            f"{p.prof_size}x{p.prof_size} cells, p0 = {p0:g}, zeta = {zeta:g}, at t = "
            f"{', '.join(f'{t:g}' for t in p.prof_t)}")
    return RunSet("profiles", "profiles", runs, desc,
                  dict(preset=p.name, profile_label="P", p0=p0, zeta=zeta))


def phase_set(p: Preset) -> RunSet:
    runs = []
    for p0 in p.phase_p0:
        for zeta in p.phase_zeta:
            for seed in range(p.phase_seeds):
                label = f"p{p0:g}_z{zeta:g}"
                runs.append(make_run(label, seed, nx=p.phase_size, ny=p.phase_size, p0=p0,
                                     zeta=zeta, t_end=p.phase_t, per_decade=6,
                                     name=f"{label}_s{seed}"))
    desc = (f"Phase diagram: p0 in {list(p.phase_p0)} x zeta in {list(p.phase_zeta)}, "
            f"{p.phase_seeds} seed(s) a point, {p.phase_size}x{p.phase_size} cells, "
            f"measured at t = {p.phase_t:g}")
    return RunSet("phase", "phase", tuple(runs), desc,
                  dict(preset=p.name, p0=list(p.phase_p0), zeta=list(p.phase_zeta),
                       t_measure=p.phase_t))


def preset_sets(name: str, sets=FIG2_SETS, which=("dynamics", "profiles", "phase")) -> list:
    """The run sets of a preset (``which`` picks among dynamics, profiles, phase)."""
    p = PRESETS[name]
    out = []
    if "dynamics" in which:
        out.append(dynamics_set(p, sets))
    if "profiles" in which and not p.prof_from_dynamics:
        out.append(profiles_set(p))
    if "phase" in which:
        out.append(phase_set(p))
    return out
