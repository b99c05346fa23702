"""Pose estimation: odometry corrected by matching each range scan against the robot's own map.

A correlative scan matcher (after Olson 2009, "Real-time correlative scan matching"), small and
exhaustive because the odometry prior is tight:

1. candidates: the odometry pose plus every offset of a grid of ``2 n_theta + 1`` headings
   (step ``theta_step_deg``) x ``(2 n_xy + 1)^2`` positions (step ``xy_step_m``);
2. score of a candidate: the sum over the rays that hit something of the map's log-odds at the
   ray's end point (bilinear interpolation between cell centres, clamped to
   ``[-clamp, clamp]``), minus the Gaussian prior ``0.5 (|dxy| / sigma_xy)^2 + 0.5 (dtheta /
   sigma_theta)^2`` on the correction;
3. the best candidate replaces the estimate when the scan has at least ``min_hits`` returns
   (a few returns cannot constrain three degrees of freedom) and its score beats the odometry
   pose's by at least ``min_gain`` per return (otherwise the grid's quantisation alone would
   walk a correct estimate away).

The map is the one the scan would otherwise be integrated into (built from earlier scans at
earlier estimates), so the matcher removes the incremental drift of every step; like any SLAM
without loop closure it does not remove the drift accumulated while the map itself was being
extended. Numba, one loop per robot: a 37-ray scan and 75 candidates cost ~0.03 ms.
"""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True, inline="always")
def _bilinear(lo, b, fr, fc, clamp):
    h, w = lo.shape[1], lo.shape[2]
    r0 = int(np.floor(fr))
    c0 = int(np.floor(fc))
    if r0 < 0 or c0 < 0 or r0 + 1 >= h or c0 + 1 >= w:
        return 0.0
    ar = fr - r0
    ac = fc - c0
    v00 = min(max(lo[b, r0, c0], -clamp), clamp)
    v01 = min(max(lo[b, r0, c0 + 1], -clamp), clamp)
    v10 = min(max(lo[b, r0 + 1, c0], -clamp), clamp)
    v11 = min(max(lo[b, r0 + 1, c0 + 1], -clamp), clamp)
    return (1 - ar) * ((1 - ac) * v00 + ac * v01) + ar * ((1 - ac) * v10 + ac * v11)


@nb.njit(cache=True)
def _score(lo, b, x0, y0, ex, ey, hit_i, ox, oy, inv_res, clamp):
    s = 0.0
    for j in range(ex.shape[0]):
        if hit_i[j]:
            fc = (x0 + ex[j] - ox) * inv_res
            fr = (oy - (y0 + ey[j])) * inv_res
            s += _bilinear(lo, b, fr, fc, clamp)
    return s


@nb.njit(cache=True)
def _match(
    lo,
    which,
    pose,
    ranges,
    hit,
    offsets,
    ox,
    oy,
    inv_res,
    clamp,
    n_theta,
    theta_step,
    n_xy,
    xy_step,
    inv_sxy2,
    inv_sth2,
    min_hits,
    min_gain,
):
    k = which.shape[0]
    n = offsets.shape[0]
    out = pose.copy()
    ex = np.empty(n)
    ey = np.empty(n)
    for i in range(k):
        nh = 0
        for j in range(n):
            if hit[i, j]:
                nh += 1
        if nh < min_hits:
            continue
        b = which[i]
        x0, y0 = pose[i, 0], pose[i, 1]
        zero = 0.0
        best, bx, by, bt = -np.inf, 0.0, 0.0, 0.0
        for it in range(-n_theta, n_theta + 1):
            dt = it * theta_step
            for j in range(n):
                a = pose[i, 2] + dt + offsets[j]
                ex[j] = ranges[i, j] * np.cos(a)
                ey[j] = ranges[i, j] * np.sin(a)
            for ix in range(-n_xy, n_xy + 1):
                dx = ix * xy_step
                for iy in range(-n_xy, n_xy + 1):
                    dy = iy * xy_step
                    s = _score(lo, b, x0 + dx, y0 + dy, ex, ey, hit[i], ox, oy, inv_res, clamp)
                    s -= 0.5 * ((dx * dx + dy * dy) * inv_sxy2 + dt * dt * inv_sth2)
                    if it == 0 and ix == 0 and iy == 0:
                        zero = s
                    if s > best:
                        best, bx, by, bt = s, dx, dy, dt
        if best - zero < min_gain * nh:
            continue  # not clearly better than the odometry: keep it
        out[i, 0] = x0 + bx
        out[i, 1] = y0 + by
        out[i, 2] = pose[i, 2] + bt
    return out


def match_scans(
    logodds: np.ndarray,
    which: np.ndarray,
    pose: np.ndarray,
    ranges: np.ndarray,
    hit: np.ndarray,
    ray_offsets: np.ndarray,
    origin_xy_m: tuple[float, float],
    resolution_m: float,
    clamp: float,
    n_theta: int = 1,
    theta_step_deg: float = 0.5,
    n_xy: int = 2,
    xy_step_m: float = 0.0125,
    sigma_xy_m: float = 0.02,
    sigma_theta_deg: float = 1.0,
    min_hits: int = 6,
    min_gain: float = 0.1,
) -> np.ndarray:
    """(k, 3) corrected poses of robots ``which (k,)`` (module docstring).

    logodds (B, h, w) float32 maps; pose (k, 3) odometry estimates (x [m], y [m], heading
    [rad]); ranges (k, n) scan [m] (end points: where the ray hit); hit (k, n) bool; ray_offsets
    (n,) [rad] in the robot frame; the map lattice by origin and resolution.
    """
    return _match(
        logodds,
        np.asarray(which, np.int64),
        np.asarray(pose, np.float64),
        np.asarray(ranges, np.float64),
        np.asarray(hit, np.bool_),
        np.asarray(ray_offsets, np.float64),
        float(origin_xy_m[0]),
        float(origin_xy_m[1]),
        1.0 / float(resolution_m),
        float(clamp),
        int(n_theta),
        np.radians(theta_step_deg),
        int(n_xy),
        float(xy_step_m),
        1.0 / sigma_xy_m**2,
        1.0 / np.radians(sigma_theta_deg) ** 2,
        int(min_hits),
        float(min_gain),
    )
