"""Numba builders of the horizontal Embree occlusion rays of
:class:`wdtgen.trace.geometry.WallRays` (the NumPy arithmetic they replace, operation by
operation, so the rays are bit for bit the same)."""

from __future__ import annotations

import math

import numba as nb
import numpy as np


@nb.njit(cache=True, inline="always")
def _put_ray(o, dd, dists, live, k, i, px, py, qx, qy, canonical, eps, z):
    """Write the ray of segment ``i`` (``p -> q``) into row ``k`` when ``dist > 2 eps``; returns
    the next free row. The NumPy arithmetic it replaces, operation by operation (swap to the
    smaller end, hypot, unit direction, origin ``p + eps d``, length ``dist - 2 eps``)."""
    if canonical and ((qx < px) or ((qx == px) and (qy < py))):
        px, py, qx, qy = qx, qy, px, py
    vx, vy = qx - px, qy - py
    dist = math.hypot(vx, vy)
    if dist > 2.0 * eps:
        dx, dy = vx / dist, vy / dist
        o[k, 0] = px + eps * dx
        o[k, 1] = py + eps * dy
        o[k, 2] = z
        dd[k, 0] = dx
        dd[k, 1] = dy
        dists[k] = dist - 2.0 * eps
        live[k] = i
        k += 1
    return k


@nb.njit(cache=True)
def _ray_buffers(n):
    """Output buffers of ``n`` occlusion rays: origins, directions (zeroed), lengths (float32)
    and source indices (int64)."""
    return (
        np.empty((n, 3), np.float32),
        np.zeros((n, 3), np.float32),
        np.empty(n, np.float32),
        np.empty(n, np.int64),
    )


@nb.njit(cache=True)
def _segment_rays(p, q, canonical, eps, z):
    """``WallRays.occluded``'s rays (``_put_ray`` per segment, float32 outputs): origins (K, 3),
    directions (K, 3), lengths (K,) float32 and the segment index (K,) of the segments with
    ``dist > 2 eps``."""
    o, dd, dists, live = _ray_buffers(p.shape[0])
    k = _segment_loop(p, q, canonical, eps, z, o, dd, dists, live)
    return o[:k], dd[:k], dists[:k], live[:k]


@nb.njit(cache=True)
def _leg_rays(chain, leg, idx, eps, z):
    """``_segment_rays(chain[idx, leg], chain[idx, leg + 1], True, eps, z)`` read in place (the
    same operations)."""
    o, dd, dists, live = _ray_buffers(idx.shape[0])
    k = _leg_loop(chain, leg, idx, eps, z, o, dd, dists, live)
    return o[:k], dd[:k], dists[:k], live[:k]


# The loops over the rays allocate nothing and are compiled without numba's reference counting
# (``_nrt=False``): inlined into the allocating functions, ``_put_ray``'s four array arguments
# cost eight atomic reference count operations per ray (~40 % of these kernels).


@nb.njit(cache=True, _nrt=False)
def _segment_loop(p, q, canonical, eps, z, o, dd, dists, live):
    k = 0
    for i in range(p.shape[0]):
        k = _put_ray(
            o, dd, dists, live, k, i, p[i, 0], p[i, 1], q[i, 0], q[i, 1], canonical, eps, z
        )
    return k


@nb.njit(cache=True, _nrt=False)
def _leg_loop(chain, leg, idx, eps, z, o, dd, dists, live):
    k = 0
    for i in range(idx.shape[0]):
        r = idx[i]
        px, py = chain[r, leg, 0], chain[r, leg, 1]
        qx, qy = chain[r, leg + 1, 0], chain[r, leg + 1, 1]
        k = _put_ray(o, dd, dists, live, k, i, px, py, qx, qy, True, eps, z)
    return k
