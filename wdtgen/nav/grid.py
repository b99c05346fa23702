"""Vectorised grid geometry: line of sight, ray casting, geodesic distance (fast marching).

A grid is ``(mask (H, W) bool, resolution_m, origin_xy_m)`` with the floorplan cell convention
(cell (r, c) centre at x = ox + c * res, y = oy - r * res). Points outside the grid are blocked.
"""

from __future__ import annotations

import numpy as np


def cells(xy: np.ndarray, res: float, origin: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """Nearest cell (rows, cols) int64 of world points ``xy (..., 2)`` [m]."""
    c = np.rint((xy[..., 0] - origin[0]) / res).astype(np.int64)
    r = np.rint((origin[1] - xy[..., 1]) / res).astype(np.int64)
    return r, c


def lookup(mask: np.ndarray, r: np.ndarray, c: np.ndarray, outside: bool = False) -> np.ndarray:
    """``mask[r, c]`` with ``outside`` for indices off the grid."""
    H, W = mask.shape
    inside = (r >= 0) & (r < H) & (c >= 0) & (c < W)
    out = np.full(r.shape, outside, dtype=mask.dtype)
    out[inside] = mask[r[inside], c[inside]]
    return out


def line_of_sight(
    free: np.ndarray,
    res: float,
    origin: tuple[float, float],
    a: np.ndarray,
    b: np.ndarray,
    step_m: float | None = None,
) -> np.ndarray:
    """(N,) bool: every sample (spacing ``step_m``, default res / 2) of the segments
    ``a (N, 2) -> b (N, 2)`` [m] falls on a free cell. ``a`` or ``b`` may be (2,) (broadcast)."""
    a, b = np.broadcast_arrays(np.asarray(a, np.float64), np.asarray(b, np.float64))
    a, b = a.reshape(-1, 2), b.reshape(-1, 2)
    step = step_m or 0.5 * res
    length = np.hypot(*(b - a).T)
    n = max(2, int(np.ceil(length.max(initial=0.0) / step)) + 1)
    t = np.linspace(0.0, 1.0, n)
    ok = np.ones(len(a), bool)
    free = np.asarray(free, bool)
    H, W = free.shape
    chunk = max(1, 1_000_000 // n)  # keep N * n moderate
    for s in range(0, len(a), chunk):
        pa, pb = a[s : s + chunk], b[s : s + chunk]
        x = pa[:, None, 0] + (pb - pa)[:, None, 0] * t[None, :]
        y = pa[:, None, 1] + (pb - pa)[:, None, 1] * t[None, :]
        c = np.rint((x - origin[0]) / res).astype(np.int64)
        r = np.rint((origin[1] - y) / res).astype(np.int64)
        inside = (r >= 0) & (r < H) & (c >= 0) & (c < W)
        np.clip(r, 0, H - 1, out=r)
        np.clip(c, 0, W - 1, out=c)
        ok[s : s + chunk] = (inside & free[r, c]).all(axis=1)
    return ok


class DenseRayCaster:
    """Ray casting by dense sampling in one vectorised pass (no Python loop over steps).

    The free mask is padded by ``max_range_m`` so no index leaves the array for origins on the
    grid; rays sample every ``step_m`` (default res: non-free regions of floorplans are at least
    two cells thick, so a ray cannot step over one) and end at the first sample on a non-free
    cell. This is the hot path of the simulator: a 25-ray scan of 4 m reads 2,000 cells in ~10
    numpy calls on float32 / int32 temporaries.
    """

    def __init__(
        self,
        free: np.ndarray,
        res: float,
        origin: tuple[float, float],
        max_range_m: float,
        step_m: float | None = None,
    ):
        self.res, self.max_range_m = float(res), float(max_range_m)
        self.step_m = float(step_m or res)
        self.pad = int(np.ceil(max_range_m / res)) + 2
        padded = np.pad(np.asarray(free, bool), self.pad, constant_values=False)
        self.blocked = ~padded.ravel()
        self.W = padded.shape[1]
        self.H = padded.shape[0]
        # world -> padded cell: c = (x - ox) / res + pad, r = (oy - y) / res + pad (+0.5 to round)
        self.ox = float(origin[0]) - (self.pad + 0.5) * res
        self.oy = float(origin[1]) + (self.pad + 0.5) * res
        self.t = np.arange(self.step_m, self.max_range_m + 0.5 * self.step_m, self.step_m)
        self._ts = (self.t / self.res).astype(np.float32)

    def __call__(self, xy: np.ndarray, angle_rad: np.ndarray) -> np.ndarray:
        """(N,) distance [m] to the first non-free sample (or max_range_m) of rays from
        ``xy (N, 2)`` [m] in world directions ``angle_rad (N,)``. Origins must be on the grid."""
        xy = np.asarray(xy, np.float64).reshape(-1, 2)
        ang = np.asarray(angle_rad, np.float64).ravel()
        inv = 1.0 / self.res
        cx = ((xy[:, 0] - self.ox) * inv).astype(np.float32)[:, None]
        cy = ((self.oy - xy[:, 1]) * inv).astype(np.float32)[:, None]
        ts = self._ts
        col = (cx + np.cos(ang).astype(np.float32)[:, None] * ts).astype(np.int32)
        row = (cy - np.sin(ang).astype(np.float32)[:, None] * ts).astype(np.int32)
        np.clip(row, 0, self.H - 1, out=row)
        np.clip(col, 0, self.W - 1, out=col)
        row *= self.W
        row += col
        blocked = self.blocked[row]
        first = np.argmax(blocked, axis=1)
        any_hit = blocked[np.arange(len(first)), first]
        return np.where(any_hit, self.t[first] - 0.5 * self.step_m, self.max_range_m)


def ray_cast_reference(
    free: np.ndarray,
    res: float,
    origin: tuple[float, float],
    xy: np.ndarray,
    angle_rad: np.ndarray,
    max_range_m: float,
    step_m: float = 0.005,
) -> np.ndarray:
    """Slow reference of :class:`DenseRayCaster`: dense sampling every ``step_m`` [m]."""
    xy = np.asarray(xy, np.float64).reshape(-1, 2)
    out = np.empty(len(xy))
    steps = np.arange(0.0, max_range_m + step_m, step_m)
    for i, (p, a) in enumerate(zip(xy, np.asarray(angle_rad).ravel(), strict=True)):
        pts = p[None, :] + steps[:, None] * np.array([np.cos(a), np.sin(a)])[None, :]
        r, c = cells(pts, res, origin)
        blocked = ~lookup(free, r, c, outside=False)
        out[i] = min(steps[np.argmax(blocked)], max_range_m) if blocked.any() else max_range_m
    return out


def geodesic_distance(
    passable: np.ndarray, goal: np.ndarray, res: float, order: int = 1
) -> np.ndarray:
    """(H, W) float64 geodesic distance [m] to the ``goal`` cells (bool (H, W)) through
    ``passable`` cells, by fast marching (scikit-fmm); ``inf`` where unreachable."""
    import skfmm

    goal = np.asarray(goal, bool) & np.asarray(passable, bool)
    out = np.full(passable.shape, np.inf)
    if not goal.any():
        return out
    phi = np.ones(passable.shape)
    phi[goal] = -1.0
    if goal.all():
        out[goal] = 0.0
        return out
    phi = np.ma.MaskedArray(phi, ~np.asarray(passable, bool))
    try:
        d = skfmm.distance(phi, dx=res, order=order)
    except ValueError:  # no zero contour reachable
        return out
    d = np.ma.filled(d.astype(np.float64), np.inf)
    d[goal] = 0.0
    d[~passable] = np.inf
    # cells of another connected component keep a huge distance in skfmm: treat as unreachable
    d[d > 1e6] = np.inf
    return d


def descent_table(dist: np.ndarray) -> np.ndarray:
    """(H, W) int64 flat index of the 8-neighbour with the smallest distance + step cost
    (itself when none improves): following it from any reachable cell leads to the goal."""
    H, W = dist.shape
    padded = np.pad(dist, 1, constant_values=np.inf)
    best = dist.copy()
    nxt = np.arange(H * W, dtype=np.int64).reshape(H, W)
    rows, cols = np.indices((H, W))
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            if dr == 0 and dc == 0:
                continue
            cand = padded[1 + dr : 1 + dr + H, 1 + dc : 1 + dc + W]
            better = cand < best - 1e-9
            best = np.where(better, cand, best)
            nxt = np.where(better, (rows + dr) * W + (cols + dc), nxt)
    return nxt
