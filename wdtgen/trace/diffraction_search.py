"""The diffraction search kernel (numba; ``diffraction.py`` steps 1-4 link by link): candidates
bounded in groups, walked best first until the link's limit, the kept paths in growable buffers.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .diffraction_bounds import (
    BIN_MIN_HEADS,
    N_BINS,
    SKIP_MARGIN,
    _env,
    _env_suf,
    _limit,
)
from .diffraction_walk import _rx_image, _walk_link
from .kernels import utd_bound_interval, utd_term_bounds


@nb.njit(cache=True)
def _search(
    t_off,
    t_idx,
    h_off3,
    h_plo3,
    h_phi3,
    heap,
    size,
    best,
    range_factor,
    h_nv,
    h_kind,
    h_ident,
    h_xy,
    h_cum,
    h_len,
    h_edge,
    h_ls,
    h_phi,
    h_bound,
    h_ndiff,
    h_walls,
    h_wcos,
    h_clo,
    h_wenv,
    h_smax,
    h_emax,
    t_edge,
    t_end,
    t_nv,
    t_ident,
    t_xy,
    t_cum,
    t_len,
    t_phi,
    t_walls,
    t_wcos,
    tx,
    rx,
    wedge_pos,
    wedge_u0,
    wedge_n,
    wedge_w0,
    wedge_wn,
    wall_n,
    wall_mat,
    coef,
    floor_mat,
    ceil_mat,
    height,
    k,
    max_refl,
    env,
    env_suf,
    env_tm,
    depth,
):
    """Steps 1-4 per link r, best first: every (head, tail of r at the head's edge, vertical
    variant) with at most ``max_refl`` reflections gets an upper bound of its field (step 1, per
    variant: the UTD bound at horizontal incidence times sqrt(c) (single diffraction), the
    reflection envelopes of its walls at the variant's 3D incidence and of its bounces);
    candidates are walked in decreasing bound until the bound falls below the link's limit
    (``_limit``: the K-th strongest power so far, or the strongest times the range factor), and
    a walked path is kept when it can still be among the K strongest (``_push``), with its
    interaction points, kinds, facet codes and directions (step 4, written by the same walk).
    Returns the kept candidates: link, head, tail, variant (int64), gain, length, n_int, points
    (N, depth, 3), kinds (N, depth), codes (N, depth), dirs (N, 2, 3), and counts."""
    n_links = len(t_off) - 1
    cap = 4096
    o_r = np.empty(cap, np.int64)
    o_h = np.empty(cap, np.int64)
    o_t = np.empty(cap, np.int64)
    o_v = np.empty(cap, np.int64)
    o_g = np.empty(cap, np.complex128)
    o_s = np.empty(cap)
    o_n = np.empty(cap, np.int64)
    o_p = np.full((cap, depth, 3), np.nan)
    o_k = np.full((cap, depth), -1, np.int8)
    o_c = np.full((cap, depth), -9, np.int64)
    o_d = np.empty((cap, 2, 3))
    bcap = 4096
    b_val = np.empty(bcap)
    b_h = np.empty(bcap, np.int64)
    b_t = np.empty(bcap, np.int64)
    b_v = np.empty(bcap, np.int64)
    b_idx = np.empty(bcap, np.int64)
    b_j = np.empty(bcap, np.int64)  # join slot of each candidate (the walk's ``jc`` rows)
    j_ok = np.zeros(bcap, np.bool_)
    jc = np.empty((bcap, 2, 18))
    q = h_kind.shape[1] + 1 + t_ident.shape[1] + 2
    vx, vy, vc = np.empty(q), np.empty(q), np.empty(q)
    vk, vi = np.empty(q, np.int64), np.empty(q, np.int64)
    ux, uy, wc = np.empty(q), np.empty(q), np.empty(q)
    pts = np.full((depth, 3), np.nan)
    kinds = np.full(depth, -1, np.int8)
    codes = np.full(depth, -9, np.int64)
    dirs = np.empty((2, 3))
    # |sin| of each head's incidence angle from both faces (the face cosines of step 1 at
    # horizontal propagation), once per head instead of once per join; same expressions.
    h_s0 = np.empty(len(h_phi))
    h_sn = np.empty(len(h_phi))
    for h in range(len(h_phi)):
        pi_ = h_phi[h]
        h_s0[h] = abs(np.sin(pi_))
        h_sn[h] = abs(np.sin(wedge_n[h_edge[h]] * np.pi - pi_))
    cnt = 0
    nc = np.zeros(3, np.int64)  # joins, candidates bounded, walked
    for r in range(n_links):
        # Step 1 (``_bound_link``), the candidate buffers grown until they hold all of link r's.
        lim = _limit(heap, size, best, r, range_factor)
        while True:
            nbuf = _bound_link(
                r, lim, t_off, t_idx, h_off3, h_plo3, h_phi3, h_kind, h_ident, h_len, h_ls, h_phi,
                h_s0, h_sn, h_bound, h_ndiff, h_wcos, h_clo, h_wenv, h_smax, h_emax, t_edge, t_nv,
                t_ident, t_len, t_phi, t_walls, t_wcos, tx, rx, wedge_n, wedge_w0, wedge_wn,
                wall_mat, floor_mat, ceil_mat, height, k, max_refl, env, env_suf, env_tm, b_val,
                b_h, b_t, b_v, b_j, nc,
            )  # fmt: skip
            if nbuf >= 0:
                break
            bcap *= 2
            b_val, b_idx = _grow_f(b_val, bcap), _grow_i(b_idx, bcap)
            b_h, b_t, b_v = _grow_i(b_h, bcap), _grow_i(b_t, bcap), _grow_i(b_v, bcap)
            b_j, j_ok, jc = _grow_i(b_j, bcap), np.zeros(bcap, np.bool_), np.empty((bcap, 2, 18))
        if nbuf == 0:
            continue
        # Steps 2-3 (``_walk_link``), resumed after growing the o_* buffers when they are full.
        left = -1
        while True:
            cnt, left = _walk_link(
                r, nbuf, left, b_val, b_h, b_t, b_v, b_j, b_idx, j_ok, jc, heap, size, best,
                range_factor, h_nv, h_kind, h_ident, h_xy, h_cum, h_len, h_edge, t_end, t_nv,
                t_ident, t_xy, t_cum, t_len, tx, rx, wedge_pos, wedge_u0, wedge_n, wedge_w0,
                wedge_wn, wall_n, wall_mat, coef, floor_mat, ceil_mat, height, k, max_refl, vx, vy,
                vc, vk, vi, ux, uy, wc, pts, kinds, codes, dirs, o_r, o_h, o_t, o_v, o_g, o_s, o_n,
                o_p, o_k, o_c, o_d, cnt, nc,
            )  # fmt: skip
            if left == 0:
                break
            cap *= 2
            o_r, o_h = _grow_i(o_r, cap), _grow_i(o_h, cap)
            o_t, o_v = _grow_i(o_t, cap), _grow_i(o_v, cap)
            o_g, o_s, o_n = _grow_c(o_g, cap), _grow_f(o_s, cap), _grow_i(o_n, cap)
            o_p, o_d = _grow_p(o_p, cap), _grow_p(o_d, cap)
            o_k, o_c = _grow_k(o_k, cap, -1), _grow_k(o_c, cap, -9)
    n_join, n_bound, n_walk = nc[0], nc[1], nc[2]
    counts = np.array([n_join, n_bound, n_walk, cnt], np.int64)
    return (
        o_r[:cnt],
        o_h[:cnt],
        o_t[:cnt],
        o_v[:cnt],
        o_g[:cnt],
        o_s[:cnt],
        o_n[:cnt],
        o_p[:cnt],
        o_k[:cnt],
        o_c[:cnt],
        o_d[:cnt],
        counts,
    )


@nb.njit(cache=True, _nrt=False)
def _bound_link(
    r, lim, t_off, t_idx, h_off3, h_plo3, h_phi3, h_kind, h_ident, h_len, h_ls, h_phi, h_s0, h_sn,
    h_bound, h_ndiff, h_wcos, h_clo, h_wenv, h_smax, h_emax, t_edge, t_nv, t_ident, t_len, t_phi,
    t_walls, t_wcos, tx, rx, wedge_n, wedge_w0, wedge_wn, wall_mat, floor_mat, ceil_mat, height, k,
    max_refl, env, env_suf, env_tm, b_val, b_h, b_t, b_v, b_j, nc,
):  # fmt: skip
    """Step 1 of link r at its limit ``lim``: its candidates above the limit into the buffers
    b_* in the search's order (b_j: the candidate's join slot, shared by the variants of one
    join, so the walk computes a join's trigonometry once). Returns their number, or -1 if the
    buffers are too small (nothing counted then); adds the joins and the candidates bounded to
    nc[0], nc[1].
    Allocates nothing, so it is compiled without numba's reference counting (``_nrt=False``:
    the inlined helpers take arrays, whose atomic increments cost ~10 % of a trace)."""
    zt = tx[2]
    zr = rx[r, 2]
    qh = h_wcos.shape[1]
    n_join = 0
    n_bound = 0
    nbuf = 0
    nj = 0  # joins with a buffered candidate (their slots in b_j)
    # Step 1: bounds of every candidate of link r.
    for ti in range(t_off[r], t_off[r + 1]):
        t = t_idx[ti]
        e = t_edge[t]
        s2 = t_len[t]
        n = wedge_n[e]
        m2 = t_walls[t]
        # Whatever the head: |a| <= 2 bound(head) (the UTD terms sum to at most 2 sqrt(L),
        # against A <= 1 / sqrt(s)) times the tail walls' envelopes at the steepest variant.
        c_lo = s2 / np.sqrt(s2 * s2 + ((max_refl - m2 + 1) * height) ** 2)
        tail_walls = 1.0
        for a in range(t_nv[t]):
            tail_walls *= _env_suf(env_suf, wall_mat[t_ident[t, a]], t_wcos[t, a] * c_lo)
        tail_env = 2.0 * (1.0 + 1e-9) * tail_walls
        inv_s = 1.0 / np.sqrt(s2)
        pd_ = t_phi[t]
        t_s0 = abs(np.sin(pd_))
        t_sn = abs(np.sin(n * np.pi - pd_))
        for hw in range(max_refl - m2 + 1):
            ub = h_emax[e, hw] * tail_env * SKIP_MARGIN
            if ub * ub < lim:
                continue  # no head of (e, hw) is strong enough
            for hb in range(N_BINS):
                g0 = h_off3[e, hw, hb]
                g1 = h_off3[e, hw, hb + 1]
                if g0 == g1:
                    continue
                gb = h_bound[g0] * tail_env
                if gb * gb < lim:
                    continue
                # The same with the head walls' envelopes (``head_wall_bounds``): smax is
                # non-increasing along the bin.
                ub = h_smax[g0] * tail_env * SKIP_MARGIN
                if ub * ub < lim:
                    continue
                # Per unit of head bound, an upper bound of every candidate of the bin:
                # 2 (the UTD terms sum to at most 2 sqrt(L), against A <= 1 / sqrt(s)) or,
                # for a bin of at least BIN_MIN_HEADS heads, A <= 1 / sqrt(s) times the UTD
                # terms over the bin's angles phi_i (``utd_bound_interval``; the range of
                # the bin's heads, ``group_phi_ranges``).
                per = tail_env
                if g1 - g0 >= BIN_MIN_HEADS:
                    ui = inv_s * 0.5 * tail_env
                    ui *= utd_bound_interval(
                        n, k, s2, h_plo3[e, hw, hb], h_phi3[e, hw, hb], t_phi[t]
                    )
                    per = min(per, ui)
                    ub = h_bound[g0] * per
                    if ub * ub < lim:
                        continue
                    ub = h_smax[g0] * per * SKIP_MARGIN
                    if ub * ub < lim:
                        continue
                for h in range(g0, g1):
                    gb = h_bound[h] * per
                    if gb * gb < lim:
                        break  # heads of a bin come by decreasing bound
                    ub = h_smax[h] * per * SKIP_MARGIN
                    if ub * ub < lim:
                        break
                    ub = h_bound[h] * h_wenv[h] * per * SKIP_MARGIN
                    if ub * ub < lim:
                        continue
                    walls = hw + m2

                    rho, ls = h_len[h], h_ls[h]
                    pi_ = h_phi[h]
                    n_join += 1
                    t12, t3, t4 = utd_term_bounds(n, k, ls * s2 / (ls + s2), pi_, pd_)
                    amp = h_bound[h] * np.sqrt(rho / (s2 * (rho + s2)))
                    u1 = amp * (t12 + t3 + t4)
                    if u1 * u1 < lim:
                        continue
                    # Face incidence cosines at horizontal propagation (times c per variant).
                    x0 = 0.5 * (h_s0[h] + t_s0)
                    xn = 0.5 * (h_sn[h] + t_sn)
                    m0, mn = wall_mat[wedge_w0[e]], wall_mat[wedge_wn[e]]
                    # Every variant at once: the envelopes of the faces and walls at the
                    # steepest elevation any variant can have (their suffix envelopes).
                    cj = max(c_lo, h_clo[h])
                    u2 = amp * (
                        t12
                        + _env_suf(env_suf, mn, cj * xn) * t3
                        + _env_suf(env_suf, m0, cj * x0) * t4
                    )
                    u2 *= h_wenv[h] * tail_walls * SKIP_MARGIN
                    if u2 * u2 < lim:
                        continue
                    l2 = rho + s2
                    slot = -1
                    for v in range(1 + 2 * (max_refl - walls)):
                        kb = (v + 1) // 2
                        up = v > 0 and v % 2 == 0
                        dz = _rx_image(zr, kb, up, height) - zt
                        st = np.sqrt(l2 * l2 + dz * dz)
                        c = l2 / st
                        b = amp * (t12 + _env(env, mn, c * xn) * t3 + _env(env, m0, c * x0) * t4)
                        if h_ndiff[h] == 0:
                            b *= np.sqrt(c)
                        for a in range(qh):
                            if h_kind[h, a] == 0:
                                b *= _env(env, wall_mat[h_ident[h, a]], h_wcos[h, a] * c)
                        for a in range(t_nv[t]):
                            b *= _env(env, wall_mat[t_ident[t, a]], t_wcos[t, a] * c)
                        if kb:
                            # Without wall reflections the field stays in the vertical plane
                            # of the ray (vertical TX, soft diffraction): every bounce is TM.
                            eb = env_tm if walls == 0 else env
                            cz = abs(dz) / st
                            n_c = (kb + 1) // 2 if up else kb // 2  # ceiling bounces
                            b *= _env(eb, floor_mat, cz) ** (kb - n_c)
                            b *= _env(eb, ceil_mat, cz) ** n_c
                        n_bound += 1
                        if b * b < lim:
                            continue
                        if nbuf == len(b_val):
                            return -1  # the caller grows the buffers and bounds r again
                        if slot < 0:
                            slot = nj
                            nj += 1
                        b_val[nbuf], b_h[nbuf], b_t[nbuf], b_v[nbuf] = b, h, t, v
                        b_j[nbuf] = slot
                        nbuf += 1
    nc[0] += n_join
    nc[1] += n_bound
    return nbuf


@nb.njit(cache=True)
def by_end(end, n_links):
    """(order, offsets): the stable counting sort of the tails by receiver ``end`` (N,) in
    [0, n_links), the permutation ``np.argsort(end, kind="stable")`` and the start of each
    receiver's run (n_links + 1,), in two passes."""
    off = np.zeros(n_links + 1, np.int64)
    for i in range(len(end)):
        off[end[i] + 1] += 1
    for r in range(n_links):
        off[r + 1] += off[r]
    pos = off[:-1].copy()
    order = np.empty(len(end), np.int64)
    for i in range(len(end)):
        r = end[i]
        order[pos[r]] = i
        pos[r] += 1
    return order, off


@nb.njit(cache=True)
def _grow_i(a, n):
    out = np.empty(n, np.int64)
    out[: len(a)] = a
    return out


@nb.njit(cache=True)
def _grow_f(a, n):
    out = np.empty(n)
    out[: len(a)] = a
    return out


@nb.njit(cache=True)
def _grow_p(a, n):
    out = np.full((n, *a.shape[1:]), np.nan)
    out[: len(a)] = a
    return out


@nb.njit(cache=True)
def _grow_k(a, n, fill):
    out = np.full((n, a.shape[1]), fill, a.dtype)
    out[: len(a)] = a
    return out


@nb.njit(cache=True)
def _grow_c(a, n):
    out = np.empty(n, np.complex128)
    out[: len(a)] = a
    return out
