"""The cell table: every cell's half-edges in counter-clockwise order, as one CSR array pair.

The one walk of ``he_next`` around the cells for Python-side readers (``Simulation.cells``, the
observables' topology tables, the tissue plot). The compiled step loop keeps its own
fixed-width copy (``geometry.Geometry.cell_edges``) up to date after each T1; this table is
built from the half-edge arrays as they are, so it is right for any tissue, even one edited by
hand.
"""
import numpy as np

from vertex_env._jit import kernel


@kernel
def cell_half_edges(he_next, cell_he):
    """``(offsets, half_edges)``: the half-edges of cell c, CCW from ``cell_he[c]``, are
    ``half_edges[offsets[c]:offsets[c + 1]]``."""
    nc = cell_he.shape[0]
    offsets = np.zeros(nc + 1, np.int64)
    out = np.zeros(he_next.shape[0], np.int64)
    k = 0
    for c in range(nc):
        h0 = cell_he[c]
        h = h0
        while True:
            out[k] = h
            k += 1
            h = he_next[h]
            if h == h0:
                break
        offsets[c + 1] = k
    return offsets, out[:k].copy()


def cell_table(tissue):
    """``cell_half_edges`` of a ``Tissue``."""
    return cell_half_edges(tissue.he_next, tissue.cell_he)
