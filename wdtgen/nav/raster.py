"""Numba kernels of the simulator's sensing and mapping, one loop per robot and ray.

* :func:`cast_rays`: the range sensor -- march each ray in ``step`` increments over the
  floorplan until the first non-free sample (the same samples as :class:`~wdtgen.nav.grid.
  DenseRayCaster`, but stopping at the hit instead of sampling the whole range);
* :func:`integrate_scans`: the occupancy update at the estimated pose -- every map cell a ray
  crosses up to half a cell short of its return gets ``-free`` once per scan, the cell of a
  return ``+hit`` once per scan, and so does every cell of the segment joining the returns of two
  neighbouring rays closer than ``gap`` (the surface between them, as in a depth image); all
  touched cells are marked explored. "Once per scan" is kept with a per-robot stamp map.

Both are exact re-implementations of the vectorised numpy versions they replace (the tests
compare them) and keep the hot path free of large temporaries.
"""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True)
def _cast(blocked, W, ox, oy, inv_res, xy, ang, step, n_steps, max_range):
    n = xy.shape[0]
    out = np.empty(n)
    H = blocked.shape[0] // W
    for i in range(n):
        cx = (xy[i, 0] - ox) * inv_res
        cy = (oy - xy[i, 1]) * inv_res
        dx = np.cos(ang[i]) * step * inv_res
        dy = -np.sin(ang[i]) * step * inv_res
        out[i] = max_range
        for k in range(1, n_steps + 1):
            c = int(np.floor(cx + dx * k))
            r = int(np.floor(cy + dy * k))
            if r < 0 or r >= H or c < 0 or c >= W or blocked[r * W + c]:
                out[i] = k * step - 0.5 * step
                break
    return out


def cast_rays(caster, xy: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """(N,) ranges [m] of rays from ``xy (N, 2)`` along ``angles (N,)`` with the padded grid and
    sample spacing of a :class:`~wdtgen.nav.grid.DenseRayCaster`."""
    return _cast(
        caster.blocked,
        caster.W,
        caster.ox,
        caster.oy,
        1.0 / caster.res,
        np.ascontiguousarray(xy, np.float64),
        np.ascontiguousarray(angles, np.float64),
        caster.step_m,
        len(caster.t),
        caster.max_range_m,
    )


@nb.njit(cache=True)
def _mark(lo, ex, stamp, b, r, c, h, w, tag, delta, clamp):
    if r < 0 or r >= h or c < 0 or c >= w or stamp[b, r, c] == tag:
        return
    stamp[b, r, c] = tag
    ex[b, r, c] = True
    v = lo[b, r, c] + delta
    lo[b, r, c] = min(max(v, -clamp), clamp)


@nb.njit(cache=True)
def _integrate(
    lo,
    ex,
    stamp,
    which,
    pose,
    scan,
    hit,
    offsets,
    ox,
    oy,
    res,
    free_step,
    hit_offset,
    lo_free,
    lo_hit,
    clamp,
    gap,
    tags,
):
    h, w = lo.shape[1], lo.shape[2]
    inv = 1.0 / res
    n_rays = offsets.shape[0]
    ends = np.empty((n_rays, 2))
    for i in range(which.shape[0]):
        b = which[i]
        x0, y0, th = pose[i, 0], pose[i, 1], pose[i, 2]
        cx0 = (x0 - ox) * inv + 0.5
        cy0 = (oy - y0) * inv + 0.5
        free_tag = tags[i, 0]
        hit_tag = tags[i, 1]
        # free space along each ray
        for j in range(n_rays):
            a = th + offsets[j]
            ca, sa = np.cos(a), np.sin(a)
            limit = scan[i, j] - 0.5 * res if hit[i, j] else scan[i, j]
            n = int(limit / free_step) + 1 if limit >= 0 else 0
            for k in range(n):
                t = k * free_step
                c = int(np.floor(cx0 + ca * t * inv))
                r = int(np.floor(cy0 - sa * t * inv))
                _mark(lo, ex, stamp, b, r, c, h, w, free_tag, -lo_free, clamp)
            e = scan[i, j] + hit_offset
            ends[j, 0] = cx0 + ca * e * inv
            ends[j, 1] = cy0 - sa * e * inv
        # returns, then the surfaces between neighbouring returns (after the free space, so a
        # return is never carved by a neighbouring ray of the same scan)
        for j in range(n_rays):
            if hit[i, j]:
                r, c = int(np.floor(ends[j, 1])), int(np.floor(ends[j, 0]))
                _mark(lo, ex, stamp, b, r, c, h, w, hit_tag, lo_hit, clamp)
        if gap > 0:
            for j in range(n_rays - 1):
                if not (hit[i, j] and hit[i, j + 1]):
                    continue
                dc = ends[j + 1, 0] - ends[j, 0]
                dr = ends[j + 1, 1] - ends[j, 1]
                length = np.sqrt(dc * dc + dr * dr) * res
                if length > gap:
                    continue
                n = int(np.ceil(length / (0.5 * res))) + 1
                for k in range(1, n):
                    f = k / n
                    r = int(np.floor(ends[j, 1] + dr * f))
                    c = int(np.floor(ends[j, 0] + dc * f))
                    _mark(lo, ex, stamp, b, r, c, h, w, hit_tag, lo_hit, clamp)


def integrate_scans(
    logodds: np.ndarray,
    explored: np.ndarray,
    stamp: np.ndarray,
    which: np.ndarray,
    pose: np.ndarray,
    scan: np.ndarray,
    hit: np.ndarray,
    offsets: np.ndarray,
    origin_xy_m: tuple[float, float],
    resolution_m: float,
    hit_offset_m: float,
    logodds_free: float,
    logodds_hit: float,
    logodds_clamp: float,
    surface_gap_m: float,
    tags: np.ndarray,
) -> None:
    """In-place occupancy update of robots ``which`` (module docstring). ``stamp (B, h, w)``
    int64 remembers the last scan that touched a cell; ``tags (k, 2)`` are this scan's unique
    free / hit stamps per robot."""
    _integrate(
        logodds,
        explored,
        stamp,
        np.asarray(which, np.int64),
        np.ascontiguousarray(pose, np.float64),
        np.ascontiguousarray(scan, np.float64),
        np.ascontiguousarray(hit, np.bool_),
        np.ascontiguousarray(offsets, np.float64),
        float(origin_xy_m[0]),
        float(origin_xy_m[1]),
        float(resolution_m),
        0.5 * float(resolution_m),
        float(hit_offset_m),
        float(logodds_free),
        float(logodds_hit),
        float(logodds_clamp),
        float(surface_gap_m),
        np.ascontiguousarray(tags, np.int64),
    )
