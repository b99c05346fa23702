"""The one world <-> cell convention of every grid in wdtgen (floorplan, nav scene, maps, planner).

A :class:`Lattice` is ``shape (H, W)`` cells of ``resolution_m`` with the centre of cell (0, 0) at
world ``origin_xy_m``; cell ``(r, c)`` has its centre at ``x = ox + c * res``, ``y = oy - r * res``
(rows grow toward -y, as in the Habitat top-down maps). A world point belongs to the cell whose
centre is nearest (``rint``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Lattice:
    """shape (H, W); resolution_m [m]; origin_xy_m world (x, y) [m] of the centre of cell (0, 0)."""

    shape: tuple[int, int]
    resolution_m: float
    origin_xy_m: tuple[float, float]

    def __post_init__(self) -> None:
        object.__setattr__(self, "shape", (int(self.shape[0]), int(self.shape[1])))
        object.__setattr__(self, "resolution_m", float(self.resolution_m))
        object.__setattr__(self, "origin_xy_m", tuple(float(v) for v in self.origin_xy_m))

    @classmethod
    def covering(
        cls, extent_xy_m: tuple[float, float, float, float], resolution_m: float, margin_m: float
    ) -> Lattice:
        """The lattice of ``resolution_m`` cells aligned to multiples of the resolution that covers
        ``(x_min, x_max, y_min, y_max)`` [m] plus ``margin_m`` on every side."""
        x0, x1, y0, y1 = extent_xy_m
        res = float(resolution_m)
        c0 = int(np.floor((x0 - margin_m) / res))
        c1 = int(np.ceil((x1 + margin_m) / res))
        r0 = int(np.floor((-y1 - margin_m) / res))
        r1 = int(np.ceil((-y0 + margin_m) / res))
        return cls((r1 - r0 + 1, c1 - c0 + 1), res, (c0 * res, -r0 * res))

    @property
    def size(self) -> int:
        return self.shape[0] * self.shape[1]

    def cell(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Nearest cell (rows, cols) int64 of world points ``xy (..., 2)`` [m]; may be off grid."""
        xy = np.asarray(xy, np.float64)
        inv = 1.0 / self.resolution_m
        cols = np.rint((xy[..., 0] - self.origin_xy_m[0]) * inv).astype(np.int64)
        rows = np.rint((self.origin_xy_m[1] - xy[..., 1]) * inv).astype(np.int64)
        return rows, cols

    def clipped_cell(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`cell` clipped onto the grid."""
        r, c = self.cell(xy)
        return np.clip(r, 0, self.shape[0] - 1), np.clip(c, 0, self.shape[1] - 1)

    def flat(self, xy: np.ndarray) -> np.ndarray:
        """Flat index ``r * W + c`` of the (clipped) nearest cell of ``xy (..., 2)``."""
        r, c = self.clipped_cell(xy)
        return r * self.shape[1] + c

    def centre(self, rows, cols) -> np.ndarray:
        """(..., 2) world (x, y) [m] of cell centres."""
        x = self.origin_xy_m[0] + np.asarray(cols, np.float64) * self.resolution_m
        y = self.origin_xy_m[1] - np.asarray(rows, np.float64) * self.resolution_m
        return np.stack([x, y], axis=-1)

    def flat_centre(self, flat) -> np.ndarray:
        """(..., 2) world (x, y) [m] of flat cell indices."""
        r, c = np.divmod(np.asarray(flat, np.int64), self.shape[1])
        return self.centre(r, c)

    def inside(self, rows, cols) -> np.ndarray:
        rows, cols = np.asarray(rows), np.asarray(cols)
        return (rows >= 0) & (rows < self.shape[0]) & (cols >= 0) & (cols < self.shape[1])

    def lookup(self, grid: np.ndarray, xy: np.ndarray, outside=False) -> np.ndarray:
        """``grid[cell(xy)]`` with ``outside`` for points off the grid."""
        r, c = self.cell(xy)
        ok = self.inside(r, c)
        out = np.full(r.shape, outside, dtype=grid.dtype)
        out[ok] = grid[r[ok], c[ok]]
        return out

    def extent_xy_m(self) -> tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max) [m] of the outer cell edges."""
        h = 0.5 * self.resolution_m
        x0, y1 = self.origin_xy_m[0] - h, self.origin_xy_m[1] + h
        H, W = self.shape
        return (x0, x0 + W * self.resolution_m, y1 - H * self.resolution_m, y1)
