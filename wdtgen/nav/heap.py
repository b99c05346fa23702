"""Binary-heap and octile-cost primitives shared by the numba grid searches (cells are flat
indices ``r * W + c`` of a padded grid).
"""

from __future__ import annotations

import numba as nb
import numpy as np

_SQRT2 = np.sqrt(2.0)


@nb.njit(cache=True, inline="always")
def _octile(r, c, gr, gc):
    dr = abs(r - gr)
    dc = abs(c - gc)
    lo = min(dr, dc)
    hi = max(dr, dc)
    return hi + (_SQRT2 - 1.0) * lo


@nb.njit(cache=True, inline="always")
def _push(heap_k, heap_v, n, key, val):
    i = n
    heap_k[i] = key
    heap_v[i] = val
    while i > 0:
        p = (i - 1) >> 1
        if heap_k[p] <= heap_k[i]:
            break
        heap_k[p], heap_k[i] = heap_k[i], heap_k[p]
        heap_v[p], heap_v[i] = heap_v[i], heap_v[p]
        i = p
    return n + 1


@nb.njit(cache=True, inline="always")
def _pop(heap_k, heap_v, n):
    key = heap_k[0]
    val = heap_v[0]
    n -= 1
    heap_k[0] = heap_k[n]
    heap_v[0] = heap_v[n]
    i = 0
    while True:
        a = 2 * i + 1
        if a >= n:
            break
        b = a + 1
        m = a
        if b < n and heap_k[b] < heap_k[a]:
            m = b
        if heap_k[i] <= heap_k[m]:
            break
        heap_k[m], heap_k[i] = heap_k[i], heap_k[m]
        heap_v[m], heap_v[i] = heap_v[i], heap_v[m]
        i = m
    return key, val, n
