"""``Simulation``: the state of one tissue and the Python face of the compiled step loop.

Holds the arrays (``mesh.halfedge.Tissue``), the geometry and work buffers, and the scene.
Advances in compiled chunks, drains the T1 log between chunks, raises
``NumericalInstabilityError`` (with the last good state kept) when a step would break the tissue.
"""
from __future__ import annotations

from collections import namedtuple
from pathlib import Path

import numba
import numpy as np

from . import parameters as P
from .effects.compose import energies
from .geometry import MAX_SIDES, allocate_geometry
from .mesh.build import from_polygons, hexagonal_lattice
from .mesh.cells import cell_table
from .mesh.check import check_tissue
from .mesh.halfedge import (
    COUNTER_EVENTS,
    COUNTER_HOLDS,
    COUNTER_STEP,
    EVENT_COLUMNS,
    EVENT_CONTACT,
    EVENT_MERGE,
    EVENT_REPAIR,
    Tissue,
    copy_tissue,
    vertex_degree,
    wrap_vertices,
)
from .periodic import wrap
from .scene import Scene
from .stepper import advance, allocate_work, reset_work, state_rates

Energy = namedtuple("Energy", ["passive", "line_tension", "total"])
Energy.__doc__ = "e_VM, sum_j gamma_j l_j, and their sum (the paper's Fig. 1c energy)."

T1_DTYPE = np.dtype([("time", "f8"), ("vertex", "i8"), ("cells_lost", "i8", (2,)),
                     ("cells_gained", "i8", (2,)), ("junction", "i8")])
CONTACT_DTYPE = np.dtype([("time", "f8"), ("vertex", "i8"), ("cells", "i8", (4,)),
                          ("junction", "i8")])


def _t1_records(ev: np.ndarray) -> np.ndarray:
    """Rows of the topology log (merges) as ``T1_DTYPE`` records."""
    out = np.zeros(len(ev), T1_DTYPE)
    out["time"] = ev[:, 0]
    out["vertex"] = ev[:, 2]
    out["cells_lost"] = ev[:, 3:5]
    out["cells_gained"] = ev[:, 5:7]
    out["junction"] = ev[:, 7]
    return out


class NumericalInstabilityError(RuntimeError):
    """A step would have broken the tissue; the simulation holds the last good state.

    Attributes: ``time``, ``step``, ``reason``, ``cells`` (the cells involved), ``junctions``.
    """

    def __init__(self, message, *, time, step, reason, cells=(), junctions=()):
        super().__init__(message)
        self.time = time
        self.step = step
        self.reason = reason
        self.cells = tuple(int(c) for c in cells)
        self.junctions = tuple(int(j) for j in junctions)


KernelState = namedtuple("KernelState", ["tissue", "geometry", "work", "params", "flags",
                                         "chunks"])
KernelState.__doc__ = """What the compiled step loop takes for one simulation, by reference.

``tissue`` (``mesh.halfedge.Tissue``: the state), ``geometry`` (``geometry.Geometry``: scratch
the loop refreshes), ``work`` (``stepper.Work``: scratch, the last good state, evaluation
counters), ``params`` (the parameter vector, laid out in ``parameters``), ``flags`` (effect and
integrator bits, ``Scene.flags``), ``chunks`` (None for the serial passes; n: the threaded
passes cut each loop into n pieces). ``stepper.advance(tissue, geometry, work, params, flags,
nsteps, t_end, chunks)`` advances the simulation in place; whoever calls a kernel that
advances these arrays (``batch.SimulationBatch``) hands its status to
``Simulation.kernel_returned`` right after, as ``Simulation.run`` does itself."""


