"""Diffracted paths: one (or two) UTD edge diffractions anywhere in a chain of reflections.

A diffracted path is a head (2D chain TX -> walls [-> edge -> walls] -> edge) joined to a tail
(2D chain edge -> walls -> RX) at a vertical edge (``wedges.py``), with ``k`` floor/ceiling
bounces, walls + k <= ``max_reflections``. Per block of receivers, link by link (``_search``):

1. Candidates and their bounds: every (head, tail of this receiver at the head's edge, vertical
   variant) gets an upper bound of its field amplitude: the UTD term bounds at horizontal
   incidence (``kernels.utd_term_bounds``, |R| bounded by the faces' reflection envelopes), the
   chain's spreading, the reflection envelopes of its walls at the variant's 3D incidence and of
   its floor/ceiling bounces, times sqrt(c) for one diffraction (more inclined variants are never
   stronger; docs/tracer.md). Heads are sorted by (edge, walls, incidence-angle bin, decreasing
   bound), so whole groups are skipped at once: by ``2 bound(head)`` (the diffracted field is at
   most twice the incident one) and by an interval UTD bound over a bin's angles
   (``kernels.utd_bound_interval``).
   Candidates are then walked best first (a max-heap of their bounds) until the bound falls below
   the link's limit (``_limit``): the ``max_paths``-th strongest power found so far (per-link
   min-heaps, specular paths first) or the strongest times ``diffraction_range_db``. A skipped
   candidate can neither be kept nor be the link's strongest path, so the output equals that of
   evaluating every candidate (bitwise).
2. Vertical variants: k = 0 .. max_reflections - walls floor/ceiling bounces, floor-first and
   ceiling-first, unfolded exactly like specular paths: the path is a straight line in the
   unfolded (s, z) plane from the TX height to the RX image height, so every diffraction point
   sits at the height of that line (the Fermat / Keller-cone root of each edge, in closed form in
   2.5D: equal elevation before and after a vertical edge) and each bounce at its arclength.
3. Field (``_walk``, numba), in path order: the TX radiates the vertical polarisation of the
   departure direction; wall, floor and ceiling reflections apply the material's TE / TM
   coefficients in the basis of ``field.jones_gain``; an edge applies the UTD dyadic
   ``-beta0' beta0 D_s - phi' phi D_h`` (Kouyoumjian-Pathak, lossy faces by the reciprocal
   Luebbers heuristic with the face wall's own reflection coefficient, so the reflection
   boundary matches the reflected ray exactly) with the distance parameter and spreading of the
   whole chain: amplitude ``1/(2k s'_1) prod_i A_i``, ``A_i = sqrt(rho_i / (s_i (rho_i + s_i)))``
   with rho_i the unfolded length from the TX to edge i and s_i the length to the next edge or
   the RX, ``L_i = l_i s_i sin^2(beta0) / (l_i + s_i)`` with l_i the length since the previous
   edge (or the TX); reflections on planar facets leave the ray tube unchanged. Reflection-
   boundary terms of a path whose reflected companion would exceed ``max_reflections`` use the
   shadow branch (``kernels`` docstring), keeping the total field continuous. The RX projects on
   its vertical polarisation.
4. The same walk writes the kept paths' interaction points (walls, edges at the Keller height,
   floor/ceiling bounces), kinds and facet codes in path order, departure and arrival directions.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .assemble import Detail, PathGroup
from .checks import check_reflection_paths
from .geometry import Geometry
from .kernels import table_reflection, utd_bound_interval, utd_term_bounds, wedge_term
from .wedges import Chains

_E_MJ_PI4 = np.exp(-0.25j * np.pi)
#: Heads of an (edge, walls) group are binned by their incidence angle phi_i over the free angle;
#: a bin with at least BIN_MIN_HEADS heads is first bounded as a whole (``utd_bound_interval``).
N_BINS = 16
BIN_MIN_HEADS = 4
#: Facet code of a diffraction vertex in per-interaction code arrays (walls >= 0, -1 floor,
#: -2 ceiling); the walk writes it.
EDGE_CODE = -9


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


@nb.njit(cache=True)
def push_all(heap, size, best, link, power):
    """``_push`` for every (link, power) pair, in order."""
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


@nb.njit(cache=True)
def limits(heap, size, best, range_factor):
    out = np.empty(len(best))
    for r in range(len(best)):
        out[r] = _limit(heap, size, best, r, range_factor)
    return out


@nb.njit(cache=True, inline="always")
def _ccw(ux, uy, dx, dy):
    a = np.arctan2(ux * dy - uy * dx, ux * dx + uy * dy)
    return a + 2.0 * np.pi if a < 0.0 else a


@nb.njit(cache=True, inline="always")
def _reflect(e0, e1, e2, dx, dy, dz, nx, ny, nz, ox, oy, oz, r_s, r_p):
    """Jones update of the field (e0, e1, e2) at a facet of normal n, direction d -> o, TE/TM
    coefficients r_s, r_p (the basis of ``field.jones_gain``). Returns the new field."""
    sx, sy, sz = dy * nz - dz * ny, dz * nx - dx * nz, dx * ny - dy * nx
    sn = np.sqrt(sx * sx + sy * sy + sz * sz)
    if sn < 1e-12:
        h = np.sqrt(max(1.0 - dz * dz, 0.0))
        if h > 1e-12:
            vx, vy, vz = -dz * dx / h, -dz * dy / h, h
        else:
            vx, vy, vz = 1.0, 0.0, 0.0
        sx, sy, sz = dy * vz - dz * vy, dz * vx - dx * vz, dx * vy - dy * vx
        sn = np.sqrt(sx * sx + sy * sy + sz * sz)
    sx, sy, sz = sx / sn, sy / sn, sz / sn
    pix, piy, piz = sy * dz - sz * dy, sz * dx - sx * dz, sx * dy - sy * dx
    pox, poy, poz = sy * oz - sz * oy, sz * ox - sx * oz, sx * oy - sy * ox
    a_s = (e0 * sx + e1 * sy + e2 * sz) * r_s
    a_p = (e0 * pix + e1 * piy + e2 * piz) * r_p
    return a_s * sx + a_p * pox, a_s * sy + a_p * poy, a_s * sz + a_p * poz


@nb.njit(cache=True)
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


@nb.njit(cache=True, inline="always")
def _env(table, mat, c):
    """Upper bound of max(|r_te|, |r_tm|) of material ``mat`` at incidence cosine c."""
    g = table.shape[1] - 1
    x = min(max(c, 0.0), 1.0) * g
    i = min(int(x), g - 1)
    return max(table[mat, i], table[mat, i + 1])


@nb.njit(cache=True)
def _walk(
    kb,
    up,
    write,
    nv,
    n_walls,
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
    max_refl,
    pts,
    kinds,
    codes,
    dirs,
):
    """Steps 2-4 for one vertical variant (kb bounces, ceiling first if ``up``) of a join set
    up by ``_setup``. Returns (gain complex128, unfolded length [m], interactions). With
    ``write`` it fills pts (q, 3), kinds (q,), codes (q,) in path order and dirs (2, 3) =
    departure, arrival-from."""
    dz = _rx_image(zr, kb, up, height) - zt
    s_tot = np.sqrt(l2 * l2 + dz * dz)
    c = l2 / s_tot
    sz = dz / s_tot
    shadow = n_walls + kb >= max_refl
    dx, dy, dd = c * ux[0], c * uy[0], sz
    if write:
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
                e0, e1, e2 = _reflect(e0, e1, e2, dx, dy, dd, nx, ny, 0.0, ox, oy, oz, r_s, r_p)
                code = w
            else:
                ed = vi[iv]
                n = wedge_n[ed]
                phi_i = _ccw(wedge_u0[ed, 0], wedge_u0[ed, 1], -ux[seg - 1], -uy[seg - 1])
                phi_d = _ccw(wedge_u0[ed, 0], wedge_u0[ed, 1], ux[seg], uy[seg])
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
                bm, bp = phi_d - phi_i, phi_d + phi_i
                d1 = wedge_term(bm, 1, n, two_kl, False)
                d2 = wedge_term(bm, -1, n, two_kl, False)
                d3 = wedge_term(bp, 1, n, two_kl, shadow)
                d4 = wedge_term(bp, -1, n, two_kl, shadow)
                pref = -_E_MJ_PI4 / (2.0 * n * np.sqrt(2.0 * np.pi * k) * c)
                cos0 = c * 0.5 * (abs(np.sin(phi_i)) + abs(np.sin(phi_d)))
                cosn = c * 0.5 * (abs(np.sin(n * np.pi - phi_i)) + abs(np.sin(n * np.pi - phi_d)))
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
            if write:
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
            e0, e1, e2 = _reflect(e0, e1, e2, dx, dy, dd, 0.0, 0.0, nz, ox, oy, oz, r_s, r_p)
            vz = -vz
            if write:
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
    if write:
        dirs[1, 0], dirs[1, 1], dirs[1, 2] = -dx, -dy, -dd
    gain = amp * np.exp(-1j * k * s_tot) * proj
    return gain, s_tot, q


@nb.njit(cache=True)
def _search(
    t_off,
    t_idx,
    h_off3,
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
    q = h_kind.shape[1] + 1 + t_ident.shape[1] + 2
    vx, vy, vc = np.empty(q), np.empty(q), np.empty(q)
    vk, vi = np.empty(q, np.int64), np.empty(q, np.int64)
    ux, uy, wc = np.empty(q), np.empty(q), np.empty(q)
    pts = np.full((depth, 3), np.nan)
    kinds = np.full(depth, -1, np.int8)
    codes = np.full(depth, -9, np.int64)
    dirs = np.empty((2, 3))
    zt = tx[2]
    qh = h_wcos.shape[1]
    cnt = 0
    n_bound = 0
    n_walk = 0
    n_join = 0
    for r in range(n_links):
        zr = rx[r, 2]
        lim = _limit(heap, size, best, r, range_factor)
        nbuf = 0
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
            tail_env = 2.0 * (1.0 + 1e-9)
            for a in range(t_nv[t]):
                tail_env *= _env_suf(env_suf, wall_mat[t_ident[t, a]], t_wcos[t, a] * c_lo)
            inv_s = 1.0 / np.sqrt(s2)
            span = n * np.pi / N_BINS
            for hw in range(max_refl - m2 + 1):
                for hb in range(N_BINS):
                    g0 = h_off3[e, hw, hb]
                    g1 = h_off3[e, hw, hb + 1]
                    if g0 == g1:
                        continue
                    gb = h_bound[g0] * tail_env
                    if gb * gb < lim:
                        continue
                    if g1 - g0 >= BIN_MIN_HEADS:
                        # One bound for the whole bin: its strongest head, A <= 1 / sqrt(s), the
                        # UTD terms over the bin's angles phi_i (``utd_bound_interval``).
                        ub = h_bound[g0] * inv_s * 0.5 * tail_env
                        ub *= utd_bound_interval(n, k, s2, hb * span, (hb + 1) * span, t_phi[t])
                        if ub * ub < lim:
                            continue
                    for h in range(g0, g1):
                        gb = h_bound[h] * tail_env
                        if gb * gb < lim:
                            break  # heads of a bin come by decreasing bound
                        walls = hw + m2

                        rho, ls = h_len[h], h_ls[h]
                        pi_, pd_ = h_phi[h], t_phi[t]
                        n_join += 1
                        t12, t3, t4 = utd_term_bounds(n, k, ls * s2 / (ls + s2), pi_, pd_)
                        amp = h_bound[h] * np.sqrt(rho / (s2 * (rho + s2)))
                        u1 = amp * (t12 + t3 + t4)
                        if u1 * u1 < lim:
                            continue
                        # Face incidence cosines at horizontal propagation (times c per variant).
                        x0 = 0.5 * (abs(np.sin(pi_)) + abs(np.sin(pd_)))
                        xn = 0.5 * (abs(np.sin(n * np.pi - pi_)) + abs(np.sin(n * np.pi - pd_)))
                        m0, mn = wall_mat[wedge_w0[e]], wall_mat[wedge_wn[e]]
                        l2 = rho + s2
                        for v in range(1 + 2 * (max_refl - walls)):
                            kb = (v + 1) // 2
                            up = v > 0 and v % 2 == 0
                            dz = _rx_image(zr, kb, up, height) - zt
                            st = np.sqrt(l2 * l2 + dz * dz)
                            c = l2 / st
                            b = amp * (
                                t12 + _env(env, mn, c * xn) * t3 + _env(env, m0, c * x0) * t4
                            )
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
                            if nbuf == bcap:
                                bcap *= 2
                                b_val, b_idx = _grow_f(b_val, bcap), _grow_i(b_idx, bcap)
                                b_h, b_t, b_v = (
                                    _grow_i(b_h, bcap),
                                    _grow_i(b_t, bcap),
                                    _grow_i(b_v, bcap),
                                )
                            b_val[nbuf], b_h[nbuf], b_t[nbuf], b_v[nbuf] = b, h, t, v
                            nbuf += 1
        if nbuf == 0:
            continue
        # Steps 2-3, best first: pop the candidates from a max-heap of their bounds (ties: the
        # lower buffer index first), until the bound falls below the limit.
        for a in range(nbuf):
            b_idx[a] = a
        for a in range(nbuf // 2 - 1, -1, -1):
            _sift(b_val, b_idx, a, nbuf)
        left = nbuf
        while left > 0:
            i = b_idx[0]
            b = b_val[i]
            left -= 1
            b_idx[0] = b_idx[left]
            _sift(b_val, b_idx, 0, left)
            if b * b < _limit(heap, size, best, r, range_factor):
                break
            h, t, v = b_h[i], b_t[i], b_v[i]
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
            kb = (v + 1) // 2
            up = v > 0 and v % 2 == 0
            n_walk += 1
            g, sl, nq = _walk(
                kb,
                up,
                True,
                nv,
                n_walls,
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
                max_refl,
                pts,
                kinds,
                codes,
                dirs,
            )
            p = g.real * g.real + g.imag * g.imag
            if p < best[r] * range_factor or not _push(heap, size, best, r, p):
                continue
            if cnt == cap:
                cap *= 2
                o_r, o_h, o_t, o_v = (
                    _grow_i(o_r, cap),
                    _grow_i(o_h, cap),
                    _grow_i(o_t, cap),
                    _grow_i(o_v, cap),
                )
                o_g, o_s, o_n = _grow_c(o_g, cap), _grow_f(o_s, cap), _grow_i(o_n, cap)
                o_p, o_d = _grow_p(o_p, cap), _grow_p(o_d, cap)
                o_k, o_c = _grow_k(o_k, cap, -1), _grow_k(o_c, cap, -9)
            o_r[cnt], o_h[cnt], o_t[cnt], o_v[cnt] = r, h, t, v
            o_g[cnt], o_s[cnt], o_n[cnt] = g, sl, nq
            o_p[cnt, :nq] = pts[:nq]
            o_k[cnt, :nq] = kinds[:nq]
            o_c[cnt, :nq] = codes[:nq]
            o_d[cnt] = dirs
            cnt += 1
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


@nb.njit(cache=True, inline="always")
def _sift(val, idx, i, n):
    """Sift entry i of the max-heap ``idx[:n]`` (keys val[idx], ties: smaller idx first) down."""
    while True:
        a = 2 * i + 1
        if a >= n:
            return
        b = a + 1
        m = a
        if b < n and (
            val[idx[b]] > val[idx[a]] or (val[idx[b]] == val[idx[a]] and idx[b] < idx[a])
        ):
            m = b
        x, y = idx[i], idx[m]
        if val[x] > val[y] or (val[x] == val[y] and x < y):
            return
        idx[i], idx[m] = y, x
        i = m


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

    A diffracted candidate below ``limits`` can neither be among the K paths a link keeps nor be
    its strongest path, so skipping it leaves the output bitwise unchanged."""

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


