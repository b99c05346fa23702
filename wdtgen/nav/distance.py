"""Bounded path distances (numba): octile Dijkstra from one cell to a set of query cells."""

from __future__ import annotations

import numba as nb
import numpy as np

from .heap import _SQRT2, _pop, _push


@nb.njit(cache=True)
def _distances(blocked, W, start, queries, limit, g, closed, touched):
    """Bounded Dijkstra (octile) from ``start``; the distances [cells] of the ``queries`` (inf
    beyond ``limit`` or unreachable). Work arrays are reset before returning."""
    n_touched = 1
    heap_k = np.empty(4096)
    heap_v = np.empty(4096, np.int64)
    g[start] = 0.0
    touched[0] = start
    n = _push(heap_k, heap_v, 0, 0.0, start)
    off = np.array([-W - 1, -W, -W + 1, -1, 1, W - 1, W, W + 1], np.int64)
    odr = np.array([-1, -1, -1, 0, 0, 1, 1, 1], np.int64)
    odc = np.array([-1, 0, 1, -1, 1, -1, 0, 1], np.int64)
    while n > 0:
        d, cur, n = _pop(heap_k, heap_v, n)
        if closed[cur]:
            continue
        if d > limit:
            break
        closed[cur] = True
        for k in range(8):
            nb_ = cur + off[k]
            if blocked[nb_] or closed[nb_]:
                continue
            if k == 0 or k == 2 or k == 5 or k == 7:
                if blocked[cur + odc[k]] and blocked[cur + odr[k] * W]:
                    continue
                cand = d + _SQRT2
            else:
                cand = d + 1.0
            if cand < g[nb_]:
                if g[nb_] == np.inf:
                    touched[n_touched] = nb_
                    n_touched += 1
                g[nb_] = cand
                if n == heap_k.shape[0]:
                    k2 = np.empty(2 * n)
                    v2 = np.empty(2 * n, np.int64)
                    k2[:n] = heap_k
                    v2[:n] = heap_v
                    heap_k, heap_v = k2, v2
                n = _push(heap_k, heap_v, n, cand, nb_)
    out = np.full(queries.shape[0], np.inf)
    for i in range(queries.shape[0]):
        q = queries[i]
        if closed[q]:
            out[i] = g[q]
    for j in range(n_touched):
        i = touched[j]
        g[i] = np.inf
        closed[i] = False
    return out
