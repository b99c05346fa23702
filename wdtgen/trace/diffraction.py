"""Diffracted paths: one (or two) UTD edge diffractions anywhere in a chain of reflections.

A diffracted path is a head (2D chain TX -> walls [-> edge -> walls] -> edge) joined to a tail
(2D chain edge -> walls -> RX) at a vertical edge (``wedges.py``), with ``k`` floor/ceiling
bounces, walls + k <= ``max_reflections``. Per block of receivers:

1. Joins: for every edge, every (head, tail) pair with at most ``max_reflections`` walls in
   total (``_enumerate``, numba). Pruning: the join's field is bounded for all its vertical
   variants by the horizontal-propagation bound ``head.bound * A(s', s) * |D|_max`` (|r| <= 1 for
   every reflection, ``kernels.utd_bound``; more inclined variants are never stronger, see
   ``docs/tracer.md``); a join whose bound is below the strongest path found so far for its link
   minus ``diffraction_range_db`` is skipped. Joins are processed by class (diffractions, then
   walls ascending), so cheap strong families raise the per-link threshold first. Since the
   assembly drops every diffracted path that far below its link's strongest anyway, the
   pruning never changes the output (bitwise).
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
4. The kept paths (``materialize``): interaction points (walls, edges at the Keller height,
   floor/ceiling bounces) and kinds in path order, departure and arrival directions.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .assemble import Detail, PathGroup
from .checks import check_reflection_paths
from .geometry import Geometry
from .kernels import material_coefficients, utd_bound, wedge_term
from .paths import DIFFRACTION, REFLECTION
from .wedges import Chains

_E_MJ_PI4 = np.exp(-0.25j * np.pi)
#: Facet code of a diffraction vertex in per-interaction code arrays (walls >= 0, -1 floor,
#: -2 ceiling).
EDGE_CODE = -9


@nb.njit(cache=True)
def _enumerate(
    e_list, h_lo, h_hi, t_lo, t_hi, h_walls, h_len, h_ls, h_phi, h_bound, t_walls, t_len,
    t_phi, t_end, wedge_n, k, want_walls, thr, fill, out_h, out_t,
):  # fmt: skip
    """Step 1: joins (head, tail) per edge with ``want_walls`` walls whose bound >= thr[rx].
    ``fill``: write them into out_h / out_t (else count only). Returns the number of joins."""
    count = 0
    for i in range(len(e_list)):
        n = wedge_n[e_list[i]]
        for h in range(h_lo[i], h_hi[i]):
            need = want_walls - h_walls[h]
            if need < 0:
                continue
            rho, ls, inc = h_len[h], h_ls[h], h_bound[h]
            for t in range(t_lo[i], t_hi[i]):
                if t_walls[t] != need:
                    continue
                s = t_len[t]
                big_l = ls * s / (ls + s)
                a = np.sqrt(rho / (s * (rho + s)))
                b = inc * a * utd_bound(n, k, big_l, h_phi[h], t_phi[t])
                if b < thr[t_end[t]]:
                    continue
                if fill:
                    out_h[count] = h
                    out_t[count] = t
                count += 1
    return count


@nb.njit(cache=True, inline="always")
def _ccw(ux, uy, dx, dy):
    a = np.arctan2(ux * dy - uy * dx, ux * dx + uy * dy)
    return a + 2.0 * np.pi if a < 0.0 else a


@nb.njit(cache=True, inline="always")
def _reflect(e, d, nx, ny, nz, o, r_s, r_p):
    """Jones update of ``e`` (3,) complex at a facet of normal n: d -> o, TE/TM r_s, r_p."""
    dx, dy, dz = d[0], d[1], d[2]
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
    ox, oy, oz = o[0], o[1], o[2]
    pox, poy, poz = sy * oz - sz * oy, sz * ox - sx * oz, sx * oy - sy * ox
    a_s = (e[0] * sx + e[1] * sy + e[2] * sz) * r_s
    a_p = (e[0] * pix + e[1] * piy + e[2] * piz) * r_p
    e[0] = a_s * sx + a_p * pox
    e[1] = a_s * sy + a_p * poy
    e[2] = a_s * sz + a_p * poz


@nb.njit(cache=True)
def _walk(
    h, t, kb, up, write, h_nv, h_kind, h_ident, h_xy, h_cum, h_len, h_edge, t_end, t_nv, t_ident,
    t_xy, t_cum, t_len, tx, rx, wedge_pos, wedge_u0, wedge_n, wedge_w0, wedge_wn, wall_n,
    wall_mat, mat_eta, mat_d, mat_nl, floor_mat, ceil_mat, height, k, max_refl, pts, kinds,
    codes, dirs,
):  # fmt: skip
    """Steps 2-4 for one candidate (join h, t; kb bounces, ceiling first if ``up``).

    Returns (gain complex128, unfolded length [m], interactions). With ``write`` it fills
    pts (q, 3), kinds (q,), codes (q,) in path order and dirs (2, 3) = departure, arrival-from.
    """
    nv = h_nv[h] + 1 + t_nv[t]
    vx = np.empty(nv + 2)
    vy = np.empty(nv + 2)
    vc = np.empty(nv + 2)  # 2D arclength from the TX
    vk = np.empty(nv + 2, np.int64)  # 0 wall, 1 edge
    vi = np.empty(nv + 2, np.int64)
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
    # Step 2: unfolded line.
    zt, zr = tx[2], rx[r, 2]
    if kb == 0:
        z_img = zr
    elif up:
        z_img = kb * height + zr if kb % 2 == 0 else (kb + 1) * height - zr
    else:
        z_img = -kb * height + zr if kb % 2 == 0 else -(kb - 1) * height - zr
    dz = z_img - zt
    s_tot = np.sqrt(l2 * l2 + dz * dz)
    c = l2 / s_tot
    sz = dz / s_tot
    shadow = n_walls + kb >= max_refl
    # Segment directions (2D unit).
    ux = np.empty(nv + 1)
    uy = np.empty(nv + 1)
    for a in range(nv + 1):
        ddx, ddy = vx[a + 1] - vx[a], vy[a + 1] - vy[a]
        nn = np.sqrt(ddx * ddx + ddy * ddy)
        ux[a], uy[a] = ddx / nn, ddy / nn
    # Step 3: walk the interactions in arclength order.
    d = np.empty(3)
    o = np.empty(3)
    d[0], d[1], d[2] = c * ux[0], c * uy[0], sz
    if write:
        dirs[0, 0], dirs[0, 1], dirs[0, 2] = d[0], d[1], d[2]
    ef = np.empty(3, np.complex128)
    hh = np.sqrt(max(1.0 - sz * sz, 0.0))
    ef[0], ef[1], ef[2] = -sz * d[0] / hh, -sz * d[1] / hh, hh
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
            o[0], o[1], o[2] = c * ux[seg], c * uy[seg], vz
            if vk[iv] == 0:
                w = vi[iv]
                nx, ny = wall_n[w, 0], wall_n[w, 1]
                cos = abs(d[0] * nx + d[1] * ny)
                r_s, r_p, _, _ = material_coefficients(wall_mat[w], cos, mat_eta, mat_d, mat_nl, k)
                _reflect(ef, d, nx, ny, 0.0, o, r_s, r_p)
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
                r0_te, r0_tm, _, _ = material_coefficients(
                    wall_mat[wedge_w0[ed]], cos0, mat_eta, mat_d, mat_nl, k
                )
                rn_te, rn_tm, _, _ = material_coefficients(
                    wall_mat[wedge_wn[ed]], cosn, mat_eta, mat_d, mat_nl, k
                )
                d_s = pref * (d1 + d2 + rn_te * d3 + r0_te * d4)
                d_h = pref * (d1 + d2 + rn_tm * d3 + r0_tm * d4)
                # Edge-fixed bases: phi' = -(z x d)/|z x d|, beta0' = phi' x d; phi = (z x o)/|.|,
                # beta0 = phi x o.
                hi = np.sqrt(d[0] * d[0] + d[1] * d[1])
                fpx, fpy = d[1] / hi, -d[0] / hi
                bpx, bpy, bpz = fpy * d[2], -fpx * d[2], fpx * d[1] - fpy * d[0]
                ho = np.sqrt(o[0] * o[0] + o[1] * o[1])
                fx, fy = -o[1] / ho, o[0] / ho
                bx, by, bz = fy * o[2], -fx * o[2], fx * o[1] - fy * o[0]
                a_b = (ef[0] * bpx + ef[1] * bpy + ef[2] * bpz) * d_s
                a_f = (ef[0] * fpx + ef[1] * fpy) * d_h
                ef[0] = -a_b * bx - a_f * fx
                ef[1] = -a_b * by - a_f * fy
                ef[2] = -a_b * bz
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
            o[0], o[1], o[2] = d[0], d[1], -d[2]
            nz = 1.0 if floor else -1.0
            mat = floor_mat if floor else ceil_mat
            r_s, r_p, _, _ = material_coefficients(mat, abs(d[2]), mat_eta, mat_d, mat_nl, k)
            _reflect(ef, d, 0.0, 0.0, nz, o, r_s, r_p)
            vz = -vz
            if write:
                f = (s_b - vc[seg]) / (vc[seg + 1] - vc[seg])
                pts[q, 0] = vx[seg] + f * (vx[seg + 1] - vx[seg])
                pts[q, 1] = vy[seg] + f * (vy[seg + 1] - vy[seg])
                pts[q, 2] = 0.0 if floor else height
                kinds[q] = 0
                codes[q] = -1 if floor else -2
            ib += 1
        d[0], d[1], d[2] = o[0], o[1], o[2]
        q += 1
    hh = np.sqrt(max(1.0 - d[2] * d[2], 0.0))
    proj = ef[0] * (-d[2] * d[0] / hh) + ef[1] * (-d[2] * d[1] / hh) + ef[2] * hh
    if write:
        dirs[1, 0], dirs[1, 1], dirs[1, 2] = -d[0], -d[1], -d[2]
    gain = amp * np.exp(-1j * k * s_tot) * proj
    return gain, s_tot, q


@nb.njit(cache=True)
def _evaluate(
    jh, jt, var_off, h_nv, h_kind, h_ident, h_xy, h_cum, h_len, h_edge, t_end, t_nv, t_ident,
    t_xy, t_cum, t_len, tx, rx, wedge_pos, wedge_u0, wedge_n, wedge_w0, wedge_wn, wall_n,
    wall_mat, mat_eta, mat_d, mat_nl, floor_mat, ceil_mat, height, k, max_refl, gain, length,
    n_int,
):  # fmt: skip
    """Step 3 for every vertical variant of every join (candidate var_off[j] + v)."""
    pts = np.empty((1, 3))
    kinds = np.empty(1, np.int8)
    codes = np.empty(1, np.int64)
    dirs = np.empty((2, 3))
    for j in range(len(jh)):
        h, t = jh[j], jt[j]
        n_var = var_off[j + 1] - var_off[j]
        for v in range(n_var):
            kb = (v + 1) // 2
            up = v > 0 and v % 2 == 0
            g, s, q = _walk(
                h, t, kb, up, False, h_nv, h_kind, h_ident, h_xy, h_cum, h_len, h_edge, t_end,
                t_nv, t_ident, t_xy, t_cum, t_len, tx, rx, wedge_pos, wedge_u0, wedge_n, wedge_w0,
                wedge_wn, wall_n, wall_mat, mat_eta, mat_d, mat_nl, floor_mat, ceil_mat, height,
                k, max_refl, pts, kinds, codes, dirs,
            )  # fmt: skip
            gain[var_off[j] + v] = g
            length[var_off[j] + v] = s
            n_int[var_off[j] + v] = q


@nb.njit(cache=True)
def _details(
    cj, cv, jh, jt, h_nv, h_kind, h_ident, h_xy, h_cum, h_len, h_edge, t_end, t_nv, t_ident,
    t_xy, t_cum, t_len, tx, rx, wedge_pos, wedge_u0, wedge_n, wedge_w0, wedge_wn, wall_n,
    wall_mat, mat_eta, mat_d, mat_nl, floor_mat, ceil_mat, height, k, max_refl, pts, kinds,
    codes, aod, aoa,
):  # fmt: skip
    """Step 4 for the candidates (join cj[i], variant cv[i])."""
    dirs = np.empty((2, 3))
    for i in range(len(cj)):
        j, v = cj[i], cv[i]
        kb = (v + 1) // 2
        up = v > 0 and v % 2 == 0
        _walk(
            jh[j], jt[j], kb, up, True, h_nv, h_kind, h_ident, h_xy, h_cum, h_len, h_edge, t_end,
            t_nv, t_ident, t_xy, t_cum, t_len, tx, rx, wedge_pos, wedge_u0, wedge_n, wedge_w0,
            wedge_wn, wall_n, wall_mat, mat_eta, mat_d, mat_nl, floor_mat, ceil_mat, height, k,
            max_refl, pts[i], kinds[i], codes[i], dirs,
        )  # fmt: skip
        aod[i] = dirs[0]
        aoa[i] = dirs[1]


def _csr(edge_h: np.ndarray, edge_t: np.ndarray):
    """Edges with both heads and tails and the [lo, hi) ranges of each in the sorted arrays."""
    e_list = np.intersect1d(edge_h, edge_t)
    h_lo = np.searchsorted(edge_h, e_list, "left")
    h_hi = np.searchsorted(edge_h, e_list, "right")
    t_lo = np.searchsorted(edge_t, e_list, "left")
    t_hi = np.searchsorted(edge_t, e_list, "right")
    return e_list, h_lo, h_hi, t_lo, t_hi


class Joins:
    """The heads and tails of one TX and receiver block, and the candidates built from them."""

    def __init__(
        self, geom: Geometry, tx: np.ndarray, rx: np.ndarray, heads: Chains, tails: Chains,
        max_reflections: int, depth: int, strict: bool,
    ) -> None:  # fmt: skip
        self.geom, self.tx, self.rx = geom, np.asarray(tx, np.float64), np.asarray(rx, np.float64)
        self.heads, self.tails = heads, tails
        self.max_refl, self.depth, self.strict = max_reflections, depth, strict
        self.csr = _csr(heads.edge, tails.edge)

    def _geom_args(self):
        g, h, t = self.geom, self.heads, self.tails
        return (
            h.nv, h.kind, h.ident, h.xy, h.cum, h.length, h.edge, t.end, t.nv, t.ident, t.xy,
            t.cum, t.length, self.tx, self.rx, g.wedge_pos, g.wedge_u0, g.wedge_n,
            g.wedge_wall0.astype(np.int64), g.wedge_walln.astype(np.int64), g.n,
            g.wall_mat.astype(np.int64), g.mat_eta, g.mat_d, g.mat_nl, g.floor_mat,
            g.ceiling_mat, g.height_m, g.wavenumber, self.max_refl,
        )  # fmt: skip

    def group(self, walls: int, thr: np.ndarray) -> PathGroup | None:
        """Steps 1-3 for the joins with ``walls`` walls in total whose bound reaches ``thr``
        (L,) (the per-link amplitude threshold); None if there are none."""
        h, t = self.heads, self.tails
        e_list, h_lo, h_hi, t_lo, t_hi = self.csr
        if len(e_list) == 0:
            return None
        args = (
            e_list, h_lo, h_hi, t_lo, t_hi, h.n_walls, h.length, h.ls, h.phi, h.bound,
            t.n_walls, t.length, t.phi, t.end, self.geom.wedge_n, self.geom.wavenumber, walls,
            np.ascontiguousarray(thr, dtype=np.float64),
        )  # fmt: skip
        dummy = np.zeros(0, np.int64)
        n = _enumerate(*args, False, dummy, dummy)
        if n == 0:
            return None
        jh, jt = np.empty(n, np.int64), np.empty(n, np.int64)
        _enumerate(*args, True, jh, jt)
        n_var = 1 + 2 * (self.max_refl - walls)
        var_off = np.arange(n + 1, dtype=np.int64) * n_var
        total = n * n_var
        gain = np.empty(total, np.complex128)
        length = np.empty(total)
        n_int = np.empty(total, np.int64)
        _evaluate(jh, jt, var_off, *self._geom_args(), gain, length, n_int)
        cj = np.repeat(np.arange(n, dtype=np.int64), n_var)
        cv = np.tile(np.arange(n_var, dtype=np.int64), n)

        def materialize(idx: np.ndarray) -> Detail:
            pts, kinds, _, aod, aoa = self._details(jh, jt, cj[idx], cv[idx])
            return Detail(n_int[idx].astype(np.int8), kinds, pts, aod, aoa)

        if self.strict:
            pts, kinds, codes, _, _ = self._details(jh, jt, cj, cv)
            rxp = self.rx[t.end[jt[cj]]]
            pts = np.where((kinds < 0)[:, :, None], rxp[:, None, :], pts)
            chain = np.concatenate(
                [np.broadcast_to(self.tx, (total, 1, 3)), pts, rxp[:, None]], axis=1
            )
            check_reflection_paths(self.geom, chain, np.where(kinds >= 0, codes, -9), kinds)
        return PathGroup(
            link=t.end[jt[cj]], gain=gain, length_m=length, n_interactions=n_int.astype(np.int8),
            materialize=materialize, diffracted=True,
        )  # fmt: skip

    def _details(self, jh, jt, cj, cv):
        n = len(cj)
        q = self.depth
        pts = np.full((n, q, 3), np.nan)
        kinds = np.full((n, q), -1, np.int8)
        codes = np.full((n, q), -9, np.int64)
        aod, aoa = np.empty((n, 3)), np.empty((n, 3))
        _details(cj, cv, jh, jt, *self._geom_args(), pts, kinds, codes, aod, aoa)
        kinds = np.where(kinds == 1, DIFFRACTION, np.where(kinds == 0, REFLECTION, -1)).astype(
            np.int8
        )
        return pts, kinds, codes, aod, aoa


__all__ = ["EDGE_CODE", "Joins"]
