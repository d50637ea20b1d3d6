"""A run killed mid-way (SIGKILL, in a subprocess) resumes to the same final state, bit for bit."""
import os
import signal
import subprocess
import sys
import textwrap

import numpy as np

import vertex_env as ve
from vertex_env.longrun import run_resumable

SCENE = dict(nx=6, ny=6, p0=3.6, zeta=-0.3, seed=3)
CHILD = textwrap.dedent("""
    import sys, vertex_env as ve
    from vertex_env.longrun import run_resumable
    scene = ve.Scene(**{scene!r})
    def report(sim):
        print("chunk", sim.steps, flush=True)
    run_resumable(scene, 10_000.0, sys.argv[1], every=0.5, on_chunk=report)
""")


def test_killed_run_resumes_bit_identically(tmp_path):
    checkpoint = tmp_path / "run.npz"
    child = subprocess.Popen([sys.executable, "-c", CHILD.format(scene=SCENE), str(checkpoint)],
                             stdout=subprocess.PIPE, text=True)
    try:
        seen = 0
        for line in child.stdout:
            if line.startswith("chunk"):
                seen += 1
            if seen >= 3:
                break
        assert seen >= 3, "the child never reported a chunk"
        os.kill(child.pid, signal.SIGKILL)  # mid-chunk: no clean-up of any kind
    finally:
        child.wait(timeout=60)
        child.stdout.close()
    interrupted = ve.Simulation.load(checkpoint)
    assert interrupted.steps >= 150
    duration = interrupted.t + 3.0
    resumed = run_resumable(ve.Scene(**SCENE), duration, checkpoint, every=0.5)
    straight = ve.Simulation(ve.Scene(**SCENE)).run(round(duration, 10))
    assert resumed.steps == straight.steps
    assert np.array_equal(resumed.tissue.pos, straight.tissue.pos)
    assert np.array_equal(resumed.tensions, straight.tensions)
    assert np.array_equal(resumed.t1_events["time"], straight.t1_events["time"])
