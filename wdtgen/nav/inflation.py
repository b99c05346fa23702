"""Configuration space of the planner grids (numba): obstacle inflation by a disk, soft penalties
near obstacles, small enclosed regions, the nearest passable cell.
"""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True)
def _nearest_passable(passable, goal, max_radius):
    H, W = passable.shape
    gr, gc = goal // W, goal % W
    if passable[gr, gc]:
        return goal
    best = -1
    best_d = np.inf
    for rad in range(1, max_radius + 1):
        # the square ring at Chebyshev radius ``rad``; stop once a hit is closer than the ring
        if best >= 0 and best_d <= rad * rad:
            break
        for dr in range(-rad, rad + 1):
            for dc in range(-rad, rad + 1):
                if max(abs(dr), abs(dc)) != rad:
                    continue
                r = gr + dr
                c = gc + dc
                if r < 0 or r >= H or c < 0 or c >= W or not passable[r, c]:
                    continue
                d = dr * dr + dc * dc
                if d < best_d:
                    best_d = d
                    best = r * W + c
    return best


def nearest_passable(passable: np.ndarray, goal: int, max_radius: int) -> int:
    """Flat index of the passable cell nearest (Euclidean) to ``goal`` within ``max_radius``
    cells (Chebyshev), ``goal`` itself when passable, -1 when none."""
    p = np.ascontiguousarray(passable, dtype=np.bool_)
    return int(_nearest_passable(p, int(goal), int(max_radius)))


@nb.njit(cache=True)
def _small_component(passable, seed, limit, mark):
    """Flood fill (8-connected) from ``seed`` over ``passable``, marking ``mark``; stops after
    ``limit`` cells. Returns the number of cells marked (``limit`` when the fill was cut off)."""
    H, W = passable.shape
    stack = np.empty(limit + 8, np.int64)
    n_stack = 1
    stack[0] = seed
    mark[seed // W, seed % W] = True
    count = 1
    while n_stack > 0 and count < limit:
        n_stack -= 1
        cur = stack[n_stack]
        r, c = cur // W, cur % W
        for dr in range(-1, 2):
            for dc in range(-1, 2):
                rr, cc = r + dr, c + dc
                if rr < 0 or rr >= H or cc < 0 or cc >= W:
                    continue
                if mark[rr, cc] or not passable[rr, cc]:
                    continue
                mark[rr, cc] = True
                count += 1
                if n_stack < stack.shape[0]:
                    stack[n_stack] = rr * W + cc
                    n_stack += 1
                if count >= limit:
                    break
    return count


def enclosed_region(passable: np.ndarray, seed: int, limit: int) -> np.ndarray | None:
    """(H, W) bool of the passable region around ``seed`` when it has fewer than ``limit``
    cells (an enclosed pocket of the map), else None (the region is large, treated as open)."""
    p = np.ascontiguousarray(passable, dtype=np.bool_)
    mark = np.zeros(p.shape, np.bool_)
    n = _small_component(p, int(seed), int(limit), mark)
    return mark if n < limit else None


@nb.njit(cache=True)
def _inflate(obstacles, offsets_r, offsets_c, out):
    H, W = obstacles.shape
    out[:, :] = False
    for r in range(H):
        for c in range(W):
            if not obstacles[r, c]:
                continue
            for k in range(offsets_r.shape[0]):
                rr = r + offsets_r[k]
                cc = c + offsets_c[k]
                if 0 <= rr < H and 0 <= cc < W:
                    out[rr, cc] = True
    return out


@nb.njit(cache=True)
def _soft(obstacles, offsets_r, offsets_c, values, out):
    H, W = obstacles.shape
    out[:, :] = 0.0
    for r in range(H):
        for c in range(W):
            if not obstacles[r, c]:
                continue
            for k in range(offsets_r.shape[0]):
                rr = r + offsets_r[k]
                cc = c + offsets_c[k]
                if 0 <= rr < H and 0 <= cc < W and values[k] > out[rr, cc]:
                    out[rr, cc] = values[k]
    return out


def soft_penalty(obstacles: np.ndarray, radius_cells: float, weight: float) -> np.ndarray:
    """(H, W) float64 ``weight x (1 - d / radius)`` for cells at distance ``d < radius`` cells
    (centre to centre) of the nearest obstacle cell, 0 farther away: the soft zone of a costmap."""
    obstacles = np.ascontiguousarray(obstacles, dtype=np.bool_)
    out = np.zeros(obstacles.shape, np.float64)
    if radius_cells <= 0 or weight <= 0:
        return out
    dr, dc = disk_offsets(radius_cells)
    d = np.hypot(dr, dc)
    keep = d < radius_cells
    vals = weight * (1.0 - d[keep] / radius_cells)
    return _soft(obstacles, dr[keep], dc[keep], vals, out)


def disk_offsets(radius_cells: float) -> tuple[np.ndarray, np.ndarray]:
    """(rows, cols) int64 offsets of the cells whose centres lie within ``radius_cells`` of the
    origin cell's centre."""
    r = int(np.floor(radius_cells + 1e-9))
    y, x = np.mgrid[-r : r + 1, -r : r + 1]
    keep = x * x + y * y <= radius_cells * radius_cells + 1e-9
    return y[keep].astype(np.int64), x[keep].astype(np.int64)


def inflate(
    obstacles: np.ndarray, radius_cells: float, out: np.ndarray | None = None
) -> np.ndarray:
    """(H, W) bool: cells within ``radius_cells`` (centre to centre) of an obstacle cell. The
    same as a binary dilation with a disk, but linear in the (few) obstacle cells."""
    obstacles = np.ascontiguousarray(obstacles, dtype=np.bool_)
    if out is None:
        out = np.empty(obstacles.shape, np.bool_)
    if radius_cells < 1.0:
        out[:] = obstacles
        return out
    dr, dc = disk_offsets(radius_cells)
    return _inflate(obstacles, dr, dc, out)
