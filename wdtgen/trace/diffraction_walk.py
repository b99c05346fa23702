"""The field walk of one diffracted path (numba; steps 2-4 of ``diffraction.py``): vertical
variant set-up, reflections in the ``field.jones_gain`` basis, the UTD dyadic at each edge, the
interaction points, kinds and facet codes in path order.
Steps 2-3 of one link over its buffered candidates, best first (``_walk_link``, called by
the search kernel ``diffraction_search._search``).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .coefficients import _E_MJ_PI4
from .diffraction_bounds import _limit, _push
from .field import jones_reflect
from .kernels import table_reflection, wedge_term_from, wedge_trig

# ``_setup`` and ``_walk`` allocate nothing and are compiled without numba's reference counting
# (``_nrt=False``): called once per walked candidate with ~20 arrays each, the atomic
# increments and decrements of their references took ~15 % of a Bowlus trace. Both are inlined
# into ``_walk_link`` (``inline="always"``, numba IR): as calls, pushing the ~300 words of their
# array arguments took ~10 % of the search.

#: Facet code of a diffraction vertex in per-interaction code arrays (walls >= 0, -1 floor,
#: -2 ceiling); the walk writes it.
EDGE_CODE = -9


@nb.njit(cache=True, inline="always")
def _ccw(ux, uy, dx, dy):
    a = np.arctan2(ux * dy - uy * dx, ux * dx + uy * dy)
    return a + 2.0 * np.pi if a < 0.0 else a


@nb.njit(cache=True, _nrt=False, inline="always")
def _setup(
    h,
    t,
    h_nv,
    h_kind,
    h_ident,
    h_xy,
    h_cum,
    h_len,
    h_edge,
    t_end,
    t_nv,
    t_ident,
    t_xy,
    t_cum,
    t_len,
    tx,
    rx,
    wedge_pos,
    wall_n,
    vx,
    vy,
    vc,
    vk,
    vi,
    ux,
    uy,
    wc,
):
    """The 2D polyline of join (h, t): points 0 (TX) .. nv + 1 (RX) in vx, vy, their arclength
    vc, kinds vk (0 wall, 1 edge) and ids vi of the vertices 1..nv, unit segment directions
    ux, uy (nv + 1,) and the 2D incidence cosine wc of each wall vertex.
    Returns (nv, walls, 2D length)."""
    nv = h_nv[h] + 1 + t_nv[t]
    r = t_end[t]
    vx[0], vy[0], vc[0] = tx[0], tx[1], 0.0
    j = 1
    n_walls = 0
    for a in range(h_nv[h]):
        vx[j], vy[j], vc[j] = h_xy[h, a, 0], h_xy[h, a, 1], h_cum[h, a]
        vk[j] = 0 if h_kind[h, a] == 0 else 1
        vi[j] = h_ident[h, a]
        if vk[j] == 0:
            n_walls += 1
        j += 1
    e = h_edge[h]
    vx[j], vy[j], vc[j], vk[j], vi[j] = wedge_pos[e, 0], wedge_pos[e, 1], h_len[h], 1, e
    j += 1
    for a in range(t_nv[t]):
        vx[j], vy[j], vc[j] = t_xy[t, a, 0], t_xy[t, a, 1], h_len[h] + t_cum[t, a]
        vk[j], vi[j] = 0, t_ident[t, a]
        n_walls += 1
        j += 1
    l2 = h_len[h] + t_len[t]
    vx[j], vy[j], vc[j] = rx[r, 0], rx[r, 1], l2
    for a in range(nv + 1):
        ddx, ddy = vx[a + 1] - vx[a], vy[a + 1] - vy[a]
        nn = np.sqrt(ddx * ddx + ddy * ddy)
        ux[a], uy[a] = ddx / nn, ddy / nn
    for a in range(1, nv + 1):
        if vk[a] == 0:
            w = vi[a]
            wc[a] = abs(ux[a - 1] * wall_n[w, 0] + uy[a - 1] * wall_n[w, 1])
    return nv, n_walls, l2


@nb.njit(cache=True, inline="always")
def _rx_image(zr, kb, up, height):
    if kb == 0:
        return zr
    if up:
        return kb * height + zr if kb % 2 == 0 else (kb + 1) * height - zr
    return -kb * height + zr if kb % 2 == 0 else -(kb - 1) * height - zr


@nb.njit(cache=True, _nrt=False, inline="always")
def _walk(
    v,
    nv,
    spare,
    l2,
    vx,
    vy,
    vc,
    vk,
    vi,
    ux,
    uy,
    zt,
    zr,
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
    pts,
    kinds,
    codes,
    dirs,
    jrow,
    cached,
):
    """Steps 2-4 for vertical variant v (kb = (v + 1) // 2 bounces, ceiling first if v is even
    and > 0) of a join set up by ``_setup``. Returns (gain complex128, unfolded length [m],
    interactions) and fills pts (q, 3), kinds (q,), codes (q,) in path order and dirs (2, 3) =
    departure, arrival-from. ``spare``: max_reflections minus the join's walls. ``jrow`` (D, 18):
    per edge of the join (the first D), its variant-independent trigonometry (``wedge_trig`` of
    the four terms, the sums of |sin| of the face angles), read if ``cached``, else computed and
    written. Inlined into ``_walk_link`` (at most 30 arguments: more would be passed as a
    tuple, which numba cannot inline)."""
    kb = (v + 1) // 2
    up = v > 0 and v % 2 == 0
    dz = _rx_image(zr, kb, up, height) - zt
    s_tot = np.sqrt(l2 * l2 + dz * dz)
    c = l2 / s_tot
    sz = dz / s_tot
    shadow = kb >= spare
    dx, dy, dd = c * ux[0], c * uy[0], sz
    dirs[0, 0], dirs[0, 1], dirs[0, 2] = dx, dy, dd
    hh = np.sqrt(max(1.0 - sz * sz, 0.0))
    e0, e1, e2 = -sz * dx / hh + 0j, -sz * dy / hh + 0j, hh + 0j
    amp = 1.0
    first = True
    prev_c = 0.0
    seg = 0
    vz = sz
    iv = 1  # next vertex
    ib = 0  # next bounce
    q = 0
    de = 0  # next edge
    while iv <= nv or ib < kb:
        s_b = np.inf
        if ib < kb:
            hgt = (ib + 1) * height if up else -ib * height
            s_b = l2 * (hgt - zt) / dz
        if iv <= nv and vc[iv] <= s_b:
            # A wall or an edge at vertex iv.
            seg += 1
            ox, oy, oz = c * ux[seg], c * uy[seg], vz
            if vk[iv] == 0:
                w = vi[iv]
                nx, ny = wall_n[w, 0], wall_n[w, 1]
                cos = abs(dx * nx + dy * ny)
                r_s, r_p = table_reflection(coef, wall_mat[w], cos)
                e0, e1, e2 = jones_reflect(
                    e0, e1, e2, dx, dy, dd, nx, ny, 0.0, ox, oy, oz, r_s, r_p
                )
                code = w
            else:
                ed = vi[iv]
                n = wedge_n[ed]
                if not (cached and de < jrow.shape[0]):
                    # The angles and their trigonometry depend on the 2D chain only.
                    phi_i = _ccw(wedge_u0[ed, 0], wedge_u0[ed, 1], -ux[seg - 1], -uy[seg - 1])
                    phi_d = _ccw(wedge_u0[ed, 0], wedge_u0[ed, 1], ux[seg], uy[seg])
                    bm, bp = phi_d - phi_i, phi_d + phi_i
                    a0, a1, a2, a3 = wedge_trig(bm, 1, n)
                    b0, b1, b2, b3 = wedge_trig(bm, -1, n)
                    c0, c1, c2, c3 = wedge_trig(bp, 1, n)
                    f0, f1, f2, f3 = wedge_trig(bp, -1, n)
                    s0 = abs(np.sin(phi_i)) + abs(np.sin(phi_d))
                    sn_ = abs(np.sin(n * np.pi - phi_i)) + abs(np.sin(n * np.pi - phi_d))
                    if de < jrow.shape[0]:
                        w = jrow[de]
                        w[0], w[1], w[2], w[3] = a0, a1, a2, a3
                        w[4], w[5], w[6], w[7] = b0, b1, b2, b3
                        w[8], w[9], w[10], w[11] = c0, c1, c2, c3
                        w[12], w[13], w[14], w[15] = f0, f1, f2, f3
                        w[16], w[17] = s0, sn_
                else:
                    w = jrow[de]
                    a0, a1, a2, a3 = w[0], w[1], w[2], w[3]
                    b0, b1, b2, b3 = w[4], w[5], w[6], w[7]
                    c0, c1, c2, c3 = w[8], w[9], w[10], w[11]
                    f0, f1, f2, f3 = w[12], w[13], w[14], w[15]
                    s0, sn_ = w[16], w[17]
                de += 1
                nxt = l2
                for b in range(iv + 1, nv + 1):
                    if vk[b] == 1:
                        nxt = vc[b]
                        break
                big_s = vc[iv] / c
                ls = (vc[iv] - prev_c) / c
                sn = (nxt - vc[iv]) / c
                if first:
                    amp = amp / (2.0 * k * big_s)
                    first = False
                amp = amp * np.sqrt(big_s / (sn * (big_s + sn)))
                two_kl = 2.0 * k * ls * sn * c * c / (ls + sn)
                d1 = wedge_term_from(a0, a1, a2, a3, two_kl, False)
                d2 = wedge_term_from(b0, b1, b2, b3, two_kl, False)
                d3 = wedge_term_from(c0, c1, c2, c3, two_kl, shadow)
                d4 = wedge_term_from(f0, f1, f2, f3, two_kl, shadow)
                pref = -_E_MJ_PI4 / (2.0 * n * np.sqrt(2.0 * np.pi * k) * c)
                cos0 = c * 0.5 * s0
                cosn = c * 0.5 * sn_
                r0_te, r0_tm = table_reflection(coef, wall_mat[wedge_w0[ed]], cos0)
                rn_te, rn_tm = table_reflection(coef, wall_mat[wedge_wn[ed]], cosn)
                d_s = pref * (d1 + d2 + rn_te * d3 + r0_te * d4)
                d_h = pref * (d1 + d2 + rn_tm * d3 + r0_tm * d4)
                # Edge-fixed bases: phi' = -(z x d)/|z x d|, beta0' = phi' x d; phi = (z x o)/|.|,
                # beta0 = phi x o.
                hi = np.sqrt(dx * dx + dy * dy)
                fpx, fpy = dy / hi, -dx / hi
                bpx, bpy, bpz = fpy * dd, -fpx * dd, fpx * dy - fpy * dx
                ho = np.sqrt(ox * ox + oy * oy)
                fx, fy = -oy / ho, ox / ho
                bx, by, bz = fy * oz, -fx * oz, fx * oy - fy * ox
                a_b = (e0 * bpx + e1 * bpy + e2 * bpz) * d_s
                a_f = (e0 * fpx + e1 * fpy) * d_h
                e0, e1, e2 = -a_b * bx - a_f * fx, -a_b * by - a_f * fy, -a_b * bz
                prev_c = vc[iv]
                code = -9
            zz = zt + dz * vc[iv] / l2
            zz = zz % (2.0 * height)
            if zz > height:
                zz = 2.0 * height - zz
            pts[q, 0], pts[q, 1], pts[q, 2] = vx[iv], vy[iv], zz
            kinds[q] = 0 if vk[iv] == 0 else 1
            codes[q] = code
            iv += 1
        else:
            # Floor (even crossings) or ceiling bounce ib.
            floor = ((ib + 1) % 2 == 0) if up else (ib % 2 == 0)
            ox, oy, oz = dx, dy, -dd
            nz = 1.0 if floor else -1.0
            mat = floor_mat if floor else ceil_mat
            r_s, r_p = table_reflection(coef, mat, abs(dd))
            e0, e1, e2 = jones_reflect(e0, e1, e2, dx, dy, dd, 0.0, 0.0, nz, ox, oy, oz, r_s, r_p)
            vz = -vz
            f = (s_b - vc[seg]) / (vc[seg + 1] - vc[seg])
            pts[q, 0] = vx[seg] + f * (vx[seg + 1] - vx[seg])
            pts[q, 1] = vy[seg] + f * (vy[seg + 1] - vy[seg])
            pts[q, 2] = 0.0 if floor else height
            kinds[q] = 0
            codes[q] = -1 if floor else -2
            ib += 1
        dx, dy, dd = ox, oy, oz
        q += 1
    hh = np.sqrt(max(1.0 - dd * dd, 0.0))
    proj = e0 * (-dd * dx / hh) + e1 * (-dd * dy / hh) + e2 * hh
    dirs[1, 0], dirs[1, 1], dirs[1, 2] = -dx, -dy, -dd
    gain = amp * np.exp(-1j * k * s_tot) * proj
    return gain, s_tot, q


@nb.njit(cache=True, _nrt=False)
def _walk_link(
    r, nbuf, left, b_val, b_h, b_t, b_v, b_j, b_idx, j_ok, jc, heap, size, best, range_factor, h_nv,
    h_kind, h_ident, h_xy, h_cum, h_len, h_edge, t_end, t_nv, t_ident, t_xy, t_cum, t_len, tx, rx,
    wedge_pos, wedge_u0, wedge_n, wedge_w0, wedge_wn, wall_n, wall_mat, coef, floor_mat, ceil_mat,
    height, k, max_refl, vx, vy, vc, vk, vi, ux, uy, wc, pts, kinds, codes, dirs, o_r, o_h, o_t,
    o_v, o_g, o_s, o_n, o_p, o_k, o_c, o_d, cnt, nc,
):  # fmt: skip
    """Steps 2-3 of link r over its ``nbuf`` buffered candidates (``left`` < 0: start; else
    resume with the ``left`` candidates still in the heap ``b_idx``; b_j: each candidate's join
    slot, j_ok: whether the join's ``jc`` row is filled): the kept paths written
    from row ``cnt`` of the o_* buffers. Returns (next free row, 0) when the link is done, or
    (row, candidates left) when the buffers are full; adds the walks to nc[2]. Allocates
    nothing (``_nrt=False``, as ``_bound_link``)."""
    zt = tx[2]
    zr = rx[r, 2]
    n_walk = 0
    # Steps 2-3, best first: pop the candidates from a max-heap of their bounds (ties: the
    # lower buffer index first), until the bound falls below the limit.
    if left < 0:  # a fresh link: heapify its buffer
        for a in range(nbuf):
            b_idx[a] = a
            j_ok[a] = False
        for a in range(nbuf // 2 - 1, -1, -1):
            _sift(b_val, b_idx, a, nbuf)
        left = nbuf
    while left > 0:
        if cnt == len(o_r):
            nc[2] += n_walk
            return cnt, left  # no room: the caller grows the o_* buffers and resumes
        i = b_idx[0]
        b = b_val[i]
        left -= 1
        b_idx[0] = b_idx[left]
        _sift(b_val, b_idx, 0, left)
        if b * b < _limit(heap, size, best, r, range_factor):
            break
        h, t, v, j = b_h[i], b_t[i], b_v[i], b_j[i]
        nv, n_walls, l2 = _setup(
            h,
            t,
            h_nv,
            h_kind,
            h_ident,
            h_xy,
            h_cum,
            h_len,
            h_edge,
            t_end,
            t_nv,
            t_ident,
            t_xy,
            t_cum,
            t_len,
            tx,
            rx,
            wedge_pos,
            wall_n,
            vx,
            vy,
            vc,
            vk,
            vi,
            ux,
            uy,
            wc,
        )
        n_walk += 1
        g, sl, nq = _walk(
            v,
            nv,
            max_refl - n_walls,
            l2,
            vx,
            vy,
            vc,
            vk,
            vi,
            ux,
            uy,
            zt,
            zr,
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
            pts,
            kinds,
            codes,
            dirs,
            jc[j],
            j_ok[j],
        )
        j_ok[j] = True
        p = g.real * g.real + g.imag * g.imag
        if p < best[r] * range_factor or not _push(heap, size, best, r, p):
            continue
        o_r[cnt], o_h[cnt], o_t[cnt], o_v[cnt] = r, h, t, v
        o_g[cnt], o_s[cnt], o_n[cnt] = g, sl, nq
        for a in range(nq):
            o_p[cnt, a, 0], o_p[cnt, a, 1], o_p[cnt, a, 2] = pts[a, 0], pts[a, 1], pts[a, 2]
            o_k[cnt, a] = kinds[a]
            o_c[cnt, a] = codes[a]
        for a in range(2):
            o_d[cnt, a, 0], o_d[cnt, a, 1], o_d[cnt, a, 2] = dirs[a, 0], dirs[a, 1], dirs[a, 2]
        cnt += 1
    nc[2] += n_walk
    return cnt, 0


@nb.njit(cache=True, inline="always")
def _sift(val, idx, i, n):
    """Sift entry i of the max-heap ``idx[:n]`` (keys val[idx], ties: smaller idx first) down.
    The entry moves down a hole (each larger child moved up), which leaves the array exactly as
    swapping would; the larger child is picked with selects rather than branches."""
    x = idx[i]
    vx = val[x]
    while True:
        a = 2 * i + 1
        if a >= n:
            break
        m = a
        im = idx[a]
        vm = val[im]
        b = a + 1
        if b < n:
            ib = idx[b]
            vb = val[ib]
            pick = (vb > vm) | ((vb == vm) & (ib < im))
            m = b if pick else m
            im = ib if pick else im
            vm = vb if pick else vm
        if vx > vm or (vx == vm and x < im):
            break
        idx[i] = im
        i = m
    idx[i] = x
