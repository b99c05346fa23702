"""Sanity checks that a file read as a floorplan is one, before any heavy work starts.

Readers call :func:`check_grid_shape` as soon as the size is known (before decoding an image or
an array whose header claims a huge size) and :func:`check_floorplan` on the finished grid. The
thresholds hold with a wide margin for every shared Gibson map (free fraction 0.7-22 %, free
cells on the image edge <= 8.5 %, largest connected free region >= 46 % of the free floor) and
the procedural houses (free <= 74 %, edge 0 %, one region), and reject pictures that are not
floorplans: a matplotlib figure (white page: 99 % free, touching the edge all round) or noise
(thousands of specks).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import MalformedFileError

#: Largest grid accepted [cells] and longest side: 5,000 x 5,000 cells = 250 m x 250 m at 5 cm.
MAX_CELLS = 25_000_000
MAX_SIDE = 20_000
#: Fewest free cells (0.25 m^2 at 5 cm) and the free-area fraction above which nothing is wall.
MIN_FREE_CELLS = 100
MAX_FREE_FRACTION = 0.90
#: Largest share of the image's outermost cells that may be free floor.
MAX_EDGE_FREE = 0.25
#: The largest 4-connected free region must hold at least this share of the free floor.
MIN_LARGEST_REGION = 0.20

HINT = (
    "this does not look like a floorplan. Expected a top-down map (cells 0 outside, 1 free "
    "floor, 2 border, as Habitat's NAME.glb_topdownmap.out), or a grayscale image with white "
    "free floor enclosed by dark walls and outside; see 'Maps and data layout' in the README"
)


def check_grid_shape(shape, path: Path | str) -> None:
    """Refuse a grid too large for a building (checked before decoding it)."""
    shape = tuple(int(s) for s in shape)
    if len(shape) < 2:
        raise MalformedFileError(f"{path}: expected a 2D grid, got shape {shape}")
    rows, cols = shape[0], shape[1]
    if rows < 1 or cols < 1:
        raise MalformedFileError(f"{path}: the grid is empty (shape {shape})")
    if rows > MAX_SIDE or cols > MAX_SIDE or rows * cols > MAX_CELLS:
        raise MalformedFileError(
            f"{path}: a {rows} x {cols} grid is too large for a floorplan (at most {MAX_CELLS:,} "
            f"cells, {MAX_SIDE:,} per side: 250 m x 250 m at 5 cm); crop or downsample it"
        )


def check_floorplan(grid: np.ndarray, path: Path | str) -> None:
    """Refuse a (rows, cols) code grid that is not plausibly a floorplan (module docstring)."""
    from scipy import ndimage

    free = np.asarray(grid) == 1
    n_free = int(free.sum())
    if n_free == 0:
        return  # the Floorplan itself reports an empty grid
    if n_free < MIN_FREE_CELLS:
        raise MalformedFileError(
            f"{path}: only {n_free} free cells; a floorplan needs at least {MIN_FREE_CELLS} "
            f"(0.25 m^2 at 5 cm); {HINT}"
        )
    frac = n_free / free.size
    if frac > MAX_FREE_FRACTION:
        raise MalformedFileError(
            f"{path}: {100 * frac:.0f} % of the image is free floor, nothing encloses it; {HINT}"
        )
    edge = np.concatenate([free[0], free[-1], free[1:-1, 0], free[1:-1, -1]])
    if edge.mean() > MAX_EDGE_FREE:
        raise MalformedFileError(
            f"{path}: the free floor runs along {100 * edge.mean():.0f} % of the image edge, "
            f"unbounded by walls; {HINT}"
        )
    labels, n = ndimage.label(free)
    largest = int(np.bincount(labels.ravel())[1:].max())
    if largest < MIN_LARGEST_REGION * n_free:
        raise MalformedFileError(
            f"{path}: the free floor falls apart into {n:,} pieces (the largest holds "
            f"{100 * largest / n_free:.0f} %); {HINT}"
        )
