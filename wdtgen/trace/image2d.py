"""Exact 2D image method for many receivers at once (numba).

For one wall sequence ``(w_1 .. w_m)`` and the TX at ``p_0``:

1. Images: ``I_0 = TX``, ``I_j`` = mirror of ``I_{j-1}`` across the line of wall ``w_j``. The
   sequence is impossible unless every ``I_{j-1}`` lies strictly in front of ``w_j``.
2. Per receiver X (back-tracking, j = m .. 1): X must lie strictly in front of ``w_j``; the segment
   X -> I_j must cross the line of ``w_j`` strictly between its ends (``0 < lambda < 1``) at a point
   P_j inside the wall segment (containment within ``CONTAINMENT_EPS_M``); then X := P_j.
   The first failing test rejects the receiver, so the last wall acts as a beam pre-filter.
3. Two passes over (sequence, receiver) pairs: count, prefix sum, fill; output sequence-major with
   receivers ascending. Single-threaded on purpose: the pipeline parallelises over processes, and
   numba's OpenMP/workqueue layers are not fork-safe.

Occlusion of the legs is tested afterwards with Embree (``specular.py``).

``solve_sources`` does the same for sequences with one source each (the diffracting edges of
``wedges.py``), with a spatial pre-filter: receivers are binned on a grid and a cell is skipped
when all its corners lie outside the last wall's reflection beam (behind the wall, or outside
one of the two rays from the last image through the wall's ends). The beam is convex, so a
skipped cell holds no valid receiver; the result equals ``solve`` per sequence.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .config import CONTAINMENT_EPS_M, SIDE_EPS_M


def images(
    tx_xy: np.ndarray, seq: np.ndarray, a: np.ndarray, n: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Image sources ``(S, m, 2)`` float64 of ``seq (S, m)`` and (S,) bool "possible at all";
    ``tx_xy`` (2,) one source, or (S, 2) one per sequence."""
    s_count, m = seq.shape
    img = np.empty((s_count, m, 2))
    ok = np.ones(s_count, dtype=bool)
    prev = np.broadcast_to(np.asarray(tx_xy, dtype=np.float64), (s_count, 2))
    for j in range(m):
        w = seq[:, j]
        h = ((prev - a[w]) * n[w]).sum(axis=1)
        ok &= h > SIDE_EPS_M
        cur = prev - 2.0 * h[:, None] * n[w]
        img[:, j] = cur
        prev = cur
    return img, ok


@nb.njit(cache=True, inline="always")
def _backtrack(x0, x1, s, seq, img, a, u, n, length, pts, write):
    """Back-track receiver (x0, x1) through sequence ``s``; fill ``pts (m, 2)`` when ``write``."""
    m = seq.shape[1]
    for jj in range(m):
        j = m - 1 - jj
        w = seq[s, j]
        ax = a[w, 0]
        ay = a[w, 1]
        nx = n[w, 0]
        ny = n[w, 1]
        h = (x0 - ax) * nx + (x1 - ay) * ny
        if h <= SIDE_EPS_M:
            return False
        dx = img[s, j, 0] - x0
        dy = img[s, j, 1] - x1
        den = dx * nx + dy * ny
        if den >= 0.0:
            return False
        lam = -h / den
        if lam <= 0.0 or lam >= 1.0:
            return False
        px = x0 + lam * dx
        py = x1 + lam * dy
        t = (px - ax) * u[w, 0] + (py - ay) * u[w, 1]
        if t < -CONTAINMENT_EPS_M or t > length[w] + CONTAINMENT_EPS_M:
            return False
        if write:
            pts[j, 0] = px
            pts[j, 1] = py
        x0 = px
        x1 = py
    return True


@nb.njit(cache=True)
def _count(seq, img, a, u, n, length, rx):
    counts = np.zeros(seq.shape[0], dtype=np.int64)
    _count_loop(seq, img, a, u, n, length, rx, counts, np.empty((1, 2)))
    return counts


@nb.njit(cache=True)
def _fill(seq, img, a, u, n, length, rx, offsets, out_seq, out_rx, out_pts):
    # (a failed back-track writes into the scratch rows only, never into another slot)
    _fill_loop(seq, img, a, u, n, length, rx, offsets, out_seq, out_rx, out_pts,
               np.empty((seq.shape[1], 2)))  # fmt: skip


# The loops of ``_count`` and ``_fill`` allocate nothing and are compiled without numba's
# reference counting (``_nrt=False``): the inlined ``_backtrack``'s seven array arguments would
# cost 14 atomic operations per (sequence, receiver) pair.


