"""Receiver grid (15 cm lattice over free floor) and navigation grid (25 cm occupancy).

Both lattices are anchored at the world origin, so two builds of the same map give the same points:
lattice point ``(row, col)`` sits at world ``x = col * spacing``, ``y = -row * spacing`` (rows grow
towards negative y, as the floorplan's cells do).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from ..errors import ConfigError, EmptyGridError
from ..validate import check_number
from .model import Floorplan


@dataclass(frozen=True)
class RxGridConfig:
    """spacing_m lattice pitch [m] (default 0.15); height_m RX height above the floor [m] (1.5)."""

    spacing_m: float = 0.15
    height_m: float = 1.5

    def __post_init__(self) -> None:
        check_number("rx.spacing_m", self.spacing_m, 0.01, 5.0, "m")
        check_number("rx.height_m", self.height_m, 0.0, 20.0, "m", lo_open=True, hi_open=True)

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True, eq=False)
class RxGrid:
    """positions (N, 3) float64 [m]; index (N, 2) int32 lattice (row, col); spacing_m [m]."""

    positions: np.ndarray
    index: np.ndarray
    spacing_m: float

    def __len__(self) -> int:
        return int(self.positions.shape[0])


def _lattice_range(lo: float, hi: float, spacing: float) -> np.ndarray:
    return np.arange(
        np.ceil(lo / spacing - 1e-9), np.floor(hi / spacing + 1e-9) + 1, dtype=np.int64
    )


def rx_grid(
    floorplan: Floorplan,
    config: RxGridConfig = RxGridConfig(),
    region=None,
    min_wall_distance_m: float = 0.0,
) -> RxGrid:
    """Lattice points (world-anchored, ``config.spacing_m``) on free cells, row-major.

    With ``region`` (the wall polygons the scene is extruded from, see
    :func:`wdtgen.floorplan.free_region`), points outside it or closer than
    ``min_wall_distance_m`` to a wall are dropped too: the simplified walls cut a few cells off the
    raster's free floor, and a receiver behind a wall face would see no paths.
    """
    x0, x1, y0, y1 = floorplan.extent_xy_m()
    s = config.spacing_m
    cols = _lattice_range(x0, x1, s)
    rows = _lattice_range(-y1, -y0, s)
    rr, cc = np.meshgrid(rows, cols, indexing="ij")
    xy = np.stack([cc.ravel() * s, -rr.ravel() * s], axis=1)
    keep = floorplan.is_free(xy)
    if region is not None:
        import shapely

        inner = region.buffer(-min_wall_distance_m) if min_wall_distance_m > 0 else region
        keep &= shapely.contains_xy(inner, xy[:, 0], xy[:, 1])
    if not keep.any():
        raise EmptyGridError(
            f"{floorplan.name}: no {s} m lattice point falls on free floor; use a finer "
            "rx.spacing_m"
        )
    xy = xy[keep]
    pos = np.hstack([xy, np.full((len(xy), 1), float(config.height_m))])
    idx = np.stack([rr.ravel()[keep], cc.ravel()[keep]], axis=1).astype(np.int32)
    return RxGrid(positions=pos, index=idx, spacing_m=float(s))


@dataclass(frozen=True, eq=False)
class NavGrid:
    """A coarse occupancy grid for navigation, world-anchored like the RX lattice.

    free        (rows, cols) bool
    resolution_m cell size [m] (default 0.25)
    origin_xy_m world (x, y) of the centre of cell (0, 0) = (col0 * res, -row0 * res)
    """

    free: np.ndarray
    resolution_m: float
    origin_xy_m: tuple[float, float]


def nav_grid(
    floorplan: Floorplan, resolution_m: float = 0.25, min_free_fraction: float = 0.5
) -> NavGrid:
    """Occupancy at ``resolution_m``: a cell is free when at least ``min_free_fraction`` of the
    fine floorplan cells whose centres fall inside it are free."""
    if not 0.01 <= resolution_m <= 5.0:
        raise ConfigError(
            f"navigation grid resolution must be within 0.01..5 m, got {resolution_m}"
        )
    rows, cols = np.nonzero(np.ones(floorplan.shape, bool))
    xy = floorplan.cell_to_world(rows, cols)
    r = np.floor(-xy[:, 1] / resolution_m + 0.5).astype(np.int64)
    c = np.floor(xy[:, 0] / resolution_m + 0.5).astype(np.int64)
    r0, c0 = r.min(), c.min()
    shape = (int(r.max() - r0 + 1), int(c.max() - c0 + 1))
    flat = (r - r0) * shape[1] + (c - c0)
    total = np.bincount(flat, minlength=shape[0] * shape[1])
    free = np.bincount(flat, weights=floorplan.free.ravel(), minlength=shape[0] * shape[1])
    with np.errstate(invalid="ignore", divide="ignore"):
        frac = np.where(total > 0, free / np.maximum(total, 1), 0.0)
    return NavGrid(
        free=(frac >= min_free_fraction).reshape(shape) & (total.reshape(shape) > 0),
        resolution_m=float(resolution_m),
        origin_xy_m=(float(c0 * resolution_m), float(-r0 * resolution_m)),
    )