class Simulation:
    """A vertex-model tissue advancing in time under a ``Scene``.

    ``Simulation(scene)`` starts from the perturbed hexagonal lattice of the paper (seeded by
    ``scene.seed``); ``Simulation.from_cells`` from any valid tiling; ``Simulation.load`` from a
    checkpoint. Vertex and junction indices are slots: a T1 merge frees one of each until its
    resolution, so ``vertex_alive`` / ``junction_alive`` say which slots are in use.
    """

    chunk_steps = 4096  # steps per compiled call; the result does not depend on it

    def __init__(self, scene: Scene | None = None):
        scene = Scene() if scene is None else scene
        if not isinstance(scene, Scene):
            raise TypeError(f"scene must be a vertex_env.Scene, got {type(scene).__name__}")
        vertices, cells, box = hexagonal_lattice(scene.nx, scene.ny)
        rng = np.random.default_rng(scene.seed)
        radius = rng.uniform(0.0, scene.perturbation, len(vertices))
        angle = rng.uniform(0.0, 2.0 * np.pi, len(vertices))
        tissue = from_polygons(vertices, cells, box)
        tissue.pos[:, 0] += radius * np.cos(angle)
        tissue.pos[:, 1] += radius * np.sin(angle)
        wrap_vertices(tissue)
        self._attach(scene, tissue, fresh=True)

    @classmethod
    def from_cells(cls, vertices, cells, box, scene: Scene | None = None) -> "Simulation":
        """Start from any tiling of the periodic box (cells counter-clockwise, vertex degree 3
        or 4).

        Vertex rows that no cell names are kept as free slots, so the simulator's own export
        (``vertices``, ``cells()``, ``box``, which has such rows while a four-fold vertex is
        held) imports with the same indices. Raises ``mesh.InvalidTilingError`` naming the
        faulty cell or vertex.
        """
        scene = Scene() if scene is None else scene
        return cls._from_tissue(scene, from_polygons(vertices, cells, box), fresh=True)

    # ------------------------------------------------------------------ set-up
    @classmethod
    def _from_tissue(cls, scene: Scene, tissue: Tissue, fresh: bool, events=()) -> "Simulation":
        """The one constructor from arrays (``from_cells``, ``copy``, ``load``): a simulation
        of ``scene`` that owns ``tissue``; ``fresh`` for a tiling that was never stepped
        (validated, tensions' previous lengths and the holds of its four-fold vertices set);
        ``events``: the topology history so far (arrays of ``EVENT_COLUMNS`` rows)."""
        sim = cls.__new__(cls)
        sim._attach(scene, tissue, fresh)
        sim._events = [np.array(e, dtype=np.float64) for e in events if len(e)]
        return sim

    def _attach(self, scene: Scene, tissue: Tissue, fresh: bool):
        from .mesh.build import InvalidTilingError

        self.scene = scene
        self._tissue = tissue
        nv, nj, nc = len(tissue.pos), len(tissue.junction_alive), len(tissue.cell_he)
        self._geom = allocate_geometry(nv, nj, nc)
        self._work = allocate_work(nv, nj, nc, threaded=scene.threads > 1)
        self._params = scene.kernel_params(tissue.box)
        self._flags = scene.flags
        # the threaded passes cut each loop into two pieces per thread; None: the serial ones
        self._chunks = None if scene.threads == 1 else np.int64(2 * scene.threads)
        self._events = []  # drained chunks of the T1 log
        from .geometry import build_cell_table

        if build_cell_table(tissue, self._geom) != P.OK:
            raise InvalidTilingError(f"cell {int(self._geom.diag[1])} has more than "
                                     f"{MAX_SIDES} sides, more than the cell table holds")
        if fresh:
            tissue.zeta[:] = scene.zeta
            tissue.clock[1] = scene.dt
            status = self._geometry()
            if status != P.OK:
                raise InvalidTilingError(self._status_message(status, "the tiling given"))
            box_area = float(tissue.box[0] * tissue.box[1])
            total = float(self._geom.area.sum())
            if abs(total - box_area) > 1e-9 * box_area:
                raise InvalidTilingError(
                    f"the cells cover an area of {total:.10g} but the box is {box_area:.10g}: "
                    "cells overlap or leave gaps")
            tissue.prev_length[:] = np.where(tissue.junction_alive == 1, self._geom.length, 0.0)
            for v in range(nv):
                if tissue.vertex_he[v] >= 0 and vertex_degree(tissue, v) == 4:
                    tissue.hold_release[v] = tissue.clock[0] + scene.hold
                    tissue.hold_he[v] = -1
                    tissue.holds[tissue.counters[COUNTER_HOLDS]] = v
                    tissue.counters[COUNTER_HOLDS] += 1

    def _geometry(self, with_shape=True) -> int:
        from .geometry import compute_geometry

        return compute_geometry(self._tissue, self._tissue.pos, self._geom,
                                self._params[P.MAX_EDGE], with_shape)

    # ------------------------------------------------------------------ running
    @property
    def t(self) -> float:
        return float(self._tissue.clock[0])

    @property
    def steps(self) -> int:
        return int(self._tissue.counters[COUNTER_STEP])

    def run(self, duration: float, progress: bool = False) -> "Simulation":
        """Advance simulated time by ``duration``.

        Fixed-step schemes need a whole number of steps; the adaptive scheme lands on the end
        time exactly (its last step is clipped), so the end of a run is a step boundary.
        """
        duration = float(duration)
        if not np.isfinite(duration) or duration < 0:
            raise ValueError(f"duration must be a finite number >= 0, got {duration}")
        if self.scene.integrator == "adaptive":
            return self._advance(np.iinfo(np.int64).max, self.t + duration, progress, duration)
        return self.step(self.scene.steps_in(duration), progress=progress)

    def step(self, n: int = 1, progress: bool = False) -> "Simulation":
        """Advance ``n`` time steps (accepted steps, for the adaptive scheme)."""
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
            raise ValueError(f"n must be a whole number >= 0, got {n!r}")
        return self._advance(int(n), np.inf, progress, None)

    def _advance(self, n, t_end, progress, duration):
        bar = None
        if progress:
            from tqdm.auto import tqdm

            total = duration if duration is not None else n
            bar = tqdm(total=total, unit="t" if duration is not None else "step",
                       desc="vertex_env", leave=False)
        left = n
        t_start = self.t
        threads = numba.get_num_threads()
        try:
            numba.set_num_threads(min(self.scene.threads, numba.config.NUMBA_NUM_THREADS))
            while left > 0:
                status, done = advance(self._tissue, self._geom, self._work, self._params,
                                       self._flags, min(left, self.chunk_steps), t_end,
                                       self._chunks)
                error = self.kernel_returned(status)
                left -= done
                if bar is not None:
                    bar.update(done if duration is None else self.t - t_start - bar.n)
                if error is not None:
                    raise error
                if done == 0 and status == P.OK:
                    break  # the adaptive scheme reached t_end
        finally:
            numba.set_num_threads(threads)
            if bar is not None:
                bar.close()
        return self

    @property
    def kernel_state(self) -> KernelState:
        """The arrays and scalars the compiled step loop takes (see ``KernelState``), for code
        that runs kernels on this simulation itself (``batch``, benchmarks); read-only use
        unless a kernel advances the state, then call ``kernel_returned``."""
        return KernelState(self._tissue, self._geom, self._work, self._params, self._flags,
                           self._chunks)

    def kernel_returned(self, status: int):
        """Book-keeping after a compiled call advanced ``kernel_state``: moves the kernel's T1
        log into the history (the log buffer is reused by the next call) and returns the
        ``NumericalInstabilityError`` a failure status stands for (None for OK or a full log)."""
        self._drain_events()
        if status in (P.OK, P.LOG_FULL):
            return None
        return self._instability(status)

    def _drain_events(self):
        count = int(self._tissue.counters[COUNTER_EVENTS])
        if count:
            self._events.append(self._tissue.events[:count].copy())
            self._tissue.counters[COUNTER_EVENTS] = 0

    def _status_message(self, status, where):
        index = int(self._geom.diag[1])
        detail = {
            P.BAD_EDGE: f"junction {index}",
            P.BAD_CELL: f"cell {index}",
            P.BAD_TENSION: f"junction {index}",
        }.get(status, "")
        return f"{where}: {P.STATUS_TEXT.get(status, status)} ({detail})"

    def _instability(self, status):
        index = int(self._geom.diag[1])
        cells, junctions = (), ()
        if status in (P.BAD_CELL, P.TOO_MANY_SIDES):
            cells = (index,)
        elif status in (P.BAD_EDGE, P.BAD_TENSION):
            junctions = (index,)
            cells = (int(self._tissue.he_cell[2 * index]), int(self._tissue.he_cell[2 * index + 1]))
        triangle = status == P.BAD_CELL and int(self._geom.sides[index]) == 3
        if status == P.CROSSING:
            from .mesh.simplicity import crossing_cells

            cells = tuple(int(c) for c in crossing_cells(self._geom))
        if status == P.BAD_TOPOLOGY:
            remedy = "report this tiling: the T1 rule met a configuration it cannot resolve"
        elif status == P.CROSSING:
            remedy = ("the tissue has left the regime the paper's rules describe (a junction "
                      "longer than 30 l0 folded over, or a vertex passed through an edge of "
                      "its own cell: no T1 undoes that): "
                      + ("" if self.scene.crossings == "repair" else
                         "Scene(crossings='repair') repairs junctions up to 30 l0 that turned "
                         "inside out, ")
                      + "weaker activity or a smaller dt avoids them, and "
                        "Scene(crossings='allow') goes on regardless")
        elif status == P.TOO_MANY_SIDES:
            remedy = ("the tissue has left the vertex model's regime (T1 cascades); weaker "
                      "activity or a larger l0/l' ratio")
        elif triangle:
            remedy = ("a three-sided cell collapsed; the paper's model has no T2 (extrusion) "
                      "and forbids T1 on triangles, so a smaller dt only delays this: weaken "
                      "the activity")
        elif self.scene.integrator == "adaptive":
            remedy = "loosen the tolerance or lower dt (the largest step)"
        else:
            remedy = "use a smaller dt, or integrator='adaptive'"
        reason = P.STATUS_TEXT.get(status, str(status))
        if status == P.CROSSING:
            kept = "The simulation keeps this state, crossing included"
        else:
            kept = "The simulation keeps the last good state"
            if self._geometry(with_shape=False) != P.OK:
                kept = ("The simulation keeps the state the failure left (a T1 transition had "
                        "changed it: its geometry fails too)")
            else:
                from .mesh.simplicity import crossing_cells

                crossed = crossing_cells(self._geom).tolist()
                if crossed:  # the run had left the tissue regime within the failing call
                    kept = (f"The simulation keeps the last good state, whose cells {crossed} "
                            "cross themselves (checked only where calls end)")
        msg = (f"step {self.steps} (t = {self.t:.6g}): {reason}; cells {list(cells)}, junctions "
               f"{list(junctions)}. {kept} (t = {self.t:.6g}); save() it to inspect. "
               f"Remedy: {remedy} (dt = {self.scene.dt}).")
        return NumericalInstabilityError(msg, time=self.t, step=self.steps, reason=reason,
                                         cells=cells, junctions=junctions)

    # ------------------------------------------------------------------ state
    @property
    def tissue(self) -> Tissue:
        """The raw arrays (see ``mesh.halfedge``), for compiled observables; do not modify."""
        return self._tissue

    @property
    def box(self) -> np.ndarray:
        return self._tissue.box.copy()

    @property
    def vertex_alive(self) -> np.ndarray:
        return self._tissue.vertex_he >= 0

    @property
    def junction_alive(self) -> np.ndarray:
        return self._tissue.junction_alive.astype(bool)

    @property
    def vertices(self) -> np.ndarray:
        """(nv, 2) vertex positions wrapped into the box (free slots sit at the origin)."""
        return wrap(self._tissue.pos, self._tissue.box)

    def cells(self) -> list:
        """One counter-clockwise array of vertex indices per cell."""
        offsets, half_edges = cell_table(self._tissue)
        flat = self._tissue.he_origin[half_edges]
        return [flat[offsets[c]: offsets[c + 1]] for c in range(len(offsets) - 1)]

    def junctions(self) -> np.ndarray:
        """(nj, 2) vertex indices of each junction slot (-1 for free slots)."""
        return self._tissue.he_origin.reshape(-1, 2).copy()

    def junction_cells(self) -> np.ndarray:
        """(nj, 2) the two cells each junction separates (-1 for free slots)."""
        return self._tissue.he_cell.reshape(-1, 2).copy()

    @property
    def tensions(self) -> np.ndarray:
        """Active tension gamma_j per junction slot (0 for free slots)."""
        return self._tissue.tension.copy()

    @property
    def zeta(self) -> np.ndarray:
        return self._tissue.zeta.copy()

    def set_zeta(self, value) -> None:
        """Set the activity: one number for every cell, or one per cell."""
        nc = len(self._tissue.zeta)
        arr = np.asarray(value, dtype=np.float64)
        if arr.ndim == 0:
            arr = np.full(nc, float(arr))
        if arr.shape != (nc,):
            raise ValueError(f"zeta must be a number or an array of shape ({nc},), got shape "
                             f"{arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ValueError("zeta must be finite everywhere")
        self._tissue.zeta[:] = arr

    def geometry(self):
        """Fresh geometry (areas, perimeters, centres, directors) of the current state."""
        self._geometry(with_shape=True)
        return self._geom

    def forces(self) -> np.ndarray:
        """(nv, 2) total force on each vertex (= velocity) at the current state and tensions."""
        status = state_rates(self._tissue, self._geom, self._work, self._params, self._flags,
                             self._chunks)
        if status != P.OK:
            raise self._instability(status)
        return self._work.force.copy()

    def tension_rates(self) -> np.ndarray:
        state_rates(self._tissue, self._geom, self._work, self._params, self._flags, self._chunks)
        return self._work.tension_rate.copy()

    def energy(self) -> Energy:
        """e_VM = sum (a-1)^2 + k_p (p-p0)^2, the line-tension sum, and their total."""
        self._geometry(with_shape=False)
        passive, line = energies(self._tissue, self._geom, self._params, self._flags,
                                 self._tissue.tension)
        return Energy(passive, line, passive + line)

    @property
    def topology_events(self) -> np.ndarray:
        """Every merge and resolution so far, as rows of ``mesh.halfedge.EVENT_COLUMNS``."""
        self._drain_events()
        if not self._events:
            return np.zeros((0, len(EVENT_COLUMNS)))
        return np.concatenate(self._events)

    @property
    def t1_events(self) -> np.ndarray:
        """One record per T1 (at its merge): time, vertex, cells_lost, cells_gained, junction;
        the crossing repairs (``repair_events``) among them, since a repair is a T1."""
        ev = self.topology_events
        return _t1_records(ev[(ev[:, 1] == EVENT_MERGE) | (ev[:, 1] == EVENT_REPAIR)])

    def _tally(self, name: str, kinds: tuple) -> int:
        """A running count of the logged events of ``kinds``: a call costs only the log chunks
        drained since the last one (filtering ``topology_events`` rebuilds the whole history)."""
        self._drain_events()
        tallies = self.__dict__.setdefault("_tallies", {})
        counted, total = tallies.get(name, (0, 0))
        if counted > len(self._events):  # the log was replaced (restore, load): count afresh
            counted, total = 0, 0
        for chunk in self._events[counted:]:
            total += int(np.count_nonzero(np.isin(chunk[:, 1], kinds)))
        tallies[name] = (len(self._events), total)
        return total

    @property
    def t1_count(self) -> int:
        """Number of T1 transitions (counted at their merge) so far, repairs among them (a
        running tally)."""
        return self._tally("t1", (EVENT_MERGE, EVENT_REPAIR))

    @property
    def repair_events(self) -> np.ndarray:
        """The crossing repairs so far (``Scene.crossings="repair"``, ``t1.repair_inversions``),
        as ``t1_events`` records: each the T1 the paper's rule missed for a junction longer than
        ``l0`` that turned inside out, merged the step it did (and resolved at 1.5 l0 after
        the hold)."""
        ev = self.topology_events
        return _t1_records(ev[ev[:, 1] == EVENT_REPAIR])

    @property
    def repair_count(self) -> int:
        """Number of crossing repairs so far (each also counted in ``t1_count``; a running
        tally)."""
        return self._tally("repair", (EVENT_REPAIR,))

    @property
    def contact_events(self) -> np.ndarray:
        """The crossing repair's contacts so far (``vertex_env.contact``): rows of ``time``,
        ``vertex`` (the one put back), ``cells`` (the three or four round it, -1 padding) and
        ``junction`` (of the side it touched). Contacts are not T1s."""
        ev = self.topology_events
        ev = ev[ev[:, 1] == EVENT_CONTACT]
        out = np.zeros(len(ev), CONTACT_DTYPE)
        out["time"] = ev[:, 0]
        out["vertex"] = ev[:, 2]
        out["cells"] = ev[:, 3:7]
        out["junction"] = ev[:, 7]
        return out

    @property
    def contact_count(self) -> int:
        """Number of contacts so far (a running tally)."""
        return self._tally("contact", (EVENT_CONTACT,))

    @property
    def effect_calls(self) -> dict:
        """How many times each effect was evaluated (shows that disabled effects cost nothing)."""
        from .effects import (
            CALL_AREA,
            CALL_DIRECTORS,
            CALL_PERIMETER,
            CALL_SHAPE_TENSION,
            CALL_T1_SCAN,
        )

        c = self._work.calls
        return {"area": int(c[CALL_AREA]), "perimeter": int(c[CALL_PERIMETER]),
                "shape_tension": int(c[CALL_SHAPE_TENSION]), "t1": int(c[CALL_T1_SCAN]),
                "directors": int(c[CALL_DIRECTORS])}

    def crossing_cells(self) -> np.ndarray:
        """Indices of the cells whose boundaries cross themselves now (``mesh.simplicity``):
        empty for a tiling. A run under ``crossings="allow"`` (or continued past a
        ``CROSSING`` stop) may hold some."""
        from .mesh.check import TopologyError
        from .mesh.simplicity import crossing_cells

        status = self._geometry(with_shape=False)
        if status != P.OK:
            raise TopologyError(self._status_message(status, "geometry"))
        return crossing_cells(self._geom)

    def check(self, simple: bool = True) -> None:
        """Raise ``mesh.TopologyError`` on any broken invariant of the current state: the
        half-edge structure (``mesh.check``), positive areas that add up to the box, and (with
        ``simple``) every cell a simple polygon (``mesh.simplicity``)."""
        from .mesh.check import TopologyError
        from .mesh.simplicity import crossing_cells

        status = self._geometry(with_shape=False)
        check_tissue(self._tissue, self._geom.area)
        if status != P.OK:
            raise TopologyError(self._status_message(status, "geometry"))
        crossing = crossing_cells(self._geom) if simple else ()
        if len(crossing):
            raise TopologyError(f"cells {crossing.tolist()} are not simple polygons (their "
                                "boundaries cross themselves)")

    def copy(self, scene: Scene | None = None) -> "Simulation":
        """An independent simulation in exactly this state (positions, tensions, topology,
        clock, T1 holds and history). With ``scene``, advanced from now on under that scene
        instead (other integrator, dt, effects, parameters; same nx, ny)."""
        if scene is not None and (scene.nx, scene.ny) != (self.scene.nx, self.scene.ny):
            raise ValueError("copy(scene) keeps the tissue: nx, ny must not change")
        return Simulation._from_tissue(self.scene if scene is None else scene,
                                       copy_tissue(self._tissue), fresh=False,
                                       events=self._events)

    def restore(self, other: "Simulation") -> "Simulation":
        """Put this simulation, in place, into exactly the state of ``other`` (what
        ``other.copy()`` would give: positions, tensions, topology, clock, holds, T1 history,
        scene). Every array keeps its identity, so a ``SimulationBatch`` holding this simulation
        stays valid (an environment's reset uses it). Both need the same tissue size, effects,
        integrator and threads."""
        if not isinstance(other, Simulation):
            raise TypeError(f"restore() takes a Simulation, got {type(other).__name__}")
        mine = (self._tissue.pos.shape, self._tissue.junction_alive.shape,
                self._tissue.cell_he.shape, self._tissue.events.shape, self._flags,
                self.scene.threads)
        theirs = (other._tissue.pos.shape, other._tissue.junction_alive.shape,
                  other._tissue.cell_he.shape, other._tissue.events.shape, other._flags,
                  other.scene.threads)
        if mine != theirs:
            raise ValueError("restore() needs a simulation of the same tissue size, effects, "
                             f"integrator and threads (shapes and flags {theirs} against {mine})")
        for dst, src in zip(self._tissue, other._tissue):
            dst[...] = src
        from .geometry import build_cell_table

        build_cell_table(self._tissue, self._geom)
        self.scene = other.scene
        self._params[:] = other._params
        self._events = [e.copy() for e in other._events]
        self._tallies = dict(getattr(other, "_tallies", {}))
        reset_work(self._work)  # as a fresh copy's: no T1 stamps of this simulation's history
        return self

    # ------------------------------------------------------------------ checkpoints
    def save(self, path) -> Path:
        """Write a checkpoint from which ``load`` resumes bit for bit."""
        from .io import write_checkpoint

        return write_checkpoint(path, self.scene, self._tissue, self.topology_events)

    @classmethod
    def load(cls, path) -> "Simulation":
        """The simulation a checkpoint holds; raises ``CheckpointError`` for anything but an
        intact checkpoint of this format and version."""
        from .io import read_checkpoint

        ck = read_checkpoint(path)
        sim = cls._from_tissue(ck.scene, ck.tissue, fresh=False, events=[ck.events])
        if ck.version == 1:  # written before steps ended with their T1 phase: run it now
            from .stepper import finish_step

            error = sim.kernel_returned(finish_step(*sim.kernel_state))
            if error is not None:
                raise error
        return sim
