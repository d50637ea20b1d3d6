"""The scene: one validated, declarative description of a run.

A scene names the tissue, the physical parameters, the effects in play and the numerics; the
compiled core runs exactly what it names. Defaults are the paper's (Rozman, Sknepnek, Yeomans,
PRL 2023): k_p = 0.02, tau = 1, dt = 0.01, l0 = 0.01, hold 0.03, l' = 0.001, 32 x 32 cells.
"""
from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass, field

import numpy as np

from . import parameters as P
from .effects import PAPER_EFFECTS, PARAMETERS, REGISTRY, flags_for
from .integrators import INTEGRATORS
from .mesh.build import HEX_SIDE

DTYPES = ("float64",)

#: shape index of the regular hexagon
P_HEX = math.sqrt(8.0 * math.sqrt(3.0))
#: the measured extensile limit over the linear estimate 4 k_p (p_hex - p0): 1.5 at p0 = 3.2 for
#: k_p = 0.02-0.1, 2 at 0.2 (16x16, 9 of 10 seeds to t = 1000); at p0 = 3.6 above 4 for every
#: k_p (scripts/extensile_limit.py, docs/model.md "The extensile limit")
EXTENSILE_FACTOR = 1.5


def extensile_limit(k_p: float, p0: float) -> float:
    """The largest uniform zeta > 0 at which the tissue stays in the model's valid regime:
    EXTENSILE_FACTOR times the linear estimate 4 k_p (p_hex - p0). Above it the shape-tension
    coupling reinforces itself (junctions along the director get a negative target tension,
    and extending them elongates the cell further) and the tissue folds."""
    return EXTENSILE_FACTOR * 4.0 * k_p * max(P_HEX - p0, 0.0)


class ExtensileWarning(UserWarning):
    """A scene or environment drives zeta beyond ``extensile_limit``."""


def warn_if_extensile(zeta: float, k_p: float, p0: float, what: str, stacklevel: int = 3):
    limit = extensile_limit(k_p, p0)
    if zeta > limit:
        warnings.warn(f"{what} = {zeta:g} is beyond the extensile limit {limit:.3g} of k_p = "
                      f"{k_p:g}, p0 = {p0:g} (EXTENSILE_FACTOR x 4 k_p (p_hex - p0)): there the "
                      "shape-tension coupling reinforces itself and the tissue folds within a "
                      "few time units, outside the model's valid regime (docs/model.md, 'The "
                      "extensile limit')", ExtensileWarning, stacklevel=stacklevel)


class SceneError(ValueError):
    """A scene field is out of its allowed range; the message names the field."""


