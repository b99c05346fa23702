"""Bounded path distances (numba): octile Dijkstra from one cell to a set of query cells."""

from __future__ import annotations

import numba as nb
import numpy as np

from .heap import (
    _SQRT2,
    _neighbours,
    _open,
    _pop,
    _push_grow,
)


@nb.njit(cache=True)
def _distances(blocked, W, start, queries, limit, g, closed, touched):
    """Bounded Dijkstra (octile) from ``start``; the distances [cells] of the ``queries`` (inf
    beyond ``limit`` or unreachable). Work arrays are reset before returning."""
    n_touched = 1
    heap_k, heap_v, n = _open(start, 0.0, g, touched)
    off, odr, odc = _neighbours(W)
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
                heap_k, heap_v, n = _push_grow(heap_k, heap_v, n, cand, nb_)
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
