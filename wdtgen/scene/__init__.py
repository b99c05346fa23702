"""scene: Floorplan -> :class:`Scene` (walls extruded, floor, ceiling, ITU-R P.2040 materials)."""

from .build import SceneConfig, build_scene, scene_from_region, shoebox_scene
from .export import export_scene, mitsuba_xml
from .materials import material, material_names
from .model import CEILING, FLOOR, WALL, Material, Scene

__all__ = [
    "CEILING",
    "FLOOR",
    "WALL",
    "Material",
    "Scene",
    "SceneConfig",
    "build_scene",
    "export_scene",
    "material",
    "material_names",
    "mitsuba_xml",
    "scene_from_region",
    "shoebox_scene",
]
