"""Goals and the local controller: the long-term goal along a heading, frontier cells, the
short-term goal by string pulling, the action toward a short-term goal.
"""

from __future__ import annotations

import numpy as np

from ..constants import wrap_rad
from ..lattice import Lattice
from .sim_config import FORWARD, TURN_LEFT, TURN_RIGHT
from .visibility import visible


def local_action(pose: np.ndarray, stg_xy: np.ndarray, tolerance_deg: float = 15.0) -> int:
    """Turn toward ``stg_xy`` until it is within ``tolerance_deg`` of the heading, then forward."""
    d = np.arctan2(stg_xy[1] - pose[1], stg_xy[0] - pose[0])
    delta = float(wrap_rad(d - pose[2]))
    if abs(delta) <= np.radians(tolerance_deg):
        return FORWARD
    return TURN_LEFT if delta > 0 else TURN_RIGHT


def string_pull(
    lattice: Lattice,
    passable: np.ndarray,
    hard: np.ndarray,
    xy: np.ndarray,
    pts: np.ndarray,
    stg_m: float,
) -> np.ndarray:
    """The short-term goal (2,) [m]: ``stg_m`` from ``xy`` toward the farthest of the path
    points ``pts (n, 2)`` in straight view on ``passable``. When the visible part is shorter than
    one step (a corner right ahead) it aims at the first path point a step away that is in view
    on ``hard`` (cutting the corner only within the inflation margin), so the robot cannot orbit
    a goal it keeps overshooting."""
    res, origin = lattice.resolution_m, lattice.origin_xy_m
    xy = np.asarray(xy, np.float64)[:2]
    vis = visible(passable, origin, res, xy, pts, prefix=True)
    j = len(vis) if vis.all() else int(np.argmin(vis))
    aim = pts[max(j - 1, 0)]
    if np.hypot(*(aim - xy)) < stg_m:
        far = np.flatnonzero(np.hypot(pts[:, 0] - xy[0], pts[:, 1] - xy[1]) >= stg_m)[:8]
        ok = visible(hard, origin, res, xy, pts[far])
        if ok.any():
            aim = pts[far[int(np.argmax(ok))]]
        elif far.size:
            aim = pts[far[0]]
    v = aim - xy
    d = float(np.hypot(*v))
    if d <= stg_m or d < 1e-9:
        return aim
    return xy + v * (stg_m / d)


def frontier_cells(explored: np.ndarray, free_known: np.ndarray) -> np.ndarray:
    """(h, w) bool known-free cells 4-adjacent to unexplored cells."""
    unknown = ~explored
    nb = np.zeros_like(unknown)
    nb[1:] |= unknown[:-1]
    nb[:-1] |= unknown[1:]
    nb[:, 1:] |= unknown[:, :-1]
    nb[:, :-1] |= unknown[:, 1:]
    return free_known & nb


def heading_goal(
    lattice: Lattice, xy: np.ndarray, heading_rad: float, distance_m: float
) -> np.ndarray:
    """The long-term goal (2,) [m]: ``distance_m`` along ``heading_rad`` from ``xy``, shortened
    along the ray to stay on the map (the :class:`Navigator` then moves it off obstacles and into
    reach)."""
    u = np.array([np.cos(heading_rad), np.sin(heading_rad)])
    xy = np.asarray(xy, np.float64)[:2]
    h = 0.5 * lattice.resolution_m
    x0, x1, y0, y1 = lattice.extent_xy_m()
    lo, hi = np.array([x0 + h, y0 + h]), np.array([x1 - h, y1 - h])
    t = float(distance_m)
    for k in range(2):
        if u[k] > 1e-12:
            t = min(t, (hi[k] - xy[k]) / u[k])
        elif u[k] < -1e-12:
            t = min(t, (lo[k] - xy[k]) / u[k])
    return np.clip(xy + max(t, 0.0) * u, lo, hi)
