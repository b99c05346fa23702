"""Bounds of the diffraction search (step 1 of ``diffraction.py``): per-link top-K power heaps and
their limits (``TopK``), the faces' reflection envelopes, incidence-angle bins of the heads.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .chains import Chains
from .geometry import Geometry
from .paths import REFLECTION

#: Heads of an (edge, walls) group are binned by their incidence angle phi_i over the free angle;
#: a bin with at least BIN_MIN_HEADS heads is first bounded as a whole (``utd_bound_interval``).
N_BINS = 16
BIN_MIN_HEADS = 2
#: Relative margin of the search's pre-skip bounds (``head_wall_bounds``) over the per-variant
#: bound they dominate, so that rounding can never skip a candidate the variant bound would keep.
SKIP_MARGIN = 1.0 + 1e-6


@nb.njit(cache=True, inline="always")
def _push(heap, size, best, r, p):
    """Offer power p to link r's min-heap of its K strongest candidate powers so far; keep
    ``best[r]`` the strongest. Returns False if p cannot be among the K strongest."""
    if p > best[r]:
        best[r] = p
    kk = heap.shape[1]
    hp = heap[r]
    n = size[r]
    if n < kk:
        i = n
        size[r] = n + 1
    elif p > hp[0]:
        # Replace the root (the K-th strongest) and sift down.
        i = 0
        while True:
            a = 2 * i + 1
            if a >= kk:
                break
            b = a + 1
            m = b if b < kk and hp[b] < hp[a] else a
            if hp[m] >= p:
                break
            hp[i] = hp[m]
            i = m
        hp[i] = p
        return True
    else:
        return False
    while i > 0:
        par = (i - 1) // 2
        if hp[par] <= p:
            break
        hp[i] = hp[par]
        i = par
    hp[i] = p
    return True


@nb.njit(cache=True, _nrt=False)
def push_all(heap, size, best, link, power):
    """``_push`` for every (link, power) pair, in order (allocates nothing: without numba's
    reference counting, ``_nrt=False``, which would take six atomic operations per pair)."""
    for i in range(len(link)):
        _push(heap, size, best, link[i], power[i])


@nb.njit(cache=True, inline="always")
def _limit(heap, size, best, r, range_factor):
    """Power below which a candidate of link r can no longer be kept: the K-th strongest so
    far (once K are known) or the strongest times the diffraction range factor."""
    lim = best[r] * range_factor
    if size[r] == heap.shape[1] and heap[r, 0] > lim:
        return heap[r, 0]
    return lim


@nb.njit(cache=True, inline="always")
def _env(table, mat, c):
    """Upper bound of max(|r_te|, |r_tm|) of material ``mat`` at incidence cosine c."""
    g = table.shape[1] - 1
    x = min(max(c, 0.0), 1.0) * g
    i = min(int(x), g - 1)
    return max(table[mat, i], table[mat, i + 1])


@nb.njit(cache=True, inline="always")
def _env_suf(table, mat, c):
    """Upper bound of max(|r_te|, |r_tm|) of material ``mat`` at every cosine >= c."""
    g = table.shape[1] - 1
    i = int(min(max(c, 0.0), 1.0) * g)
    return table[mat, i]


def suffix_envelope(env: np.ndarray) -> np.ndarray:
    """``env`` (M, G + 1) -> its running maximum from each grid point to cos = 1."""
    return np.ascontiguousarray(np.maximum.accumulate(env[:, ::-1], axis=1)[:, ::-1])


def reflection_envelope(geom: Geometry, grid: int = 4096, tm_only: bool = False) -> np.ndarray:
    """(M, grid + 1) upper bounds of max(|r_te|, |r_tm|) (``tm_only``: of |r_tm|) per material at
    cos = i / grid: the exact value at the grid point and its neighbours, times 1.01 (the
    coefficients are smooth on this scale; tested against random points)."""
    c = np.linspace(0.0, 1.0, grid + 1)
    out = np.empty((len(geom.mat_nl), grid + 1))
    from .field import material_coefficients as coef

    for m in range(len(geom.mat_nl)):
        r_te, r_tm, _, _ = coef(geom, np.full(c.shape, m), c)
        a = np.abs(r_tm) if tm_only else np.maximum(np.abs(r_te), np.abs(r_tm))
        a = np.maximum(a, np.maximum(np.r_[a[1:], a[-1]], np.r_[a[0], a[:-1]]))
        out[m] = np.minimum(a * 1.01, 1.0)
    return out


class TopK:
    """Per link of a block: the powers of its K strongest candidates so far (min-heaps) and the
    strongest; ``range_factor`` = 10^(-diffraction_range_db / 10) (0 keeps every range).

    A diffracted candidate below its link's limit (``_limit``) can neither be among the K paths
    the link keeps nor be its strongest path, so skipping it leaves the output bitwise unchanged."""

    def __init__(self, n_links: int, k: int, range_db: float | None) -> None:
        self.heap = np.zeros((n_links, k))
        self.size = np.zeros(n_links, np.int64)
        self.best = np.zeros(n_links)
        self.range_factor = 0.0 if range_db is None else 10.0 ** (-range_db / 10.0)

    def offer(self, link: np.ndarray, gain: np.ndarray) -> None:
        push_all(self.heap, self.size, self.best, link.astype(np.int64), np.abs(gain) ** 2)


def head_bins(heads: Chains, geom: Geometry) -> np.ndarray:
    """(H,) int64 bin of each head's incidence angle: N_BINS equal bins over (0, n pi)."""
    frac = heads.phi / (geom.wedge_n[heads.edge] * np.pi)
    return np.clip((frac * N_BINS).astype(np.int64), 0, N_BINS - 1)


