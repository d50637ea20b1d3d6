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
End states live in ``<file>.states/``; the client reads the one a run continues from and sends
it with the task, so extending a run needs no shared file system. Both are ``.npz`` files that
load without pickle and are refused when their checksum or version does not match (``state``).

On a cluster that others can reach, connect with TLS and client certificates: pass a
``distributed.Security`` (``security=``, or ``--tls-ca-file``, ``--tls-cert``, ``--tls-key`` on
the command line; README, "Reproducing the paper"). Dask ships tasks and results pickled, so
whoever can connect to the scheduler can run code on its workers: the certificates are the
authentication.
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
from .store import plan, recover, states_dir_for, write_run


def warm_up() -> None:
    """Compile (or load from numba's cache) every kernel a run uses, in this process.

    Done once before a local cluster starts, so its workers load the cache instead of all
    compiling the same kernels at once.
    """
    from ..observables import MSDRecorder
    from ..scene import Scene
    from ..simulation import Simulation
    from .record import measure, profile, snapshot

    sim = Simulation(Scene(nx=8, ny=8, p0=3.6, zeta=-0.3, seed=0))
    msd = MSDRecorder(sim)
    sim.step(200)
    measure(sim, sim.steps, msd.record(sim), 0.1)
    snapshot(sim)
    profile(sim, 0.2)


@contextlib.contextmanager
def ensemble_client(scheduler: str | None = None, n_workers: int | None = None,
                    quiet: bool = True, security=None):
    """A ``distributed.Client`` on ``scheduler`` or on a fresh local cluster (closed on exit).

    ``security``: a ``distributed.Security`` for a ``tls://`` scheduler (None: dask's
    configuration, which may hold the certificates too).
    """
    from distributed import Client, LocalCluster

    if scheduler:
        client = Client(scheduler, security=security) if security is not None \
            else Client(scheduler)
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


def slots(client) -> int:
    """Threads of the cluster's workers now (the runs it can step at once)."""
    return int(sum(w.get("nthreads", 1) for w in client.scheduler_info()["workers"].values()))


def checkpoint_dir_for(path) -> Path:
    path = Path(path)
    return path.with_name(path.name + ".checkpoints")


def run_ensemble(run_set: RunSet, path, client, *, resume: bool = True, progress: bool = True,
                 checkpoint_dir=None, checkpoint_every: float = 600.0, names=None,
                 states_dir=None) -> dict:
    """Run, or continue to their end time, the runs of ``run_set`` (or those in ``names``) that
    the file at ``path`` lacks.

    ``resume=False`` starts the file afresh (the old file, checkpoints and end states are
    removed). Returns {"ran": [...], "extended": [...], "skipped": [...], "redone": {name:
    why}, "failed": [...], "errors": {name: message}}: "extended" are stored runs continued to
    a later end time (also in "ran"); "redone" runs started again from t = 0 although a
    shorter one was stored (its end state was missing); "failed" stopped on a numerical
    instability (stored, with status "failed"); "errors" are runs whose task raised (not
    stored; a later --resume tries them again), such as a refused checkpoint.
    """
    from distributed import as_completed

    path = Path(path)
    # absolute: the workers' working folder need not be ours
    ckpt_dir = (Path(checkpoint_dir) if checkpoint_dir else checkpoint_dir_for(path)).resolve()
    states = Path(states_dir) if states_dir else states_dir_for(path)
    specs = [s for s in run_set.runs if names is None or s.name in names]
    if not resume:
        if path.exists():
            path.unlink()
        for folder in (ckpt_dir, states):
            if folder.exists():
                shutil.rmtree(folder)
    recover(path)
    todo_plan = plan(path, specs, states)
    summary = dict(ran=[], extended=[], skipped=sorted(n for n, (what, _) in todo_plan.items()
                                                        if what == "done"),
                   redone={n: why for n, (what, why) in todo_plan.items()
                           if what == "new" and why != "not stored"},
                   failed=[], errors={})
    todo = [s for s in specs if todo_plan[s.name][0] != "done"]
    if not todo:
        return summary
    from_step = {}
    for s in todo:
        if todo_plan[s.name][0] == "extend":
            from_step[s.name] = int(todo_plan[s.name][1].stem.rpartition("@")[2])
    todo.sort(key=lambda s: -(s.cost - s.cells * from_step.get(s.name, 0)))
    futures = {}
    token = uuid.uuid4().hex[:8]  # a fresh key per submission: a re-run never meets old keys

    def submit(rank):
        spec = todo[rank]
        what, detail = todo_plan[spec.name]
        start = Path(detail).read_bytes() if what == "extend" else None
        fut = client.submit(run_one, spec.to_dict(), str(ckpt_dir), checkpoint_every, None,
                            start, key=f"{run_set.name}:{spec.name}:{token}", pure=False,
                            priority=len(todo) - rank)
        futures[fut] = spec
        return fut

    # As many runs in flight as the cluster has threads now, topped up as runs end (a cluster
    # that grows gets more): handed every run at once, the scheduler gave all 17 runs left of
    # a part to one of two workers (each key its own task group, so no queuing on the
    # scheduler) and never moved them, which halved the throughput.
    first = min(max(1, slots(client)), len(todo))
    for rank in range(first):
        submit(rank)
    next_rank = first
    bar = None
    if progress:
        from tqdm.auto import tqdm

        # cell-steps, an integer: n never passes total
        cost = {s.name: s.cells * (s.n_steps - from_step.get(s.name, 0)) for s in todo}
        bar = tqdm(total=sum(cost.values()), unit="cell-steps", unit_scale=True,
                   file=sys.stderr,
                   desc=f"{run_set.name} ({len(todo)} runs, {len(summary['skipped'])} already "
                        "done)",
                   bar_format="{desc}: {percentage:3.0f}%|{bar}| {n_fmt}/{total_fmt} "
                              "cell-steps [{elapsed}<{remaining}{postfix}]")
    try:
        done = as_completed(list(futures))
        for n, fut in enumerate(done, 1):
            spec = futures[fut]
            free = max(1, slots(client)) - (next_rank - n)  # threads with no run now
            while free > 0 and next_rank < len(todo):
                done.add(submit(next_rank))
                next_rank += 1
                free -= 1
            try:
                result = fut.result()
                write_run(path, run_set, result, states)
            except Exception as exc:  # a bug, a refused checkpoint or a lost worker: go on
                summary["errors"][spec.name] = f"{type(exc).__name__}: {exc}"
            else:
                ck = checkpoint_path(ckpt_dir, spec)
                if ck.exists():
                    ck.unlink()
                summary["ran"].append(spec.name)
                if result["start_step"] > 0:
                    summary["extended"].append(spec.name)
                if result["status"] == "failed":
                    summary["failed"].append(spec.name)
            if bar is not None:
                bar.update(int(cost[spec.name]))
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
