"""Does a crossed cell heal, and how fast, under each crossing policy? Continue a stored run
state (an end state ``<part>.h5.states/<run>@<step>.npz`` or a checkpoint) under each policy,
looking for crossed cells every unit of time.

    python scripts/heal_policies.py STATE.npz [STATE.npz ...] [--looks 200]
        [--policies allow,collapse]

Printed per state and policy: at how many looks a cell was crossed, the first look without
one, the last look with one. This is how docs/model.md ("a grace for crossings") compared
"allow" and "collapse" on set A's states 21 time units after their first crossing.
"""
from __future__ import annotations

import argparse
import sys

import numpy as np


def looks_crossed(sim, policy: str, looks: int) -> list:
    """The crossed cells (an index array, empty for none) at ``looks`` looks, one a unit of
    time, continuing a copy of ``sim`` under ``policy`` (a crossing stop is stepped over)."""
    from vertex_env.parameters import CROSSING, STATUS_TEXT
    from vertex_env.simulation import NumericalInstabilityError

    run = sim.copy(sim.scene.replace(crossings=policy))
    out = []
    for _ in range(looks):
        target = run.steps + run.scene.steps_in(1.0)
        while run.steps < target:
            try:
                run.step(target - run.steps)
            except NumericalInstabilityError as exc:
                if exc.reason != STATUS_TEXT[CROSSING]:
                    raise
        out.append(run.crossing_cells())
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("states", nargs="+")
    ap.add_argument("--looks", type=int, default=200)
    ap.add_argument("--policies", default="allow,collapse")
    a = ap.parse_args(argv)
    from vertex_env.reproduce import state

    for path in a.states:
        sim = state.decode(path)["sim"]
        print(f"{path}: t = {sim.t:.0f}, crossed cells {sim.crossing_cells().tolist()}")
        for policy in a.policies.split(","):
            seen = np.array([len(c) for c in looks_crossed(sim, policy, a.looks)])
            bad = np.flatnonzero(seen)
            clear = np.flatnonzero(seen == 0)
            print(f"  {policy}: crossed at {len(bad)} of {len(seen)} looks; first without "
                  f"{clear[0] + 1 if len(clear) else None}, last with "
                  f"{bad[-1] + 1 if len(bad) else None}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