@nb.njit(cache=True, _nrt=False)
def _count_loop(seq, img, a, u, n, length, rx, counts, dummy):
    for s in range(seq.shape[0]):
        c = 0
        for r in range(rx.shape[0]):
            if _backtrack(rx[r, 0], rx[r, 1], s, seq, img, a, u, n, length, dummy, False):
                c += 1
        counts[s] = c


@nb.njit(cache=True, _nrt=False)
def _fill_loop(seq, img, a, u, n, length, rx, offsets, out_seq, out_rx, out_pts, scratch):
    s_count, m = seq.shape
    for s in range(s_count):
        k = offsets[s]
        for r in range(rx.shape[0]):
            if _backtrack(rx[r, 0], rx[r, 1], s, seq, img, a, u, n, length, scratch, True):
                for jj in range(m):
                    out_pts[k, jj, 0] = scratch[jj, 0]
                    out_pts[k, jj, 1] = scratch[jj, 1]
                out_seq[k] = s
                out_rx[k] = r
                k += 1


def solve(
    seq: np.ndarray,
    img: np.ndarray,
    a: np.ndarray,
    u: np.ndarray,
    n: np.ndarray,
    length: np.ndarray,
    rx_xy: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """All geometrically valid (sequence, receiver) pairs of ``seq (S, m)`` for ``rx_xy (L, 2)``.

    Returns seq_index (N,) int64, rx_index (N,) int64, points (N, m, 2) float64 [m] (reflection
    points in path order), sequence-major with receivers ascending.
    """
    m = seq.shape[1]
    rx = np.ascontiguousarray(rx_xy, dtype=np.float64)
    if len(seq) == 0 or len(rx) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, m, 2))
    args = (np.ascontiguousarray(seq, dtype=np.int64), np.ascontiguousarray(img), a, u, n, length)
    counts = _count(*args, rx)
    offsets, out_seq, out_rx, out_pts = _outputs(counts, m)
    total = len(out_seq)
    if total:
        _fill(*args, rx, offsets, out_seq, out_rx, out_pts)
    return out_seq, out_rx, out_pts


def _outputs(counts: np.ndarray, m: int):
    """The fill pass's output arrays for ``counts`` solutions per sequence of ``m`` walls: the
    start offset of each sequence (N,) and (total,) sequence index, (total,) receiver index,
    (total, m, 2) reflection points."""
    offsets = np.zeros(len(counts), dtype=np.int64)
    np.cumsum(counts[:-1], out=offsets[1:])
    total = int(counts.sum())
    return (
        offsets,
        np.empty(total, dtype=np.int64),
        np.empty(total, dtype=np.int64),
        np.empty((total, m, 2)),
    )


#: Receiver grid cell of ``solve_sources`` [m].
CELL_M = 1.0


@nb.njit(cache=True, inline="always")
def _outside(px, py, ox, oy, dx, dy, sgn):
    """Point p strictly on the negative side (times sgn) of the line through o along d."""
    return sgn * (dx * (py - oy) - dy * (px - ox)) < -1e-9


@nb.njit(cache=True, inline="always")
def _cell_hit(s, seq, img, a, u, n, length, x0, y0, x1, y1):
    """False if the rectangle [x0, x1] x [y0, y1] lies outside sequence s's last beam."""
    m = seq.shape[1]
    w = seq[s, m - 1]
    ax, ay = a[w, 0], a[w, 1]
    bx, by = ax + length[w] * u[w, 0], ay + length[w] * u[w, 1]
    ix, iy = img[s, m - 1, 0], img[s, m - 1, 1]
    cxs = (x0, x1, x1, x0)
    cys = (y0, y0, y1, y1)
    # Behind the wall line: (X - a) . n <= 0 for all corners.
    behind = True
    for c in range(4):
        if (cxs[c] - ax) * n[w, 0] + (cys[c] - ay) * n[w, 1] > -1e-9:
            behind = False
    if behind:
        return False
    # Outside the ray I -> A (B's side is inside) and outside the ray I -> B.
    for ox, oy, tx_, ty_ in ((ax, ay, bx, by), (bx, by, ax, ay)):
        dx, dy = ox - ix, oy - iy
        side = dx * (ty_ - iy) - dy * (tx_ - ix)
        sgn = 1.0 if side > 0 else -1.0
        out = True
        for c in range(4):
            if not _outside(cxs[c], cys[c], ix, iy, dx, dy, sgn):
                out = False
        if out:
            return False
    return True


