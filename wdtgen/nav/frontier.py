"""Frontier search (numba): Dijkstra from the robot to the best frontier cell of the estimated
map."""

from __future__ import annotations

import numba as nb
import numpy as np

from .heap import _SQRT2, _pop, _push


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
    n_touched = 0
    heap_k = np.empty(4096)
    heap_v = np.empty(4096, np.int64)
    g[start] = 0.0
    touched[0] = start
    n_touched = 1
    n = _push(heap_k, heap_v, 0, 0.0, start)
    off = np.array([-W - 1, -W, -W + 1, -1, 1, W - 1, W, W + 1], np.int64)
    odr = np.array([-1, -1, -1, 0, 0, 1, 1, 1], np.int64)
    odc = np.array([-1, 0, 1, -1, 1, -1, 0, 1], np.int64)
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
                if n == heap_k.shape[0]:
                    k2 = np.empty(2 * n)
                    v2 = np.empty(2 * n, np.int64)
                    k2[:n] = heap_k
                    v2[:n] = heap_v
                    heap_k, heap_v = k2, v2
                n = _push(heap_k, heap_v, n, cand, nb_)
    target = best if best >= 0 else near
    length = 0
    cur = target
    while cur >= 0:
        length += 1
        cur = parent[cur]
    path = np.empty(length, np.int64)
    cur = target
    for i in range(length - 1, -1, -1):
        path[i] = (cur // W - 1) * (W - 2) + (cur % W - 1)
        cur = parent[cur]
    for j in range(n_touched):
        i = touched[j]
        g[i] = np.inf
        parent[i] = -1
        closed[i] = False
    return target, path
