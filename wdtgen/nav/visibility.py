"""Grid visibility tests (numba): line of sight on a passable mask, new obstacles near a path."""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True)
def _visible(passable, ox, oy, inv, x0, y0, pts, step, prefix):
    """Per point: the segment (x0, y0) -> pt has every sample (spacing ``step`` [cells]) on a
    passable cell; with ``prefix`` stop at the first point out of view."""
    H, W = passable.shape
    n = pts.shape[0]
    out = np.zeros(n, np.bool_)
    c0 = (x0 - ox) * inv
    r0 = (oy - y0) * inv
    for i in range(n):
        c1 = (pts[i, 0] - ox) * inv
        r1 = (oy - pts[i, 1]) * inv
        length = np.sqrt((c1 - c0) ** 2 + (r1 - r0) ** 2)
        m = max(2, int(np.ceil(length / step)) + 1)
        ok = True
        for k in range(m):
            f = k / (m - 1)
            r = int(np.floor(r0 + (r1 - r0) * f + 0.5))
            c = int(np.floor(c0 + (c1 - c0) * f + 0.5))
            if r < 0 or r >= H or c < 0 or c >= W or not passable[r, c]:
                ok = False
                break
        out[i] = ok
        if prefix and not ok:
            break
    return out


def visible(passable, origin_xy_m, res: float, xy, pts, prefix: bool = False) -> np.ndarray:
    """(n,) bool line of sight from ``xy (2,)`` to each of ``pts (n, 2)`` [m] on ``passable``
    (samples every half cell, as :func:`wdtgen.nav.grid.line_of_sight`); with ``prefix`` the
    scan stops at the first point out of view (the rest are False)."""
    return _visible(
        np.ascontiguousarray(passable, np.bool_),
        float(origin_xy_m[0]),
        float(origin_xy_m[1]),
        1.0 / float(res),
        float(xy[0]),
        float(xy[1]),
        np.ascontiguousarray(pts, np.float64).reshape(-1, 2),
        0.5,
        bool(prefix),
    )


@nb.njit(cache=True)
def _new_obstacle_near(logodds, logit, bumps, known, cells, radius):
    H, W = logodds.shape
    for i in range(cells.shape[0]):
        r0, c0 = cells[i] // W, cells[i] % W
        for dr in range(-radius, radius + 1):
            for dc in range(-radius, radius + 1):
                if dr * dr + dc * dc > radius * radius:
                    continue
                r, c = r0 + dr, c0 + dc
                if r < 0 or r >= H or c < 0 or c >= W or known[r, c]:
                    continue
                if logodds[r, c] > logit or bumps[r, c]:
                    return True
    return False


def new_obstacle_near(logodds, logit: float, bumps, known, cells, radius_cells: int) -> bool:
    """True when a cell within ``radius_cells`` of the flat ``cells`` is an obstacle now
    (log-odds above ``logit`` or a bump cell) that ``known`` did not hold: the local test of
    "a newly mapped obstacle blocks the path", without thresholding the whole map."""
    return bool(
        _new_obstacle_near(
            logodds, float(logit), bumps, known, np.asarray(cells, np.int64), int(radius_cells)
        )
    )
