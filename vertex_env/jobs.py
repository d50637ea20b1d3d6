"""The runner of the measurement scripts (``scripts/``): independent runs, each one JSON line.

A script lists the runs still missing (its ``done`` set read from the JSON lines already
written) and hands them here; each result row is appended to its file as soon as it ends, so a
killed job loses only the runs under way and the same command resumes it.
"""
from __future__ import annotations

import json
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path


def done_keys(path, key) -> set:
    """``key(row)`` of every row already in the JSON-lines file ``path`` (empty if none)."""
    path = Path(path)
    if not path.exists():
        return set()
    return {key(json.loads(line)) for line in path.read_text().splitlines() if line.strip()}


def run_rows(run, todo, path_of, summary=(), workers=1) -> int:
    """``run(*args)`` for every ``args`` of ``todo``: in this process for one worker (no
    pickling, so a script loaded as a module works), else on a pool of ``workers`` processes.
    Each row is appended as one JSON line to ``path_of(row)`` when it ends, and its ``summary``
    keys are printed. Returns the number of runs."""
    todo = list(todo)
    pool = ProcessPoolExecutor(workers) if workers > 1 else None
    if pool is not None:
        rows = (f.result() for f in as_completed([pool.submit(run, *a) for a in todo]))
    else:
        rows = (run(*a) for a in todo)
    try:
        for row in rows:
            path = Path(path_of(row))
            path.parent.mkdir(parents=True, exist_ok=True)
            with path.open("a") as fh:
                fh.write(json.dumps(row, separators=(",", ":")) + "\n")
            print(json.dumps({k: row[k] for k in summary}), flush=True)
    finally:
        if pool is not None:
            pool.shutdown(cancel_futures=True)
    return len(todo)
