"""floorplan: 2D input -> :class:`Floorplan` (Habitat grids, meshes, procedural houses),
walls, RX and navigation grids."""

from .catalogue import (
    STUDY_MAPS,
    expand_map_range,
    list_maps,
    load_floorplan,
    read_floorplan_file,
    study_map_name,
)
from .grids import NavGrid, RxGrid, RxGridConfig, nav_grid, rx_grid
from .habitat import read_topdown, write_topdown
from .mesh import MeshSliceConfig, read_mesh
from .model import BORDER, FREE, OUTSIDE, Floorplan
from .procedural import CATALOGUE, procedural_floorplan
from .walls import WallConfig, Walls, extract_walls, free_region

__all__ = [
    "BORDER",
    "CATALOGUE",
    "FREE",
    "OUTSIDE",
    "STUDY_MAPS",
    "Floorplan",
    "MeshSliceConfig",
    "NavGrid",
    "RxGrid",
    "RxGridConfig",
    "WallConfig",
    "Walls",
    "expand_map_range",
    "extract_walls",
    "free_region",
    "list_maps",
    "load_floorplan",
    "nav_grid",
    "procedural_floorplan",
    "read_floorplan_file",
    "read_mesh",
    "read_topdown",
    "rx_grid",
    "study_map_name",
    "write_topdown",
]
