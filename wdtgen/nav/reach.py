"""Reach along a ray (numba): a bounded Dijkstra from the robot, then the farthest sample of a ray
whose path cost stays within a slope of its distance.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .heap import (
    _SQRT2,
    _neighbours,
    _open,
    _pop,
    _push_grow,
    _reset,
    _unpadded_path,
)


@nb.njit(cache=True)
def _ray_reach(
    blocked,
    penalty,
    W,
    start,
    limit,
    ray,
    ray_t,
    ray_ok,
    slope,
    offset,
    t_min,
    g,
    parent,
    closed,
    touched,
    mark,
):
    """Bounded Dijkstra from ``start`` (costs in cells), then the last sample ``k`` of ``ray``
    (padded flat cells at distances ``ray_t`` [cells] from the start) whose path cost is at most
    ``slope * t + offset`` and ``t >= t_min``; returns (k or -1, path to it in unpadded flat
    cells). The search stops as soon as no later sample can still qualify."""
    n_ray = ray.shape[0]
    bound = np.empty(n_ray)
    for k in range(n_ray):
        bound[k] = slope * ray_t[k] + offset if (ray_ok[k] and ray_t[k] >= t_min) else -1.0
        if bound[k] >= 0:
            mark[ray[k]] = k  # the farthest qualifying sample of each cell
    heap_k, heap_v, n = _open(start, 0.0, g, touched)
    n_touched = 1
    off, odr, odc = _neighbours(W)
    best = -1
    need = limit
    pops = 0
    while n > 0:
        d, cur, n = _pop(heap_k, heap_v, n)
        if closed[cur]:
            continue
        if d > need:
            break
        closed[cur] = True
        pops += 1
        if (pops & 255) == 0:  # the largest bound a later, not yet settled sample still has
            need = -1.0
            for k in range(n_ray - 1, best, -1):
                if bound[k] > need and not closed[ray[k]]:
                    need = bound[k]
            if best >= 0 and need < 0:
                break
        gcur = g[cur]
        for k in range(8):
            nb_ = cur + off[k]
            if blocked[nb_] or closed[nb_]:
                continue
            if k == 0 or k == 2 or k == 5 or k == 7:
                if blocked[cur + odc[k]] and blocked[cur + odr[k] * W]:
                    continue
                cand = gcur + _SQRT2 * (1.0 + penalty[nb_])
            else:
                cand = gcur + 1.0 + penalty[nb_]
            if cand < g[nb_]:
                if g[nb_] == np.inf:
                    touched[n_touched] = nb_
                    n_touched += 1
                g[nb_] = cand
                parent[nb_] = cur
                heap_k, heap_v, n = _push_grow(heap_k, heap_v, n, cand, nb_)
        kk = mark[cur]  # a settled sample that qualifies
        if kk > best and gcur <= bound[kk]:
            best = kk
    for k in range(n_ray):
        mark[ray[k]] = -1
    path = _unpadded_path(parent, ray[best] if best >= 0 else -1, W)
    _reset(touched, n_touched, g, parent, closed)
    return best, path