@nb.njit(cache=True, _nrt=False)
def _multi_one(
    s, seq, img, a, u, n, length, rx, cell_start, cell_rx, gx0, gy0, nx, ny, cell,
    out_seq, out_rx, out_pts, k, scratch,
):  # fmt: skip
    """The valid receivers of sequence s (grid-cell order) written from row k; returns the next
    free row (the buffers have room for every receiver). Allocates nothing: compiled without
    reference counting (``_nrt=False``), which would cost ~40 atomic operations per call."""
    for cy in range(ny):
        y0 = gy0 + cy * cell
        for cx in range(nx):
            x0 = gx0 + cx * cell
            ci = cy * nx + cx
            if cell_start[ci] == cell_start[ci + 1]:
                continue
            if not _cell_hit(s, seq, img, a, u, n, length, x0, y0, x0 + cell, y0 + cell):
                continue
            for j in range(cell_start[ci], cell_start[ci + 1]):
                r = cell_rx[j]
                if _backtrack(rx[r, 0], rx[r, 1], s, seq, img, a, u, n, length, scratch, True):
                    for jj in range(scratch.shape[0]):
                        out_pts[k, jj, 0] = scratch[jj, 0]
                        out_pts[k, jj, 1] = scratch[jj, 1]
                    out_seq[k] = s
                    out_rx[k] = r
                    k += 1
    return k


@nb.njit(cache=True)
def _multi(seq, img, a, u, n, length, rx, cell_start, cell_rx, gx0, gy0, nx, ny, cell, cap):
    """Every valid (sequence, receiver) pair in one pass (sequence-major, receivers in grid-cell
    order): (seq index, rx index, points), in buffers of ``cap`` rows grown by doubling
    whenever fewer rows than receivers are left before a sequence."""
    s_count, m = seq.shape
    n_rx = rx.shape[0]
    cap = max(cap, n_rx)
    out_seq = np.empty(cap, np.int64)
    out_rx = np.empty(cap, np.int64)
    out_pts = np.empty((cap, m, 2))
    scratch = np.empty((m, 2))
    k = 0
    for s in range(s_count):
        if cap - k < n_rx:
            cap = max(2 * cap, k + n_rx)
            grown_s = np.empty(cap, np.int64)
            grown_s[:k] = out_seq[:k]
            out_seq = grown_s
            grown_r = np.empty(cap, np.int64)
            grown_r[:k] = out_rx[:k]
            out_rx = grown_r
            grown_p = np.empty((cap, m, 2))
            grown_p[:k] = out_pts[:k]
            out_pts = grown_p
        k = _multi_one(
            s, seq, img, a, u, n, length, rx, cell_start, cell_rx, gx0, gy0, nx, ny, cell,
            out_seq, out_rx, out_pts, k, scratch,
        )  # fmt: skip
    return out_seq[:k], out_rx[:k], out_pts[:k]


def solve_sources(
    seq: np.ndarray,
    img: np.ndarray,
    a: np.ndarray,
    u: np.ndarray,
    n: np.ndarray,
    length: np.ndarray,
    rx_xy: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``solve`` for sequences with their own images ``img (S, m, 2)`` (one source each) and the
    spatial pre-filter of the module docstring. Returns seq_index (N,), rx_index (N,), points
    (N, m, 2), sequence-major; within a sequence receivers in grid-cell order."""
    m = seq.shape[1]
    rx = np.ascontiguousarray(rx_xy, dtype=np.float64)
    if len(seq) == 0 or len(rx) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, m, 2))
    gx0, gy0 = rx[:, 0].min() - 1e-6, rx[:, 1].min() - 1e-6
    nx = int((rx[:, 0].max() - gx0) // CELL_M) + 1
    ny = int((rx[:, 1].max() - gy0) // CELL_M) + 1
    cell_of = ((rx[:, 1] - gy0) // CELL_M).astype(np.int64) * nx + (
        (rx[:, 0] - gx0) // CELL_M
    ).astype(np.int64)
    cell_rx = np.argsort(cell_of, kind="stable").astype(np.int64)
    cell_start = np.searchsorted(cell_of[cell_rx], np.arange(nx * ny + 1)).astype(np.int64)
    args = (
        np.ascontiguousarray(seq, dtype=np.int64),
        np.ascontiguousarray(img),
        a,
        u,
        n,
        length,
        rx,
        cell_start,
        cell_rx,
        gx0,
        gy0,
        nx,
        ny,
        CELL_M,
    )
    out_seq, out_rx, out_pts = _multi(*args, 4 * len(rx) + len(seq))
    return out_seq, out_rx, out_pts
