"""Wall extraction: the boundary of the free region as simplified, closed polylines.

Steps: (1) marching squares at level 0.5 on the free mask traces every boundary of the free
region (outer walls and furniture holes) as closed contours; (2) contours -> world coordinates ->
polygons, nested by symmetric difference; (3) specks removed (free islands and holes below an area);
(4) Douglas-Peucker simplification at a tolerance, topology preserved; (5) orientation fixed so
that free space lies to the left of every ring edge (exterior counter-clockwise, holes clockwise).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon
from shapely.geometry.polygon import orient

from ..errors import EmptyGridError
from ..validate import check_number
from .model import Floorplan


@dataclass(frozen=True)
class WallConfig:
    """How walls are extracted from a floorplan.

    simplify_tolerance_m  Douglas-Peucker tolerance [m] (default 0.05)
    min_region_area_m2    free islands smaller than this are dropped [m^2]
    min_hole_area_m2      obstacles (holes) smaller than this are dropped [m^2]
    """

    simplify_tolerance_m: float = 0.05
    min_region_area_m2: float = 0.5
    min_hole_area_m2: float = 0.02

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            check_number(f"scene.walls.{name}", value, 0)

    def to_dict(self) -> dict:
        return asdict(self)


#: Named wall presets (``wdtgen build --walls NAME``): ``simplified`` (default) follows the building
#: (Douglas-Peucker at 5 cm); ``raster`` is the pixel-exact outline of the top-down map (5 cm
#: staircase, 45 degree facets), the geometry commercial reference datasets trace. See
#: docs/physics.md for what each is for.
WALL_PRESETS = {
    "simplified": WallConfig(),
    "raster": WallConfig(simplify_tolerance_m=0.0),
}


def free_region(floorplan: Floorplan, config: WallConfig = WallConfig()) -> MultiPolygon:
    """The free floor as oriented world-frame polygons (exterior CCW, holes CW), specks removed."""
    from skimage.measure import find_contours

    mask = np.pad(floorplan.free.astype(np.float32), 1)
    res = floorplan.resolution_m
    ox, oy = floorplan.origin_xy_m
    rings = []
    for contour in find_contours(mask, 0.5):
        if len(contour) < 4:
            continue
        rows, cols = contour[:, 0] - 1.0, contour[:, 1] - 1.0
        xy = np.stack([ox + cols * res, oy - rows * res], axis=1)
        poly = Polygon(xy)
        if not poly.is_valid:
            poly = shapely.make_valid(poly)
        rings.append(poly)
    region = shapely.Polygon()
    for ring in sorted(rings, key=lambda p: -p.area):
        region = shapely.symmetric_difference(region, ring)
    polys = [g for g in getattr(region, "geoms", [region]) if isinstance(g, Polygon)]
    cleaned = []
    for p in polys:
        if p.area < config.min_region_area_m2:
            continue
        holes = [h for h in p.interiors if Polygon(h).area >= config.min_hole_area_m2]
        cleaned.append(Polygon(p.exterior, holes))
    if not cleaned:
        raise EmptyGridError(
            f"{floorplan.name}: no free region of at least {config.min_region_area_m2} m^2 "
            "(check the map's free-cell value 1, or lower min_region_area_m2)"
        )
    out = shapely.MultiPolygon(cleaned)
    # Tolerance 0 (the raster preset) still merges exactly collinear pixel edges into one wall:
    # the outline stays pixel-exact, but no reflection point can fall on a split vertex.
    out = out.simplify(config.simplify_tolerance_m, preserve_topology=True)
    polys = [g for g in getattr(out, "geoms", [out]) if isinstance(g, Polygon) and g.area > 0]
    return MultiPolygon([orient(p, sign=1.0) for p in polys])


def polygon_rings(region: MultiPolygon) -> list[np.ndarray]:
    """Closed rings of ``region`` as (n, 2) float64 arrays without the repeated last vertex."""
    rings = []
    for poly in region.geoms:
        for ring in [poly.exterior, *poly.interiors]:
            xy = np.asarray(ring.coords, dtype=np.float64)[:-1]
            if len(xy) >= 3:
                rings.append(xy)
    return rings


@dataclass(frozen=True, eq=False)
class Walls:
    """Wall segments of a free region; free space on the left of start -> end.

    start, end (W, 2) float64 [m]; next (W,) int32 the segment starting at this one's end;
    ring (W,) int32 ring index.
    """

    start: np.ndarray
    end: np.ndarray
    next: np.ndarray
    ring: np.ndarray

    @property
    def normal(self) -> np.ndarray:
        """(W, 2) unit normals pointing into the free side."""
        d = self.end - self.start
        n = np.stack([-d[:, 1], d[:, 0]], axis=1)
        return n / np.linalg.norm(n, axis=1, keepdims=True)


def walls_from_region(region: MultiPolygon) -> Walls:
    starts, ends, nexts, ring_ids = [], [], [], []
    offset = 0
    for i, xy in enumerate(polygon_rings(region)):
        n = len(xy)
        starts.append(xy)
        ends.append(np.roll(xy, -1, axis=0))
        nexts.append(offset + (np.arange(n) + 1) % n)
        ring_ids.append(np.full(n, i))
        offset += n
    return Walls(
        start=np.concatenate(starts),
        end=np.concatenate(ends),
        next=np.concatenate(nexts).astype(np.int32),
        ring=np.concatenate(ring_ids).astype(np.int32),
    )


def extract_walls(floorplan: Floorplan, config: WallConfig = WallConfig()) -> Walls:
    """Wall segments of ``floorplan`` (see the module docstring for the steps)."""
    return walls_from_region(free_region(floorplan, config))
