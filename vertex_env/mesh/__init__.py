"""Tissue topology: the half-edge arrays, builders and the invariant checker."""
from .build import InvalidTilingError, from_polygons, hexagonal_lattice
from .check import TopologyError, check_tissue
from .halfedge import Tissue, allocate, copy_tissue

__all__ = [
    "Tissue", "allocate", "copy_tissue", "InvalidTilingError", "from_polygons",
    "hexagonal_lattice", "TopologyError", "check_tissue",
]
