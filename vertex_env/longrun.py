"""Long runs that survive being killed: advance in chunks, checkpoint after each, resume.

``run_resumable`` writes the checkpoint atomically after every chunk (see ``io``), so a run
killed at any moment loses at most the chunk in progress, and resuming from the checkpoint is
bit-identical to never having stopped; a larger ``duration`` continues a finished run. The
checkpoint is the simulator's own (``.npz``, checksummed, loaded without pickle). ``chunk_report``
is what the long-run script logs per chunk: time, energy, order, T1s, invariants and their drift.

This is one run watched for drift; the paper's ensembles of such runs, with every observable of
its Fig. 2, are ``vertex-env reproduce --paper --only dynamics`` (``vertex_env.reproduce``).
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
    from .observables import global_orders, mean_shape_index, nematic_order, undone_fraction

    geom = sim.geometry()
    box_area = float(sim.box[0] * sim.box[1])
    sim.check()  # raises on any broken invariant
    energy = sim.energy()
    events = sim.t1_events
    order_kappa, order_director = global_orders(sim)
    return {
        "t": sim.t,
        "steps": sim.steps,
        "area_error": float(abs(geom.area.sum() - box_area) / box_area),
        "min_area": float(geom.area.min()),
        "max_sides": int(geom.sides.max()),
        "e_vm": float(energy.passive),
        "e_total": float(energy.total),
        "S": float(nematic_order(sim)),
        "order_kappa": order_kappa,
        "order_director": order_director,
        "q": float(mean_shape_index(sim)),
        "t1": int(len(events)),
        "t1_undone_fraction": undone_fraction(events, 0.1),
        "max_abs_tension": float(np.abs(sim.tensions).max()),
    }