@dataclass(frozen=True)
class Scene:
    """Every physical and numerical parameter of a run (lengths in sqrt(A0), times in eta/(K_A A0)).

    Attributes:
        nx, ny: cells of the hexagonal lattice along x and y (ny even, both >= 4).
        p0: target shape index. k_p: perimeter modulus. zeta: activity of every cell
            (the shape-tension coupling constant; negative favours tension along the director).
        tau: relaxation time of the junction tensions.
        dt: time step. l0: T1 length threshold. hold: lifetime of a four-fold vertex.
        l_new: length of the junction a T1 creates.
        perturbation: maximal random displacement of the initial lattice vertices.
        seed: seed of the initial perturbation.
        effects: the physical effects in play (see ``vertex_env.effects.REGISTRY``).
        integrator: time scheme. tolerance: error target of adaptive schemes. dtype: precision.
        threads: threads for the passes over one tissue (1: the serial kernels). Results are
            bit-identical for any value; more than the machine has run as many as it has.
        crossings: what happens to cells that are no longer simple polygons. Under every
            policy the T1 rule collapses a junction shorter than ``l0`` that has turned inside
            out (it shrank through zero, or folded over a neighbour, within one step).
            ``"repair"`` (default): every step also gives the T1 the rule missed to a
            junction longer than ``l0`` (up to ``30 l0``) that has turned inside out and is
            the shortest at its folded end: merged at once, held, and resolved at ``1.5 l0``
            so it is not merged again at once (``t1.repair_inversions``); logged and counted
            (``Simulation.repair_events``). A cell whose sides cross with no junction to
            collapse (a corner closing through zero angle, a cell pinched at a neck) gets a
            contact after the T1 phase: the end point that passed least far behind the other
            side is put back onto its line (``vertex_env.contact``, up to 15 l0 deep; logged
            as ``Simulation.contact_events``). Then it checks like ``"raise"``
            (docs/model.md has the measured rates). ``"raise"`` (the paper's rule and nothing
            more): at the end of every compiled call (each ``run``/``step``, and every
            ``Simulation.chunk_steps`` steps) a crossing stops the run with
            ``NumericalInstabilityError`` naming the cells; set A at 32x32 stopped so in 4 of
            5 runs before t = 5000. ``"collapse"``: every step collapses the shortest junction
            of any vertex whose edges have turned round, whatever its length (a pass over
            every vertex), then checks like ``"raise"``. ``"allow"``: no check; the state may
            then be no tiling (``Simulation.check`` says so).
    """

    nx: int = 32
    ny: int = 32
    p0: float = 3.2
    k_p: float = 0.02
    zeta: float = -0.18
    tau: float = 1.0
    dt: float = 0.01
    l0: float = 0.01
    hold: float = 0.03
    l_new: float = 0.001
    perturbation: float = 0.1
    seed: int = 0
    effects: tuple = field(default=PAPER_EFFECTS)
    integrator: str = "euler"
    tolerance: float = 1e-6
    dtype: str = "float64"
    threads: int = 1
    crossings: str = "repair"
    # a field for each parameter an effect declares that has none above (a new effect's):
    # ``vertex_env.effects.PARAMETERS`` gives its name, default and range
    for _p in PARAMETERS:
        if _p.name not in __annotations__:
            __annotations__[_p.name] = float
            locals()[_p.name] = _p.default
    del _p

    def __post_init__(self):
        object.__setattr__(self, "effects", tuple(self.effects))
        for name in ("nx", "ny", "seed", "threads"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
                raise SceneError(f"{name} must be an integer, got {value!r}")
            object.__setattr__(self, name, int(value))
        for name in ("nx", "ny"):
            if getattr(self, name) < 4:
                raise SceneError(f"{name} must be at least 4 (the box must hold 4 cells across), "
                                 f"got {getattr(self, name)}")
        if self.ny % 2:
            raise SceneError(f"ny must be even for a periodic hexagonal lattice, got {self.ny}")
        if self.seed < 0:
            raise SceneError(f"seed must be >= 0, got {self.seed}")
        if self.threads < 1:
            raise SceneError(f"threads must be >= 1, got {self.threads}")
        for spec in PARAMETERS:  # the effects' parameters, validated as their modules declare
            problem = spec.problem(getattr(self, spec.name))
            if problem:
                raise SceneError(problem)
            object.__setattr__(self, spec.name, float(getattr(self, spec.name)))
        for name in ("dt", "perturbation", "tolerance"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating,
                                                                 np.integer)):
                raise SceneError(f"{name} must be a number, got {value!r}")
            if not math.isfinite(value):
                raise SceneError(f"{name} must be finite, got {value}")
            object.__setattr__(self, name, float(value))
        for name in ("dt", "tolerance"):
            if not getattr(self, name) > 0:
                raise SceneError(f"{name} must be > 0, got {getattr(self, name)}")
        if not 0 <= self.perturbation <= 0.4 * HEX_SIDE:
            raise SceneError(f"perturbation must be in [0, {0.4 * HEX_SIDE:.3f}] (0.4 hexagon "
                             f"sides) so the initial cells stay convex, got {self.perturbation}")
        unknown = [e for e in self.effects if e not in REGISTRY]
        if unknown:
            raise SceneError(f"effects: unknown {unknown}; known are {sorted(REGISTRY)}")
        if len(set(self.effects)) != len(self.effects):
            raise SceneError(f"effects: listed twice in {self.effects}")
        if "area" not in self.effects:
            raise SceneError("effects must include 'area': without area elasticity nothing "
                             "keeps cells from collapsing")
        if self.crossings not in P.CROSSING_POLICIES:
            raise SceneError(f"crossings must be one of {tuple(P.CROSSING_POLICIES)}, got "
                             f"{self.crossings!r}")
        if self.integrator not in INTEGRATORS:
            raise SceneError(f"integrator must be one of {INTEGRATORS}, got {self.integrator!r}")
        if self.dtype == "float32":
            raise SceneError("dtype='float32' is not offered: in this core it measured slower "
                             "than float64 (0.7x on the junction pass) with ~1e-5 length "
                             "errors; see 'Precision' in the README")
        if self.dtype not in DTYPES:
            raise SceneError(f"dtype must be one of {DTYPES}, got {self.dtype!r}")
        warn_if_extensile(self.zeta, self.k_p, self.p0, "zeta", stacklevel=4)

    # ------------------------------------------------------------------ derived
    @property
    def n_cells(self) -> int:
        return self.nx * self.ny

    @property
    def box(self) -> np.ndarray:
        return np.array([self.nx * math.sqrt(3.0) * HEX_SIDE, self.ny * 1.5 * HEX_SIDE])

    @property
    def flags(self) -> int:
        return flags_for(self.effects) | (INTEGRATORS.index(self.integrator) << P.INTEGRATOR_SHIFT)

    def steps_in(self, duration: float) -> int:
        """The whole number of steps of ``dt`` in ``duration``: the one check behind every
        fixed-step run (``Simulation.run``, batches, long runs, the command line). Raises
        ``ValueError`` if ``duration`` is not a finite number >= 0 or not a whole number of
        steps (to 1e-9 relative)."""
        duration = float(duration)
        if not math.isfinite(duration) or duration < 0:
            raise ValueError(f"duration must be a finite number >= 0, got {duration}")
        n = int(round(duration / self.dt))
        if abs(n * self.dt - duration) > 1e-9 * max(1.0, duration):
            raise ValueError(f"duration {duration} is not a whole number of steps of dt = "
                             f"{self.dt}")
        return n

    def kernel_params(self, box) -> np.ndarray:
        params = np.zeros(max([P.N_PARAMS] + [p.slot + 1 for p in PARAMETERS]))
        for spec in PARAMETERS:
            params[spec.slot] = getattr(self, spec.name)
        params[P.DT] = self.dt
        params[P.MAX_EDGE] = 0.5 * float(np.min(box))
        params[P.TOLERANCE] = self.tolerance
        params[P.CROSSINGS] = P.CROSSING_POLICIES[self.crossings]
        return params

    def replace(self, **changes) -> "Scene":
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["effects"] = list(self.effects)
        return d

    @classmethod
    def from_dict(cls, data: dict) -> "Scene":
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = set(data) - names
        if unknown:
            raise SceneError(f"unknown scene fields {sorted(unknown)}")
        return cls(**data)


def _check_defaults():
    """The dataclass defaults are the effects' declared ones (a field written above must agree
    with its module)."""
    fields = {f.name: f.default for f in dataclasses.fields(Scene)}
    for spec in PARAMETERS:
        if fields.get(spec.name) != spec.default:
            raise ImportError(f"Scene.{spec.name} defaults to {fields.get(spec.name)!r}, its "
                              f"effect declares {spec.default!r}")


_check_defaults()