def head_keys(heads: Chains, hbin: np.ndarray, max_walls: int) -> np.ndarray:
    """(H,) int64 group key (edge, walls, bin) of each head (the sort order of the search)."""
    return (heads.edge * (max_walls + 1) + np.minimum(heads.n_walls, max_walls)) * N_BINS + hbin


def head_offsets(heads: Chains, hbin: np.ndarray, n_edges: int, max_walls: int) -> np.ndarray:
    """(E, max_walls + 1, N_BINS + 1) int64: heads (sorted by edge, walls, bin) of edge e with w
    walls in bin b are rows ``[off[e, w, b], off[e, w, b + 1])``."""
    key = head_keys(heads, hbin, max_walls)
    grid = (
        np.arange(n_edges)[:, None, None] * (max_walls + 1)
        + np.arange(max_walls + 1)[None, :, None]
    ) * N_BINS + np.arange(N_BINS + 1)[None, None, :]
    return np.searchsorted(key, grid, "left").astype(np.int64)


def head_wall_bounds(
    heads: Chains,
    geom: Geometry,
    key: np.ndarray,
    max_reflections: int,
    env_suf: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Bounds of the head walls' reflections over every vertical variant, for the search's
    pre-skips (heads sorted by their group ``key`` (H,) int64, decreasing bound in a group).

    No variant of a head of 2D length rho with w walls is steeper than c_lo = rho / sqrt(rho^2 +
    ((max_reflections - w + 1) H)^2) (cosine of the elevation; at most max_reflections - w
    bounces, |dz| < (bounces + 1) H, and the path is longer than rho), so each wall's envelope
    at the variant's incidence cosine ``wcos c`` is at most its suffix envelope at ``wcos c_lo``.
    Returns c_lo (H,), wenv (H,) = the product of those suffix envelopes (<= 1), and smax (H,) =
    max of ``bound * wenv`` over the head and the heads after it in its group.
    """
    rho = heads.length
    storeys = (max_reflections - heads.n_walls + 1) * geom.height_m
    c_lo = rho / np.sqrt(rho * rho + storeys * storeys)
    wall = heads.kind == REFLECTION
    g = env_suf.shape[1] - 1
    x = np.where(wall, heads.wcos, 0.0) * c_lo[:, None]
    idx = (np.clip(x, 0.0, 1.0) * g).astype(np.int64)
    mat = geom.wall_mat[np.where(wall, heads.ident, 0)]
    wenv = np.prod(np.where(wall, env_suf[mat, idx], 1.0), axis=1)
    return c_lo, wenv, _group_suffix_max(heads.bound * wenv, key)


@nb.njit(cache=True)
def _group_suffix_max(val, key):
    """(N,) running maximum of ``val`` from each entry to the end of its run of equal ``key``."""
    out = np.empty_like(val)
    for i in range(len(val) - 1, -1, -1):
        if i == len(val) - 1 or key[i + 1] != key[i]:
            out[i] = val[i]
        else:
            out[i] = max(val[i], out[i + 1])
    return out


def group_phi_ranges(
    heads: Chains, key: np.ndarray, n_edges: int, max_walls: int
) -> tuple[np.ndarray, np.ndarray]:
    """(E, max_walls + 1, N_BINS) float64 [rad]: the smallest and largest incidence angle phi_i of
    the heads of each (edge, walls, bin) group (+inf / -inf when empty); the search bounds a
    group's UTD terms over this range, which lies inside the bin."""
    n = n_edges * (max_walls + 1) * N_BINS
    lo, hi = np.full(n, np.inf), np.full(n, -np.inf)
    np.minimum.at(lo, key, heads.phi)
    np.maximum.at(hi, key, heads.phi)
    shape = (n_edges, max_walls + 1, N_BINS)
    return lo.reshape(shape), hi.reshape(shape)
