"""Radial profiles around +1 defects (the paper's Figs. 4 and 5b), pooled over snapshots.

For every +1 defect d of every snapshot added, cells are binned by the distance r (minimum
image) of their centre from the defect, in bins [r, r + dr) with dr = 0.2:

* mean area, mean shape index q and mean elongation kappa per bin, pooled over all
  (defect, cell) pairs in the bin;
* f_n(r) = (1 / n_d) sum_d N_n^(d)(r) / (pi ((r + dr)^2 - r^2)), N_n^(d)(r) the number of
  n-sided cells in the bin around defect d and n_d the number of defects pooled (the paper's
  normalisation: its integral over the plane is the number of n-sided cells of one run);
* C_phi,gamma(r): the Pearson correlation between the junction tension gamma and the angle phi
  in [0, pi/2] between the junction and the vector from the defect to the junction midpoint,
  over all (defect, junction) pairs with the midpoint in the bin. NaN where a bin holds fewer
  than two pairs or either variable is constant.

Sums are accumulated, so snapshots from many runs (the paper pools 20) can be added one by one
and accumulators from separate processes can be merged.
"""
from collections import namedtuple

import numpy as np

from vertex_env._jit import kernel

from ..periodic import min_image_1d
from .defects import defects as find_defects
from .topology import tables_for

N_SIDES_MAX = 16  # side counts tallied 0..N_SIDES_MAX (more sides fall in the last)

Profiles = namedtuple("Profiles", ["r", "r_edges", "area", "q", "kappa", "f", "C_phi_gamma",
                                   "cell_counts", "junction_counts", "n_defects", "n_snapshots"])
Profiles.__doc__ = """Result of ``DefectProfiles.result``: ``r`` bin centres, ``r_edges``, per-bin
``area``, ``q``, ``kappa`` (NaN for empty bins), ``f`` = {n: f_n(r)} for every tallied n,
``C_phi_gamma``, the pair counts per bin, the number of defects and snapshots pooled."""


@kernel
def _accumulate_cells(dx_def, dy_def, box, centre, area, perim, kappa, sides, dr, nbin,
                      cell_acc, side_acc):
    lx = box[0]
    ly = box[1]
    for d in range(dx_def.shape[0]):
        for c in range(centre.shape[0]):
            dx = centre[c, 0] - dx_def[d]
            dy = centre[c, 1] - dy_def[d]
            dx = min_image_1d(dx, lx)
            dy = min_image_1d(dy, ly)
            b = int(np.sqrt(dx * dx + dy * dy) / dr)
            if b >= nbin:
                continue
            cell_acc[b, 0] += 1.0
            cell_acc[b, 1] += area[c]
            cell_acc[b, 2] += perim[c] / np.sqrt(area[c])
            cell_acc[b, 3] += kappa[c]
            n = sides[c]
            if n > side_acc.shape[1] - 1:
                n = side_acc.shape[1] - 1
            side_acc[b, n] += 1.0


@kernel
def _accumulate_junctions(x_def, y_def, box, pos, he_origin, junction_alive, edge, tension, dr,
                          nbin, junc_acc):
    lx = box[0]
    ly = box[1]
    for j in range(junction_alive.shape[0]):
        if junction_alive[j] == 0:
            continue
        a = he_origin[2 * j]
        ex = edge[j, 0]
        ey = edge[j, 1]
        el = np.sqrt(ex * ex + ey * ey)
        if el == 0.0:
            continue
        mx = pos[a, 0] + 0.5 * ex
        my = pos[a, 1] + 0.5 * ey
        g = tension[j]
        for d in range(x_def.shape[0]):
            dx = mx - x_def[d]
            dy = my - y_def[d]
            dx = min_image_1d(dx, lx)
            dy = min_image_1d(dy, ly)
            r = np.sqrt(dx * dx + dy * dy)
            b = int(r / dr)
            if b >= nbin or r == 0.0:
                continue
            cosang = abs(dx * ex + dy * ey) / (r * el)
            if cosang > 1.0:
                cosang = 1.0
            phi = np.arccos(cosang)
            junc_acc[b, 0] += 1.0
            junc_acc[b, 1] += phi
            junc_acc[b, 2] += g
            junc_acc[b, 3] += phi * phi
            junc_acc[b, 4] += g * g
            junc_acc[b, 5] += phi * g


