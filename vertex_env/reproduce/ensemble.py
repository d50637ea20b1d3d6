"""Ensembles of seeded runs on a Dask cluster (dask.distributed), written run by run to HDF5.

``ensemble_client(scheduler=None, n_workers=None)`` gives a ``distributed.Client``: on the
cluster at ``scheduler`` (an address such as ``tcp://host:8786``) when given, else on a new
``LocalCluster`` of worker processes (one per core, one thread each). ``run_ensemble`` submits
every run of a ``RunSet`` not yet complete in the file, longest first, and writes each result
as it arrives (the client is the only writer), with a progress bar.

Checkpoints live in ``<file>.checkpoints/`` (or ``checkpoint_dir``): a worker that runs a run
longer than ``checkpoint_every`` seconds saves it there, and a later attempt at the same run
continues from the checkpoint. On a multi-machine cluster give a ``checkpoint_dir`` that every
worker can reach (a shared file system), or resumed runs start from t = 0 (with the same result).
"""
from __future__ import annotations

import contextlib
import logging
import os
import shutil
import sys
import uuid
from pathlib import Path

from .record import checkpoint_path, run_one
from .spec import RunSet
from .store import completed, write_run


def warm_up() -> None:
    """Compile (or load from numba's cache) every kernel a run uses, in this process.

    Done once before a local cluster starts, so its workers load the cache instead of all
    compiling the same kernels at once.
    """
    from ..scene import Scene
    from .record import profile, snapshot, measure, _CentreTracker
    from ..simulation import Simulation

    sim = Simulation(Scene(nx=8, ny=8, p0=3.6, zeta=-0.3, seed=0))
    sim.step(200)
    tracker = _CentreTracker(sim.geometry().centre, sim.box)
    measure(sim, sim.steps, tracker)
    snapshot(sim)
    profile(sim, 0.2)


@contextlib.contextmanager
def ensemble_client(scheduler: str | None = None, n_workers: int | None = None,
                    quiet: bool = True):
    """A ``distributed.Client`` on ``scheduler`` or on a fresh local cluster (closed on exit)."""
    from distributed import Client, LocalCluster

    if scheduler:
        client = Client(scheduler)
        try:
            yield client
        finally:
            client.close()
        return
    n = n_workers or os.cpu_count() or 1
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                           dashboard_address=None,
                           silence_logs=logging.ERROR if quiet else logging.WARNING)
    client = Client(cluster)
    try:
        yield client
    finally:
        client.close()
        cluster.close()


def checkpoint_dir_for(path) -> Path:
    path = Path(path)
    return path.with_name(path.name + ".checkpoints")


def run_ensemble(run_set: RunSet, path, client, *, resume: bool = True, progress: bool = True,
                 checkpoint_dir=None, checkpoint_every: float = 600.0, names=None) -> dict:
    """Run every run of ``run_set`` (or those in ``names``) that the file at ``path`` lacks.

    ``resume=False`` starts the file afresh (the old file and checkpoints are removed).
    Returns {"ran": [...], "skipped": [...], "failed": [...], "errors": {name: message}}:
    "failed" are runs that stopped on a numerical instability (stored, with status "failed");
    "errors" are runs whose task raised (not stored; a later --resume tries them again).
    """
    from distributed import as_completed

    path = Path(path)
    # absolute: the workers' working folder need not be ours
    ckpt_dir = (Path(checkpoint_dir) if checkpoint_dir else checkpoint_dir_for(path)).resolve()
    specs = [s for s in run_set.runs if names is None or s.name in names]
    if not resume:
        if path.exists():
            path.unlink()
        if ckpt_dir.exists():
            shutil.rmtree(ckpt_dir)
    done = completed(path, specs)
    todo = [s for s in specs if s.name not in done]
    summary = dict(ran=[], skipped=sorted(done), failed=[], errors={})
    if not todo:
        return summary
    todo.sort(key=lambda s: -s.cost)
    futures = {}
    token = uuid.uuid4().hex[:8]  # a fresh key per submission: a re-run never meets old keys
    for rank, spec in enumerate(todo):
        fut = client.submit(run_one, spec.to_dict(), str(ckpt_dir), checkpoint_every,
                            key=f"{run_set.name}:{spec.name}:{token}", pure=False,
                            priority=len(todo) - rank)
        futures[fut] = spec
    bar = None
    if progress:
        from tqdm.auto import tqdm

        total = sum(s.cost for s in todo)  # cell-steps, an integer: n never passes total
        bar = tqdm(total=total, unit="cell-steps", unit_scale=True, file=sys.stderr,
                   desc=f"{run_set.name} ({len(todo)} runs, {len(done)} already done)",
                   bar_format="{desc}: {percentage:3.0f}%|{bar}| {n_fmt}/{total_fmt} "
                              "cell-steps [{elapsed}<{remaining}{postfix}]")
    try:
        for n, fut in enumerate(as_completed(list(futures)), 1):
            spec = futures[fut]
            try:
                result = fut.result()
            except Exception as exc:  # a bug or a lost worker: keep going, report at the end
                summary["errors"][spec.name] = f"{type(exc).__name__}: {exc}"
            else:
                write_run(path, run_set, result)
                ck = checkpoint_path(ckpt_dir, spec)
                if ck.exists():
                    ck.unlink()
                summary["ran"].append(spec.name)
                if result["status"] == "failed":
                    summary["failed"].append(spec.name)
            if bar is not None:
                bar.update(int(spec.cost))
                bar.set_postfix_str(f"{n}/{len(todo)} runs", refresh=True)
    finally:
        if bar is not None:
            bar.close()
        pending = [fut for fut in futures if not fut.done()]
        if pending:  # on an interrupt, stop what is still queued
            client.cancel(pending)
    with contextlib.suppress(OSError):
        ckpt_dir.rmdir()  # only if empty
    return summary
