"""Observables of a ``Simulation``: nematic order, shape, T1 counts, MSD, defects and the
radial profiles around +1 defects (definitions in docs/model.md, "Observables").

Every function takes a ``Simulation`` and runs compiled kernels on its raw arrays; topology
tables are cached per connectivity, so each can be called every control step of an episode.
Results depend on the state alone, never on earlier calls (``tests/observables`` checks it).
"""
from .defects import (
                      DEFECT_DTYPE,
                      Defect,
                      defect_table,
                      defects,
                      fine_charges,
                      ring_charges,
                      total_charge,
)
from .fields import director_angles
from .flicker import undone_fraction, undone_mask
from .msd import MSDRecorder
from .order import global_orders, nematic_order
from .profiles import DefectProfiles, Profiles, defect_profiles
from .shape import (
                      elongation,
                      mean_shape_index,
                      shape_index,
                      side_fractions,
                      sides,
                      t1_count,
                      t1_rate,
)
from .topology import clear_cache, tables_for

__all__ = [
    "nematic_order", "global_orders", "director_angles", "shape_index", "mean_shape_index",
    "elongation",
    "sides", "side_fractions", "t1_count", "t1_rate", "defects", "Defect", "defect_table",
    "DEFECT_DTYPE",
    "fine_charges", "ring_charges", "total_charge", "defect_profiles", "DefectProfiles",
    "Profiles", "MSDRecorder", "tables_for", "clear_cache", "undone_fraction", "undone_mask",
]
