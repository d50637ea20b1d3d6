"""Mean squared displacement of cell centres, unwrapped across the periodic box.

The simulator wraps vertices into the box, so a cell centre jumps by a box length when its cell
crosses the boundary (or when the vertex its centre is measured from is wrapped). The recorder
keeps an unwrapped trajectory by adding, at each record, the minimum-image increment since the
previous record. This is exact as long as no centre moves by half a box side or more between two
records: record after every run chunk (a chunk of t = 1 moves cells by far less).
"""
import numpy as np

from vertex_env._jit import kernel

from ..periodic import min_image_1d


@kernel
def _advance(centre, previous, unwrapped, origin, box, subtract_drift):
    lx = box[0]
    ly = box[1]
    nc = centre.shape[0]
    for c in range(nc):
        dx = centre[c, 0] - previous[c, 0]
        dy = centre[c, 1] - previous[c, 1]
        unwrapped[c, 0] += min_image_1d(dx, lx)
        unwrapped[c, 1] += min_image_1d(dy, ly)
        previous[c, 0] = centre[c, 0]
        previous[c, 1] = centre[c, 1]
    mx = 0.0
    my = 0.0
    if subtract_drift:
        for c in range(nc):
            mx += unwrapped[c, 0] - origin[c, 0]
            my += unwrapped[c, 1] - origin[c, 1]
        mx /= nc
        my /= nc
    total = 0.0
    for c in range(nc):
        dx = unwrapped[c, 0] - origin[c, 0] - mx
        dy = unwrapped[c, 1] - origin[c, 1] - my
        total += dx * dx + dy * dy
    return total / nc


class MSDRecorder:
    """Follows a run: call ``record(sim)`` after each run chunk.

    ``times`` and ``msd`` hold one entry per record (the first record is the origin, MSD 0);
    ``unwrapped`` is the (nc, 2) unwrapped centre of every cell at the last record.
    ``subtract_drift`` removes the mean displacement of all cells (off by default: the paper's
    definition, and the forces sum to zero so the tissue does not drift).
    """

    def __init__(self, sim=None, subtract_drift: bool = False):
        self.subtract_drift = bool(subtract_drift)
        self._times = []
        self._msd = []
        self._origin = self._previous = self.unwrapped = None
        if sim is not None:
            self.record(sim)

    def record(self, sim) -> float:
        """Add one record at the current state of ``sim``; returns its MSD."""
        centre = sim.geometry().centre
        if self._origin is None:
            self._origin = centre.copy()
            self._previous = centre.copy()
            self.unwrapped = centre.copy()
            value = 0.0
        else:
            if centre.shape != self._origin.shape:
                raise ValueError("the simulation has a different number of cells than at the "
                                 "first record")
            value = float(_advance(centre, self._previous, self.unwrapped, self._origin,
                                   sim.tissue.box, self.subtract_drift))
        self._times.append(sim.t)
        self._msd.append(value)
        return value

    def state(self) -> dict:
        """Plain arrays from which ``from_state`` rebuilds this recorder exactly (checkpoints)."""
        if self._origin is None:
            raise ValueError("no record yet")
        return dict(origin=self._origin.copy(), previous=self._previous.copy(),
                    unwrapped=self.unwrapped.copy(), times=self.times, msd=self.msd,
                    subtract_drift=np.array(self.subtract_drift))

    @classmethod
    def from_state(cls, state: dict) -> "MSDRecorder":
        """The recorder that ``state()`` described; its next ``record`` continues bit for bit."""
        rec = cls(subtract_drift=bool(state["subtract_drift"]))
        rec._origin = np.array(state["origin"], float)
        rec._previous = np.array(state["previous"], float)
        rec.unwrapped = np.array(state["unwrapped"], float)
        if not rec._origin.shape == rec._previous.shape == rec.unwrapped.shape:
            raise ValueError("MSDRecorder state: origin, previous, unwrapped differ in shape")
        rec._times = [float(t) for t in state["times"]]
        rec._msd = [float(m) for m in state["msd"]]
        return rec

    @property
    def times(self) -> np.ndarray:
        return np.array(self._times)

    @property
    def msd(self) -> np.ndarray:
        return np.array(self._msd)

    @property
    def displacements(self) -> np.ndarray:
        """(nc, 2) unwrapped displacement of every cell since the first record."""
        return self.unwrapped - self._origin