class DefectProfiles:
    """Accumulates the profiles around +1 defects over any number of snapshots.

    ``dr``: bin width (0.2 as in the paper). ``r_max``: profile range; by default half the
    shortest box side of the first snapshot (beyond it the minimum image is ambiguous).
    ``kinds``: which +1 defects to pool, ("vortex", "aster") = the paper's choice (it cannot tell
    them apart).
    """

    def __init__(self, dr: float = 0.2, r_max: float | None = None,
                 kinds=("vortex", "aster")):
        if not dr > 0:
            raise ValueError(f"dr must be > 0, got {dr}")
        self.dr = float(dr)
        self.r_max = None if r_max is None else float(r_max)
        self.kinds = tuple(kinds)
        self.n_defects = 0
        self.n_snapshots = 0
        self._cells = self._sides = self._junctions = None
        if self.r_max is not None:
            self._allocate()

    def _allocate(self):
        self.nbin = int(np.ceil(self.r_max / self.dr - 1e-9))
        self._cells = np.zeros((self.nbin, 4))
        self._sides = np.zeros((self.nbin, N_SIDES_MAX + 1))
        self._junctions = np.zeros((self.nbin, 6))

    def add(self, sim, found=None) -> int:
        """Pool one snapshot; ``found`` = its ``defects(sim)`` if already computed.

        Returns the number of +1 defects pooled from it.
        """
        if self.r_max is None:
            self.r_max = 0.5 * float(min(sim.box))
            self._allocate()
        if found is None:
            found = find_defects(sim)
        plus = [d for d in found if d.charge == 1.0 and d.kind in self.kinds]
        self.n_snapshots += 1
        if not plus:
            return 0
        x = np.array([d.x for d in plus])
        y = np.array([d.y for d in plus])
        t = sim.tissue
        g = sim.geometry()
        sides = tables_for(t).sides
        _accumulate_cells(x, y, t.box, g.centre, g.area, g.perimeter, g.elongation, sides,
                          self.dr, self.nbin, self._cells, self._sides)
        _accumulate_junctions(x, y, t.box, t.pos, t.he_origin, t.junction_alive, g.edge,
                              t.tension, self.dr, self.nbin, self._junctions)
        self.n_defects += len(plus)
        return len(plus)

    def sums(self) -> dict:
        """The accumulated sums as plain arrays (``from_sums`` rebuilds the accumulator): per bin
        ``cells`` (count, area, q, kappa), ``sides`` (n-sided cell counts, n = 0..16),
        ``junctions`` (count, phi, gamma, phi^2, gamma^2, phi*gamma); ``n_defects``,
        ``n_snapshots``. Stored, they let runs of many processes be pooled exactly."""
        if self._cells is None:
            raise ValueError("no snapshot added yet")
        return dict(cells=self._cells.copy(), sides=self._sides.copy(),
                    junctions=self._junctions.copy(), n_defects=int(self.n_defects),
                    n_snapshots=int(self.n_snapshots))

    @classmethod
    def from_sums(cls, sums: dict, dr: float, r_max: float,
                  kinds=("vortex", "aster")) -> "DefectProfiles":
        """An accumulator holding ``sums`` (as ``sums()`` returns them)."""
        acc = cls(dr=dr, r_max=r_max, kinds=kinds)
        for key, attr in (("cells", "_cells"), ("sides", "_sides"), ("junctions", "_junctions")):
            value = np.array(sums[key], float)
            if value.shape != getattr(acc, attr).shape:
                raise ValueError(f"sums[{key!r}] has shape {value.shape}, the bins of dr = "
                                 f"{dr:g}, r_max = {r_max:g} need {getattr(acc, attr).shape}")
            setattr(acc, attr, value)
        acc.n_defects = int(sums["n_defects"])
        acc.n_snapshots = int(sums["n_snapshots"])
        return acc

    def merge(self, other: "DefectProfiles") -> "DefectProfiles":
        """Add another accumulator's sums (same dr and r_max) into this one."""
        if other._cells is None:
            return self
        if self._cells is None:
            self.r_max = other.r_max
            self._allocate()
        if (other.dr, other.nbin) != (self.dr, self.nbin):
            raise ValueError("cannot merge profiles with different bins")
        self._cells += other._cells
        self._sides += other._sides
        self._junctions += other._junctions
        self.n_defects += other.n_defects
        self.n_snapshots += other.n_snapshots
        return self

    def result(self) -> Profiles:
        if self._cells is None:
            raise ValueError("no snapshot added yet")
        edges = self.dr * np.arange(self.nbin + 1)
        n = self._cells[:, 0]
        with np.errstate(invalid="ignore", divide="ignore"):
            area, q, kappa = (self._cells[:, k] / n for k in (1, 2, 3))
            annulus = np.pi * (edges[1:] ** 2 - edges[:-1] ** 2)
            nd = max(self.n_defects, 1)
            f = {k: self._sides[:, k] / annulus / nd for k in range(N_SIDES_MAX + 1)}
        jn = self._junctions[:, 0]
        corr = correlation_from_moments(self._junctions)
        return Profiles(0.5 * (edges[1:] + edges[:-1]), edges, area, q, kappa, f,
                        corr, n.astype(np.int64),
                        jn.astype(np.int64), self.n_defects, self.n_snapshots)


def correlation_from_moments(m):
    """Pearson correlation per bin from sums of (1, x, y, x^2, y^2, xy); NaN where undefined."""
    n, sx, sy, sxx, syy, sxy = np.asarray(m, float).T
    with np.errstate(invalid="ignore", divide="ignore"):
        cov = sxy / n - (sx / n) * (sy / n)
        vx = sxx / n - (sx / n) ** 2
        vy = syy / n - (sy / n) ** 2
        den = np.sqrt(vx * vy)
        tiny = 1e-12 * (np.abs(sx / n) + 1) * (np.abs(sy / n) + 1)
        c = np.where((n >= 2) & (den > tiny), cov / den, np.nan)
    return np.clip(c, -1.0, 1.0)


def defect_profiles(sims, dr: float = 0.2, r_max: float | None = None,
                    kinds=("vortex", "aster")) -> Profiles:
    """Profiles around the +1 defects of one ``Simulation`` or an iterable of them (snapshots)."""
    acc = DefectProfiles(dr=dr, r_max=r_max, kinds=kinds)
    if hasattr(sims, "tissue"):
        sims = [sims]
    for sim in sims:
        acc.add(sim)
    return acc.result()
