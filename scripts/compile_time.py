"""CPU seconds numba spends compiling the core on a fresh cache.

Each measurement runs in a fresh Python process with ``NUMBA_CACHE_DIR`` pointing at an empty
folder, builds the paper scene (16x16) and takes one step: that compiles the whole step loop
(every integrator's code is in it). CPU time (user + system of the child) is what compiling
costs and is much less sensitive than wall time to other work on the machine. Prints the
median over ``--repeats``; ``--profile`` lists where the time goes and any kernel compiled more
than once (docs/architecture.md, "Compile time and specialisations").

    PYTHONPATH=<tree> python scripts/compile_time.py --repeats 3 [--profile]
"""
import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time

CHILD = """
from vertex_env import Scene, Simulation
sim = Simulation(Scene(nx=16, ny=16, integrator={integrator!r}, seed=1))
sim.step(1)
"""

# with --profile: numba's compile events, self time per kernel and every kernel compiled twice
PROFILE = """
import collections, time
from numba.core import event
stack, rows, sigs = [], [], collections.defaultdict(list)


class Listener(event.Listener):
    def on_start(self, e):
        f = e.data["dispatcher"].py_func
        name = f.__module__ + "." + f.__qualname__
        sigs[name].append(tuple(str(a) for a in e.data["args"]))
        stack.append([name, time.process_time(), 0.0])

    def on_end(self, e):
        name, t0, inner = stack.pop()
        took = time.process_time() - t0
        rows.append((name, took - inner))
        if stack:
            stack[-1][2] += took


event.register("numba:compile", Listener())
""" + CHILD + """
own = collections.Counter()
for name, t in rows:
    own[name] += t
print(f"{{len(rows)}} compilations")
for name, t in own.most_common(10):
    print(f"  {{t:6.2f}} s  {{name}}")
for name, s in sigs.items():
    if len(s) > 1:
        differ = [i for i in range(len(s[0])) if len({{x[i] for x in s}}) > 1]
        print(f"  {{len(s)}} specialisations of {{name}}: arguments {{differ}} are",
              [[x[i] for i in differ] for x in s])
"""


def one(integrator: str, profile: bool = False) -> float:
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        subprocess.run([sys.executable, "-c", (PROFILE if profile else CHILD).format(integrator=integrator)], env=env,
                       check=True)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--integrator", default="euler")
    p.add_argument("--profile", action="store_true",
                   help="also list the kernels that cost most and any kernel compiled twice")
    a = p.parse_args(argv)
    t0 = time.time()
    cpu = [one(a.integrator, a.profile and k == 0) for k in range(a.repeats)]
    print(f"{a.integrator}: compile CPU s median {statistics.median(cpu):.1f} "
          f"(each {', '.join(f'{c:.1f}' for c in cpu)}; wall {time.time() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
