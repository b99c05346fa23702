"""Primitives shared by the numba grid searches (cells are flat indices ``r * W + c`` of a grid
padded by a blocked border, row length ``W``): the binary heap, octile costs, the 8 neighbours,
the path along parent pointers and the reset of the work arrays.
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


@nb.njit(cache=True, inline="always")
def _open(start, key, g, touched):
    """A heap (4096 slots to begin with) holding ``start`` at ``key``; sets ``g[start] = 0`` and
    ``touched[0] = start``. Returns (heap_k, heap_v, n)."""
    heap_k = np.empty(4096)
    heap_v = np.empty(4096, np.int64)
    g[start] = 0.0
    touched[0] = start
    n = _push(heap_k, heap_v, 0, key, start)
    return heap_k, heap_v, n


@nb.njit(cache=True, inline="always")
def _push_grow(heap_k, heap_v, n, key, val):
    """:func:`_push`, doubling the heap arrays first when they are full; returns
    (heap_k, heap_v, n)."""
    if n == heap_k.shape[0]:
        k2 = np.empty(2 * n)
        v2 = np.empty(2 * n, np.int64)
        k2[:n] = heap_k
        v2[:n] = heap_v
        heap_k, heap_v = k2, v2
    n = _push(heap_k, heap_v, n, key, val)
    return heap_k, heap_v, n


@nb.njit(cache=True, inline="always")
def _neighbours(W):
    """Flat offsets of the 8 neighbours (diagonals at 0, 2, 5, 7) and their row / column steps."""
    off = np.array([-W - 1, -W, -W + 1, -1, 1, W - 1, W, W + 1], np.int64)
    odr = np.array([-1, -1, -1, 0, 0, 1, 1, 1], np.int64)
    odc = np.array([-1, 0, 1, -1, 1, -1, 0, 1], np.int64)
    return off, odr, odc


@nb.njit(cache=True, inline="always")
def _unpadded_path(parent, end, W):
    """(n,) int64 path from the search's start to ``end`` along ``parent``, in unpadded flat
    indices (empty when ``end < 0``)."""
    length = 0
    cur = end
    while cur >= 0:
        length += 1
        cur = parent[cur]
    path = np.empty(length, np.int64)
    cur = end
    for i in range(length - 1, -1, -1):
        path[i] = (cur // W - 1) * (W - 2) + (cur % W - 1)
        cur = parent[cur]
    return path


@nb.njit(cache=True, inline="always")
def _reset(touched, n_touched, g, parent, closed):
    """Back to the reset state (g inf, parent -1, closed False) on the touched cells."""
    for j in range(n_touched):
        i = touched[j]
        g[i] = np.inf
        parent[i] = -1
        closed[i] = False
