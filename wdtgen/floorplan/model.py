"""The :class:`Floorplan` contract: a 2D occupancy grid in world coordinates.

Cell ``(row, col)`` has its centre at world ``x = origin_x + col * res``,
``y = origin_y - row * res`` — the convention of the Habitat top-down maps and of the public mmWave
navigation datasets built on them (origin (0, 0), res 0.05 m), so their transmitter positions can
be used unchanged.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field

import numpy as np

from ..errors import EmptyGridError

#: Grid codes, as in the Habitat top-down maps.
OUTSIDE, FREE, BORDER = 0, 1, 2


@dataclass(frozen=True, eq=False)
class Floorplan:
    """An occupancy grid with its geometry and provenance.

    grid           (rows, cols) uint8: OUTSIDE / FREE / BORDER
    resolution_m   cell size [m]
    origin_xy_m    world (x, y) [m] of the centre of cell (0, 0)
    name, source   map name and where it came from (file path or ``procedural:<name>``)
    sha256         hex digest of the input bytes (or of the generator recipe)
    """

    grid: np.ndarray
    resolution_m: float = 0.05
    origin_xy_m: tuple[float, float] = (0.0, 0.0)
    name: str = "map"
    source: str = ""
    sha256: str = ""
    metadata: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        grid = np.asarray(self.grid)
        if grid.ndim != 2:
            raise EmptyGridError(
                f"{self.name}: a floorplan grid must be 2D, got shape {grid.shape}"
            )
        object.__setattr__(self, "grid", np.ascontiguousarray(grid, dtype=np.uint8))
        if not np.any(self.grid == FREE):
            raise EmptyGridError(
                f"{self.name}: the floorplan has no free cell (value {FREE}); expected a grid with "
                "0 outside, 1 free floor, 2 border"
            )
        if not self.resolution_m > 0:
            raise EmptyGridError(f"{self.name}: resolution must be > 0 m, got {self.resolution_m}")

    @property
    def shape(self) -> tuple[int, int]:
        return self.grid.shape  # type: ignore[return-value]

    @property
    def free(self) -> np.ndarray:
        """(rows, cols) bool, True on free floor."""
        return self.grid == FREE

    @property
    def free_area_m2(self) -> float:
        return float(self.free.sum()) * self.resolution_m**2

    def cell_to_world(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """(N, 2) float64 world (x, y) [m] of cell centres."""
        x = self.origin_xy_m[0] + np.asarray(cols, dtype=np.float64) * self.resolution_m
        y = self.origin_xy_m[1] - np.asarray(rows, dtype=np.float64) * self.resolution_m
        return np.stack([x, y], axis=-1)

    def world_to_cell(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Nearest cells (rows, cols) int64 of world points ``xy (N, 2)`` [m], maybe off grid."""
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        cols = np.rint((xy[:, 0] - self.origin_xy_m[0]) / self.resolution_m).astype(np.int64)
        rows = np.rint((self.origin_xy_m[1] - xy[:, 1]) / self.resolution_m).astype(np.int64)
        return rows, cols

    def is_free(self, xy: np.ndarray) -> np.ndarray:
        """(N,) bool: the world points fall on free cells (False outside the grid)."""
        rows, cols = self.world_to_cell(xy)
        inside = (rows >= 0) & (rows < self.shape[0]) & (cols >= 0) & (cols < self.shape[1])
        out = np.zeros(rows.shape, dtype=bool)
        out[inside] = self.free[rows[inside], cols[inside]]
        return out

    def extent_xy_m(self) -> tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max) [m] of the grid's outer cell edges."""
        h = 0.5 * self.resolution_m
        x0 = self.origin_xy_m[0] - h
        y1 = self.origin_xy_m[1] + h
        return (
            x0,
            x0 + self.shape[1] * self.resolution_m,
            y1 - self.shape[0] * self.resolution_m,
            y1,
        )


def sha256_bytes(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def with_border(free: np.ndarray) -> np.ndarray:
    """Grid codes from a free mask: BORDER on non-free cells 8-adjacent to free ones."""
    from scipy.ndimage import binary_dilation

    free = np.asarray(free, dtype=bool)
    border = binary_dilation(free, structure=np.ones((3, 3), bool)) & ~free
    grid = np.zeros(free.shape, np.uint8)
    grid[free] = FREE
    grid[border] = BORDER
    return grid
