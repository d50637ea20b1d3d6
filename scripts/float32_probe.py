"""Would float32 pay? The junction pass (the most memory-bound pass) on float32 copies of
positions, edges and lengths against float64, at 64x64 and 128x128: time and length error.
The evidence behind "Precision (float32): not offered" in the README."""
import time

import numpy as np

from vertex_env import Scene, Simulation
from vertex_env import geometry as GM
from vertex_env import parameters as P


def tm(f, *a, n=50):
    f(*a); ts=[]
    for r in range(7):
        t0=time.perf_counter()
        for i in range(n): f(*a)
        ts.append((time.perf_counter()-t0)/n)
    return np.median(ts)*1e6
for n in (64, 128):
    s = Simulation(Scene(nx=n, ny=n, seed=1)); s.step(20)
    k = s.kernel_state
    T, G = k.tissue, k.geometry
    me = k.params[P.MAX_EDGE]
    pos32 = T.pos.astype(np.float32); box32 = T.box.astype(np.float32)
    e32 = G.edge.astype(np.float32); l32 = G.length.astype(np.float32)
    t64 = tm(GM.junction_block, T.junction_alive, T.he_origin, T.he_shift, T.box, T.pos, G.edge, G.length, me)
    t32 = tm(GM.junction_block, T.junction_alive, T.he_origin, T.he_shift, box32, pos32, e32, l32, np.float32(me))
    GM.junction_block(T.junction_alive, T.he_origin, T.he_shift, box32, pos32, e32, l32, np.float32(me))
    GM.junction_block(T.junction_alive, T.he_origin, T.he_shift, T.box, T.pos, G.edge, G.length, me)
    alive = T.junction_alive != 0
    rel = np.abs(l32[alive] - G.length[alive]) / G.length[alive]
    print(f"{n}x{n} junction pass float64 {t64:.0f} us, float32 {t32:.0f} us, ratio {t64/t32:.2f}; "
          f"length rel. error median {np.median(rel):.1e} max {rel.max():.1e}; "
          f"shortest edge {G.length[alive].min():.2e}")
