"""Frontier search (numba): Dijkstra from the robot to the best frontier cell of the estimated
map."""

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
def _frontier_search(
    blocked,
    W,
    start,
    frontier,
    res,
    prefer,
    weight,
    min_dist,
    use_prefer,
    g,
    parent,
    closed,
    touched,
):
    """Dijkstra from ``start`` on the padded flat grid; returns (best frontier cell or -1, path)."""
    heap_k, heap_v, n = _open(start, 0.0, g, touched)
    n_touched = 1
    off, odr, odc = _neighbours(W)
    sr, sc = start // W, start % W
    best, best_cost = -1, np.inf  # among frontiers at least min_dist away
    near, near_cost = -1, np.inf  # the closest frontier (used only when no far one exists)
    while n > 0:
        d, cur, n = _pop(heap_k, heap_v, n)
        if closed[cur]:
            continue
        closed[cur] = True
        dm = d * res
        if dm > best_cost:
            break  # every later frontier costs at least its distance
        if frontier[cur]:
            cost = dm
            if use_prefer:
                ang = np.arctan2(-(cur // W - sr), cur % W - sc)
                cost += weight * 0.5 * (1.0 - np.cos(ang - prefer))
            if dm >= min_dist:
                if cost < best_cost:
                    best, best_cost = cur, cost
            elif cost < near_cost:
                near, near_cost = cur, cost
        gcur = g[cur]
        for k in range(8):
            nb_ = cur + off[k]
            if blocked[nb_] or closed[nb_]:
                continue
            if k == 0 or k == 2 or k == 5 or k == 7:
                if blocked[cur + odc[k]] and blocked[cur + odr[k] * W]:
                    continue
                cand = gcur + _SQRT2
            else:
                cand = gcur + 1.0
            if cand < g[nb_]:
                if g[nb_] == np.inf:
                    touched[n_touched] = nb_
                    n_touched += 1
                g[nb_] = cand
                parent[nb_] = cur
                heap_k, heap_v, n = _push_grow(heap_k, heap_v, n, cand, nb_)
    target = best if best >= 0 else near
    path = _unpadded_path(parent, target, W)
    _reset(touched, n_touched, g, parent, closed)
    return target, path
