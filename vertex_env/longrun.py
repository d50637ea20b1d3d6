"""Long runs that survive being killed: advance in chunks, checkpoint after each, resume.

``run_resumable`` writes the checkpoint atomically after every chunk (see ``io``), so a run
killed at any moment loses at most the chunk in progress, and resuming from the checkpoint is
bit-identical to never having stopped. ``chunk_report`` is what the long-run script logs per
chunk: time, energy, order, invariants and their drift.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .scene import Scene
from .simulation import Simulation


def run_resumable(scene: Scene, duration: float, checkpoint, every: float = 100.0,
                  on_chunk=None, progress: bool = False) -> Simulation:
    """Run ``scene`` to time ``duration``, checkpointing to ``checkpoint`` every ``every``.

    If the checkpoint exists (a killed earlier attempt), continue from it; its scene must be
    ``scene``. ``on_chunk(sim)`` is called after each checkpoint.
    """
    checkpoint = Path(checkpoint)
    if checkpoint.exists():
        sim = Simulation.load(checkpoint)
        if sim.scene != scene:
            raise ValueError(f"{checkpoint} holds a run of another scene: {sim.scene}")
    else:
        sim = Simulation(scene)
    steps_total = scene.steps_in(duration)
    steps_chunk = scene.steps_in(every)
    if steps_chunk < 1:
        raise ValueError(f"every must be at least one step (dt = {scene.dt}), got {every}")
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=steps_total, initial=sim.steps, unit="step", desc="long run")
    try:
        while sim.steps < steps_total:
            n = min(steps_chunk, steps_total - sim.steps)
            sim.step(n)
            sim.save(checkpoint)
            if bar is not None:
                bar.update(n)
            if on_chunk is not None:
                on_chunk(sim)
    finally:
        if bar is not None:
            bar.close()
    return sim


def chunk_report(sim: Simulation) -> dict:
    """Invariants and observables of the current state, for a long-run log."""
    from .observables import mean_shape_index, nematic_order

    geom = sim.geometry()
    box_area = float(sim.box[0] * sim.box[1])
    sim.check()  # raises on any broken invariant
    energy = sim.energy()
    return {
        "t": sim.t,
        "steps": sim.steps,
        "area_error": float(abs(geom.area.sum() - box_area) / box_area),
        "min_area": float(geom.area.min()),
        "max_sides": int(geom.sides.max()),
        "e_vm": float(energy.passive),
        "e_total": float(energy.total),
        "S": float(nematic_order(sim)),
        "q": float(mean_shape_index(sim)),
        "t1": int(len(sim.t1_events)),
        "max_abs_tension": float(np.abs(sim.tensions).max()),
    }
