"""Floorplan -> :class:`Scene`: walls extruded to the ceiling, floor and ceiling triangulated.

Steps: (1) wall segments from the free region (``floorplan.walls``); (2) each wall becomes a
vertical quad (two triangles) from z = 0 to ``height_m`` facing the free side; (3) the free region
is triangulated (constrained Delaunay, no extra vertices) into the floor at z = 0 (facing up) and
the ceiling at z = ``height_m`` (facing down); (4) vertices are shared, so each closed region is a
watertight shell; (5) materials are evaluated at the carrier frequency.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon

from ..errors import ConfigError
from ..floorplan.model import Floorplan
from ..floorplan.walls import WallConfig, Walls, free_region, walls_from_region
from ..validate import check_number
from .materials import material
from .model import CEILING, FLOOR, WALL, Scene


@dataclass(frozen=True)
class SceneConfig:
    """How a floorplan becomes a 3D scene.

    height_m          wall height = ceiling height [m] (default 3.0)
    frequency_hz      carrier frequency [Hz] at which materials are evaluated (default 28 GHz)
    wall_material, floor_material, ceiling_material   names in the ITU-R P.2040 table
    walls             how wall polylines are extracted (tolerance, speck removal)
    """

    height_m: float = 3.0
    frequency_hz: float = 28e9
    wall_material: str = "layered-drywall"
    floor_material: str = "concrete"
    ceiling_material: str = "ceiling-board"
    walls: WallConfig = WallConfig()

    def __post_init__(self) -> None:
        check_number("scene.height_m", self.height_m, 0.5, 20, "m")
        check_number("scene.frequency_hz", self.frequency_hz, 1e8, 3e11, "Hz")
        for name in ("wall_material", "floor_material", "ceiling_material"):
            material(getattr(self, name), self.frequency_hz)  # raises ConfigError if unknown
        if isinstance(self.walls, dict):
            object.__setattr__(self, "walls", WallConfig(**self.walls))

    def to_dict(self) -> dict:
        return asdict(self)


def _triangulate(region: MultiPolygon) -> np.ndarray:
    """(T, 3, 2) float64 triangles covering ``region``, counter-clockwise."""
    tris = []
    for poly in region.geoms:
        for tri in shapely.constrained_delaunay_triangles(poly).geoms:
            xy = np.asarray(tri.exterior.coords)[:3]
            tris.append(xy)
    tri = np.asarray(tris, dtype=np.float64)
    d1, d2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    cw = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0] < 0
    tri[cw] = tri[cw][:, ::-1]
    return tri


def scene_from_region(
    region: MultiPolygon | Polygon, config: SceneConfig = SceneConfig(), name: str = "scene"
) -> Scene:
    """Extrude oriented free-region polygons (exterior CCW, holes CW) into a :class:`Scene`."""
    if isinstance(region, Polygon):
        region = MultiPolygon([shapely.geometry.polygon.orient(region, 1.0)])
    walls: Walls = walls_from_region(region)
    h = float(config.height_m)
    a, b = walls.start, walls.end
    n_w = len(a)
    z0, zh = np.zeros((n_w, 1)), np.full((n_w, 1), h)
    a0, b0 = np.hstack([a, z0]), np.hstack([b, z0])
    ah, bh = np.hstack([a, zh]), np.hstack([b, zh])
    wall_tris = np.concatenate([np.stack([a0, bh, b0], 1), np.stack([a0, ah, bh], 1)])  # (2W,3,3)
    wall_ids = np.concatenate([np.arange(n_w), np.arange(n_w)])
    floor2d = _triangulate(region)
    n_t = len(floor2d)
    floor_tris = np.concatenate([floor2d, np.zeros((n_t, 3, 1))], axis=2)
    ceil_tris = np.concatenate([floor2d[:, ::-1], np.full((n_t, 3, 1), h)], axis=2)
    tris = np.concatenate([wall_tris, floor_tris, ceil_tris])
    kinds = np.concatenate(
        [np.full(2 * n_w, WALL), np.full(n_t, FLOOR), np.full(n_t, CEILING)]
    ).astype(np.int8)
    face_wall = np.concatenate([wall_ids, np.full(2 * n_t, -1)]).astype(np.int32)
    # Share vertices (exact coordinates come from the same polygon vertices).
    flat = np.round(tris.reshape(-1, 3), 9)
    vertices, inverse = np.unique(flat, axis=0, return_inverse=True)
    faces = inverse.reshape(-1, 3).astype(np.int64)
    names = (config.wall_material, config.floor_material, config.ceiling_material)
    materials = tuple(material(m, config.frequency_hz) for m in dict.fromkeys(names))
    index = {m.name: i for i, m in enumerate(materials)}
    mat_of_kind = np.array([index[n] for n in names], dtype=np.int16)
    return Scene(
        vertices=vertices.astype(np.float64),
        faces=faces,
        face_material=mat_of_kind[kinds],
        face_kind=kinds,
        face_wall=face_wall,
        wall_start=a.copy(),
        wall_end=b.copy(),
        wall_normal=walls.normal,
        wall_material=np.full(n_w, index[config.wall_material], dtype=np.int16),
        wall_next=walls.next,
        materials=materials,
        height_m=h,
        frequency_hz=float(config.frequency_hz),
        floor_material=index[config.floor_material],
        ceiling_material=index[config.ceiling_material],
        name=name,
        metadata={"config": config.to_dict()},
    )


def build_scene(floorplan: Floorplan, config: SceneConfig = SceneConfig()) -> Scene:
    """The 3D scene of ``floorplan`` (see the module docstring)."""
    region = free_region(floorplan, config.walls)
    scene = scene_from_region(region, config, name=floorplan.name)
    scene.metadata.update(
        {"floorplan_source": floorplan.source, "floorplan_sha256": floorplan.sha256}
    )
    return scene


def shoebox_scene(
    size_xy_m: tuple[float, float] = (6.0, 4.0),
    origin_xy_m: tuple[float, float] = (0.0, 0.0),
    config: SceneConfig = SceneConfig(),
) -> Scene:
    """An empty rectangular room ``size_xy_m`` with its corner at ``origin_xy_m`` (tests, demos)."""
    x0, y0 = origin_xy_m
    w, d = size_xy_m
    if not (w > 0 and d > 0):
        raise ConfigError(f"shoebox size must be positive, got {size_xy_m}")
    box = shapely.box(x0, y0, x0 + w, y0 + d)
    return scene_from_region(box, config, name="shoebox")
