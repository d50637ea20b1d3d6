"""Nematic order S = <cos 2 beta> over adjacent cell pairs (one pair per live junction).

With unit nematics n_c = (cos 2psi_c, sin 2psi_c), cos 2 beta_{c,c'} = n_c . n_c', so S needs no
trigonometry. Pairs with a director-less cell are left out (docs/model.md); S is NaN if none is
left.
"""
import numpy as np

from vertex_env._jit import inline_kernel, kernel

from .fields import director_angles


@inline_kernel
def junction_pair(he_cell, nematic, j):
    """(defined, cos 2 beta, cell a, cell b) of the two cells of junction ``j``; undefined when
    either has no director (a zero nematic)."""
    a = he_cell[2 * j]
    b = he_cell[2 * j + 1]
    ax = nematic[a, 0]
    ay = nematic[a, 1]
    bx = nematic[b, 0]
    by = nematic[b, 1]
    if (ax == 0.0 and ay == 0.0) or (bx == 0.0 and by == 0.0):
        return False, 0.0, a, b
    return True, ax * bx + ay * by, a, b


@kernel
def _pair_order(he_cell, junction_alive, nematic):
    total = 0.0
    n = 0
    for j in range(junction_alive.shape[0]):
        if junction_alive[j] == 0:
            continue
        defined, p, a, b = junction_pair(he_cell, nematic, j)
        if defined:
            total += p
            n += 1
    return total, n


def _nematic(sim, directors):
    if directors is None:
        return sim.geometry().director
    psi = director_angles(sim, directors)
    out = np.column_stack([np.cos(2 * psi), np.sin(2 * psi)])
    out[np.isnan(psi)] = 0.0
    return out


def nematic_order(sim, directors=None) -> float:
    """S = <cos 2 beta> over neighbouring cells; ``directors`` overrides the cells' own field."""
    t = sim.tissue
    total, n = _pair_order(t.he_cell, t.junction_alive, _nematic(sim, directors))
    return total / n if n else float("nan")


def global_orders(sim, geom=None) -> tuple:
    """The global orders of the cell directors: (S_kappa = |<kappa e^{2i psi}>| over all cells,
    |<e^{2i psi}>| over the cells with a director; NaN if none has one). ``geom``: the
    geometry of the current state when the caller has it (the envs' measurement pass)."""
    g = sim.geometry() if geom is None else geom
    nem = np.asarray(g.director, float)  # (cos 2psi, sin 2psi), (0, 0) without a director
    kappa = np.asarray(g.elongation, float)
    weighted = np.mean(kappa[:, None] * nem, axis=0)
    has = (nem[:, 0] != 0.0) | (nem[:, 1] != 0.0)
    plain = np.mean(nem[has], axis=0) if has.any() else np.array([np.nan, np.nan])
    return float(np.hypot(*weighted)), float(np.hypot(*plain))