def head_offsets(heads: Chains, hbin: np.ndarray, n_edges: int, max_walls: int) -> np.ndarray:
    """(E, max_walls + 1, N_BINS + 1) int64: heads (sorted by edge, walls, bin) of edge e with w
    walls in bin b are rows ``[off[e, w, b], off[e, w, b + 1])``."""
    key = (heads.edge * (max_walls + 1) + np.minimum(heads.n_walls, max_walls)) * N_BINS + hbin
    grid = (
        np.arange(n_edges)[:, None, None] * (max_walls + 1)
        + np.arange(max_walls + 1)[None, :, None]
    ) * N_BINS + np.arange(N_BINS + 1)[None, None, :]
    return np.searchsorted(key, grid, "left").astype(np.int64)


class Joins:
    """The heads and tails of one TX and receiver block, and the diffracted paths built from
    them (``_search``)."""

    def __init__(
        self,
        geom: Geometry,
        tx: np.ndarray,
        rx: np.ndarray,
        heads: Chains,
        tails: Chains,
        max_reflections: int,
        depth: int,
        strict: bool,
        env: np.ndarray,
        coef: np.ndarray,
        env_tm: np.ndarray | None = None,
    ) -> None:
        self.geom, self.tx, self.rx = geom, np.asarray(tx, np.float64), np.asarray(rx, np.float64)
        self.max_refl, self.depth, self.strict, self.env = max_reflections, depth, strict, env
        self.env_suf = suffix_envelope(env)
        self.env_tm = env if env_tm is None else env_tm
        self.coef = coef
        # Heads by edge, walls, incidence-angle bin, then decreasing bound (the search leaves a
        # group at its first head too weak for the link).
        n_e = len(geom.wedge_pos)
        hbin = head_bins(heads, geom)
        order = np.lexsort((-heads.bound, hbin, heads.n_walls, heads.edge))
        self.heads = heads.take(order)
        self.h_off3 = head_offsets(self.heads, hbin[order], n_e, max_reflections)
        # Tails grouped by receiver, contiguous in memory (the search reads them link by link).
        self.tails = tails.take(np.argsort(tails.end, kind="stable"))
        self.t_idx = np.arange(len(tails), dtype=np.int64)
        self.counts = np.zeros(4, np.int64)
        self.t_off = np.searchsorted(self.tails.end, np.arange(len(rx) + 1), "left").astype(
            np.int64
        )

    def _scene_args(self):
        g = self.geom
        return (
            g.wedge_u0,
            g.wedge_n,
            g.wedge_wall0.astype(np.int64),
            g.wedge_walln.astype(np.int64),
            g.n,
            g.wall_mat.astype(np.int64),
            self.coef,
            g.floor_mat,
            g.ceiling_mat,
            g.height_m,
            g.wavenumber,
            self.max_refl,
        )

    def group(self, top: TopK) -> PathGroup | None:
        """Steps 1-3 for every link of the block (``top`` is updated); None if no path."""
        h, t = self.heads, self.tails
        if len(h) == 0 or len(t) == 0:
            return None
        link, ch, ct, cv, gain, length, n_int, pts, kinds, codes, dirs, counts = _search(
            self.t_off,
            self.t_idx,
            self.h_off3,
            top.heap,
            top.size,
            top.best,
            top.range_factor,
            h.nv,
            h.kind,
            h.ident,
            h.xy,
            h.cum,
            h.length,
            h.edge,
            h.ls,
            h.phi,
            h.bound,
            h.n_diff,
            h.n_walls,
            h.wcos,
            t.edge,
            t.end,
            t.nv,
            t.ident,
            t.xy,
            t.cum,
            t.length,
            t.phi,
            t.n_walls,
            t.wcos,
            self.tx,
            self.rx,
            self.geom.wedge_pos,
            *self._scene_args(),
            self.env,
            self.env_suf,
            self.env_tm,
            self.depth,
        )
        self.counts = counts  # joins bounded, candidates bounded, walked, kept
        if len(link) == 0:
            return None

        def materialize(idx: np.ndarray) -> Detail:
            return Detail(
                n_int[idx].astype(np.int8), kinds[idx], pts[idx], dirs[idx, 0], dirs[idx, 1]
            )

        if self.strict:
            total = len(link)
            rxp = self.rx[link]
            pp = np.where((kinds < 0)[:, :, None], rxp[:, None, :], pts)
            chain = np.concatenate(
                [np.broadcast_to(self.tx, (total, 1, 3)), pp, rxp[:, None]], axis=1
            )
            check_reflection_paths(self.geom, chain, np.where(kinds >= 0, codes, -9), kinds)
        return PathGroup(
            link=link,
            gain=gain,
            length_m=length,
            n_interactions=n_int.astype(np.int8),
            materialize=materialize,
            diffracted=True,
        )


__all__ = ["EDGE_CODE", "Joins"]
