"""Mesh floorplans (``.glb``, ``.gltf``, ``.obj``, ``.ply`` via trimesh): slice one storey.

Steps: (1) load and flatten the scene into one mesh; glTF files are y-up by specification and are
rotated to z-up, other formats are taken as z-up (Gibson ``mesh_z_up.obj``); (2) walkable floor =
faces whose normal is within 25 degrees of +z; their area-weighted height histogram (5 cm bins)
gives the storeys, and the chosen one is ``floor_z`` or the largest; (3) floor cells = cell centres
covered by a walkable face within +-``floor_tolerance_m`` of the storey height (downward Embree
rays); (4) obstacle cells = cells crossed by any geometry in the band
``[floor_z + band_low_m, floor_z + band_high_m]``: horizontal slices of the mesh every 10 cm of the
band are rasterised, and downward rays from the band top that hit above the band bottom mark
tables and beds; (5) free = floor and not obstacle; codes as in the Habitat maps.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from ..errors import ConfigError, EmptyGridError, InputError, MalformedFileError
from ..validate import check_number
from .model import Floorplan, sha256_bytes, with_border
from .sanity import check_grid_shape

MESH_SUFFIXES = (".glb", ".gltf", ".obj", ".ply")


@dataclass(frozen=True)
class MeshSliceConfig:
    """How a mesh becomes a floorplan.

    resolution_m      cell size [m] (0.05)
    floor_z           storey height [m]; None picks the storey with the largest walkable area
    floor_tolerance_m a floor face counts within this height of the storey [m] (0.15)
    band_low_m, band_high_m   obstacle band above the floor [m] (0.1, 1.8)
    """

    resolution_m: float = 0.05
    floor_z: float | None = None
    floor_tolerance_m: float = 0.15
    band_low_m: float = 0.1
    band_high_m: float = 1.8

    def __post_init__(self) -> None:
        check_number("mesh slice resolution_m", self.resolution_m, 0.005, 1.0, "m")
        if not 0 <= self.band_low_m < self.band_high_m:
            raise ConfigError(
                "obstacle band must satisfy 0 <= low < high, got "
                f"{self.band_low_m}, {self.band_high_m}"
            )

    def to_dict(self) -> dict:
        return asdict(self)


def load_mesh(path: Path):
    """One z-up :class:`trimesh.Trimesh` from any trimesh-readable file."""
    import trimesh

    try:
        loaded = trimesh.load(path, force="scene", process=False)
        mesh = (
            loaded.to_geometry()
            if hasattr(loaded, "to_geometry")
            else loaded.dump(concatenate=True)
        )
    except Exception as exc:  # noqa: BLE001 - any unreadable, truncated or hostile file
        raise MalformedFileError(f"{path}: trimesh could not read this mesh ({exc})") from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise MalformedFileError(f"{path}: the file holds no triangles")
    if path.suffix.lower() in (".glb", ".gltf"):
        mesh = mesh.copy()
        mesh.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))
    return mesh


def _storey_heights(mesh, floor_mask) -> tuple[np.ndarray, np.ndarray]:
    z = mesh.triangles_center[floor_mask, 2]
    area = mesh.area_faces[floor_mask]
    bins = np.floor(z / 0.05).astype(np.int64)
    _, inv = np.unique(bins, return_inverse=True)
    weights = np.bincount(inv, weights=area)
    return np.bincount(inv, weights=area * z) / weights, weights


def slice_mesh(
    mesh,
    config: MeshSliceConfig = MeshSliceConfig(),
    name: str = "mesh",
    source: str = "",
    sha256: str = "",
) -> Floorplan:
    """A :class:`Floorplan` of one storey of ``mesh`` (see the module docstring)."""
    from trimesh.ray.ray_pyembree import RayMeshIntersector

    normals = mesh.face_normals
    walkable = normals[:, 2] > np.cos(np.radians(25))
    if not walkable.any():
        raise EmptyGridError(f"{name}: the mesh has no upward-facing (walkable) faces")
    heights, weights = _storey_heights(mesh, walkable)
    floor_z = heights[np.argmax(weights)] if config.floor_z is None else float(config.floor_z)
    res = config.resolution_m
    lo, hi = mesh.bounds[0], mesh.bounds[1]
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        raise MalformedFileError(f"{name}: the mesh has non-finite vertex coordinates")
    check_grid_shape(np.ceil((hi[:2] - lo[:2]) / res)[::-1] + 1, source or name)
    # World origin at the grid's top-left cell so the Habitat convention x = col*res, y = -row*res
    # holds up to the origin offset recorded in the floorplan.
    ox = np.floor(lo[0] / res) * res
    oy = np.ceil(hi[1] / res) * res
    n_cols = int(np.ceil((hi[0] - ox) / res)) + 1
    n_rows = int(np.ceil((oy - lo[1]) / res)) + 1
    rr, cc = np.mgrid[0:n_rows, 0:n_cols]
    x = ox + cc.ravel() * res
    y = oy - rr.ravel() * res
    top = floor_z + config.band_high_m
    origins = np.stack([x, y, np.full_like(x, top)], axis=1)
    dirs = np.tile([0.0, 0.0, -1.0], (len(x), 1))
    rays = RayMeshIntersector(mesh)
    tri, ray_idx, locs = rays.intersects_id(
        origins, dirs, multiple_hits=False, return_locations=True
    )
    hit_z = np.full(len(x), -np.inf)
    hit_tri = np.full(len(x), -1)
    hit_z[ray_idx] = locs[:, 2]
    hit_tri[ray_idx] = tri
    on_floor = (hit_tri >= 0) & (np.abs(hit_z - floor_z) <= config.floor_tolerance_m)
    on_floor &= walkable[np.maximum(hit_tri, 0)]
    blocked = (hit_tri >= 0) & (hit_z > floor_z + config.band_low_m)
    # Vertical geometry (walls) is invisible to vertical rays: rasterise horizontal slices.
    levels = np.arange(floor_z + config.band_low_m, top + 1e-9, 0.1)
    sections = mesh.section_multiplane(
        plane_origin=[0, 0, 0], plane_normal=[0, 0, 1], heights=levels
    )
    wall_mask = np.zeros((n_rows, n_cols), bool)
    for sec in sections:
        if sec is None:
            continue
        for seg in sec.discrete:
            _raster_polyline(wall_mask, _to_world(sec, seg), ox, oy, res)
    free = on_floor.reshape(n_rows, n_cols) & ~blocked.reshape(n_rows, n_cols) & ~wall_mask
    if not free.any():
        raise EmptyGridError(f"{name}: no free floor found at storey z = {floor_z:.2f} m")
    return Floorplan(
        grid=with_border(free),
        resolution_m=res,
        origin_xy_m=(float(ox), float(oy)),
        name=name,
        source=source,
        sha256=sha256,
        metadata={
            "floor_z": float(floor_z),
            "storeys_z": heights[weights > 0.05 * weights.max()].tolist(),
            "slice": config.to_dict(),
        },
    )


def _to_world(section, seg) -> np.ndarray:
    """(n, 2) world x, y of a Path2D section polyline (its ``to_3D`` transform applied)."""
    pts = np.column_stack([np.asarray(seg)[:, :2], np.zeros(len(seg)), np.ones(len(seg))])
    return (section.metadata["to_3D"] @ pts.T).T[:, :2]


def _raster_polyline(mask: np.ndarray, pts: np.ndarray, ox: float, oy: float, res: float) -> None:
    """Mark every cell a polyline passes through (sampled at a quarter cell)."""
    for a, b in zip(pts[:-1], pts[1:]):
        n = max(2, int(np.ceil(np.linalg.norm(b - a) / (0.25 * res))) + 1)
        t = np.linspace(0.0, 1.0, n)[:, None]
        p = a + t * (b - a)
        cols = np.rint((p[:, 0] - ox) / res).astype(np.int64)
        rows = np.rint((oy - p[:, 1]) / res).astype(np.int64)
        ok = (rows >= 0) & (rows < mask.shape[0]) & (cols >= 0) & (cols < mask.shape[1])
        mask[rows[ok], cols[ok]] = True


def read_mesh(path: str | Path, config: MeshSliceConfig = MeshSliceConfig()) -> Floorplan:
    """Read a mesh file and slice its storey into a :class:`Floorplan`."""
    path = Path(path)
    data = path.read_bytes()
    mesh = load_mesh(path)
    name = path.parent.name if path.stem == "mesh_z_up" else path.name.split(".")[0]
    try:
        return slice_mesh(mesh, config, name=name, source=str(path), sha256=sha256_bytes(data))
    except InputError:
        raise
    except Exception as exc:  # noqa: BLE001 - degenerate geometry of a hostile or broken file
        raise MalformedFileError(
            f"{path}: the mesh could not be sliced into a floorplan ({type(exc).__name__}: "
            f"{exc}); expected a closed indoor mesh with a walkable floor"
        ) from None
