"""Reference (oracle) diffracted paths: exhaustive 3D search, numeric Fermat roots, numpy field.

Independent of the Embree engine's heads/tails, 2D reduction and unfolding (``wedges.py``,
``diffraction.py``); slow, for small scenes in tests. Per TX, for every edge (all wedges) and
every facet sequence before, between and after the edges (walls, floor, ceiling, no immediate
repeats, at most ``max_reflections`` facets in total), vectorised over the receivers:

1. 3D images: the TX mirrored through the facets before the first edge, the RX through the
   facets after the last edge (reversed), each image strictly in front of its next facet.
2. Diffraction heights: the path length ``f(z) = |P(z) - I| + |P(z) - J|`` (one edge at
   ``P(z) = (edge xy, z)``) is convex; its minimum (Fermat, equivalently the Keller cone) is the
   root of f'(z), found by bisection (80 steps). Two edges: ``f(z1, z2)`` over the middle facets'
   mirror images, minimised by damped Newton steps with the analytic Hessian. The heights must
   lie on the edges (0 <= z <= H).
3. Back-tracking of every sub-chain (as ``reference._sequence_group``): reflection points
   strictly between their neighbours and inside their facets.
4. Edge conditions: the legs arrive and leave strictly inside the wedge's free angle
   (0 < phi < n pi), at more than 1 um from the edge.
5. Brute-force occlusion of every leg (``reference.segment_crossings``).
6. Field (``chain_field``, numpy): Jones tracking through the 3D chain, reflections with the
   material coefficients at the 3D incidence angle, edges with the dyadic
   ``-beta0' beta0 D_s - phi' phi D_h`` of ``coefficients.utd_wedge_coefficients`` (faces'
   reflection coefficients from the material table, reflection-boundary terms on the shadow
   branch when the path already has ``max_reflections`` reflections), the distance parameter and
   spreading from the 3D leg lengths.
"""

from __future__ import annotations

import itertools

import numpy as np

from . import field
from .assemble import Detail, PathGroup
from .checks import CEILING_CODE, FLOOR_CODE, check_reflection_paths, inside_free_region
from .coefficients import utd_wedge_coefficients
from .config import CONTAINMENT_EPS_M, MIN_EDGE_DISTANCE_M, PHI_EPS, SIDE_EPS_M
from .geometry import Geometry, ccw_angle
from .paths import DIFFRACTION, REFLECTION


def _mirror(x: np.ndarray, p0: np.ndarray, n: np.ndarray) -> np.ndarray:
    return x - 2.0 * ((x - p0) @ n)[..., None] * n


def _sequences(n_fac: int, m: int):
    for seq in itertools.product(range(n_fac), repeat=m):
        if all(seq[j] != seq[j + 1] for j in range(m - 1)):
            yield seq


def _image_chain(src: np.ndarray, seq, p0, nrm) -> tuple[np.ndarray, np.ndarray]:
    """Images (N, m + 1, 3) of points src (N, 3) through seq and (N,) bool all in front."""
    imgs = [src]
    ok = np.ones(len(src), dtype=bool)
    for f in seq:
        h = (imgs[-1] - p0[f]) @ nrm[f]
        ok &= h > SIDE_EPS_M
        imgs.append(_mirror(imgs[-1], p0[f], nrm[f]))
    return np.stack(imgs, axis=1), ok


def _backtrack(geom, end: np.ndarray, imgs: np.ndarray, seq, codes, p0, nrm):
    """Reflection points (N, m, 3) of the chain source -> seq -> end, source images
    ``imgs (N, m + 1, 3)``; (N,) bool valid (``reference._sequence_group`` step 3)."""
    m = len(seq)
    x = end.copy()
    ok = np.ones(len(end), dtype=bool)
    pts = np.zeros((len(end), m, 3))
    for j in range(m - 1, -1, -1):
        f = seq[j]
        hh = (x - p0[f]) @ nrm[f]
        dvec = imgs[:, j + 1] - x
        den = dvec @ nrm[f]
        with np.errstate(divide="ignore", invalid="ignore"):
            lam = -hh / den
        ok &= (hh > SIDE_EPS_M) & (den < 0) & (lam > 0) & (lam < 1)
        p = x + np.where(ok, lam, 0.0)[:, None] * dvec
        code = codes[f]
        if code >= 0:
            t = (p[:, :2] - geom.a[code]) @ geom.u[code]
            ok &= (t >= -CONTAINMENT_EPS_M) & (t <= geom.length[code] + CONTAINMENT_EPS_M)
            ok &= (p[:, 2] >= 0.0) & (p[:, 2] <= geom.height_m)
        else:
            ok &= inside_free_region(geom, p[:, :2])
        pts[:, j] = p
        x = p
    return pts, ok


def _root_1d(r1, z1, r2, z2, bisect: int = 12, newton: int = 8) -> np.ndarray:
    """argmin_z sqrt(r1^2 + (z - z1)^2) + sqrt(r2^2 + (z - z2)^2): the root of the increasing
    f'(z) in [min(z1, z2), max(z1, z2)], bracketed by bisection, then polished by Newton steps
    (f'' = r1^2 / d1^3 + r2^2 / d2^3 > 0) kept inside the bracket."""
    lo, hi = np.minimum(z1, z2), np.maximum(z1, z2)

    def g(z):
        return (z - z1) / np.hypot(r1, z - z1) + (z - z2) / np.hypot(r2, z - z2)

    for _ in range(bisect):
        mid = 0.5 * (lo + hi)
        pos = g(mid) > 0
        hi = np.where(pos, mid, hi)
        lo = np.where(pos, lo, mid)
    z = 0.5 * (lo + hi)
    for _ in range(newton):
        d1, d2 = np.hypot(r1, z - z1), np.hypot(r2, z - z2)
        step = g(z) / (r1**2 / d1**3 + r2**2 / d2**3)
        z = np.clip(z - step, lo, hi)
    return z


def _root_2d(r1, z1, r12, sig, c12, r2, z2, h, iters: int = 60):
    """argmin over (a, b) of sqrt(r1^2+(a-z1)^2) + sqrt(r12^2+(sig b + c12 - a)^2) +
    sqrt(r2^2+(b-z2)^2): damped Newton from mid height (convex)."""
    a = np.full(np.shape(z2), 0.5 * h)
    b = np.full(np.shape(z2), 0.5 * h)

    def f(a, b):
        return np.hypot(r1, a - z1) + np.hypot(r12, sig * b + c12 - a) + np.hypot(r2, b - z2)

    for _ in range(iters):
        u1, u2, u3 = a - z1, sig * b + c12 - a, b - z2
        d1, d2, d3 = np.hypot(r1, u1), np.hypot(r12, u2), np.hypot(r2, u3)
        ga = u1 / d1 - u2 / d2
        gb = sig * u2 / d2 + u3 / d3
        h1, h2, h3 = r1**2 / d1**3, r12**2 / d2**3, r2**2 / d3**3
        haa, hab, hbb = h1 + h2, -sig * h2, h2 + h3
        det = haa * hbb - hab * hab
        da = -(hbb * ga - hab * gb) / det
        db = -(-hab * ga + haa * gb) / det
        f0 = f(a, b)
        step = np.ones_like(a)
        for _ in range(30):
            better = f(a + step * da, b + step * db) <= f0
            if better.all():
                break
            step = np.where(better, step, 0.5 * step)
        a, b = a + step * da, b + step * db
    return a, b


def _edge_ok(geom, e, before, p, after) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Step 4 at edge e: (ok, phi_i, phi_d) for the legs before -> p -> after (N, 3)."""
    din = p[:, :2] - before[:, :2]
    dout = after[:, :2] - p[:, :2]
    n_pi = geom.wedge_n[e] * np.pi
    u0 = np.broadcast_to(geom.wedge_u0[e], din.shape)
    phi_i = ccw_angle(u0, -din)
    phi_d = ccw_angle(u0, dout)
    ok = (phi_i > PHI_EPS) & (phi_i < n_pi - PHI_EPS) & (phi_d > PHI_EPS)
    ok &= (phi_d < n_pi - PHI_EPS) & (np.hypot(din[:, 0], din[:, 1]) > MIN_EDGE_DISTANCE_M)
    ok &= np.hypot(dout[:, 0], dout[:, 1]) > MIN_EDGE_DISTANCE_M
    return ok, phi_i, phi_d


def _vpol(d: np.ndarray) -> np.ndarray:
    return field.vertical_polarisation(d)


def chain_field(
    geom: Geometry, chain: np.ndarray, kinds: np.ndarray, ident: np.ndarray, max_refl: int
) -> np.ndarray:
    """Step 6: complex field transfer (N,) of 3D chains ``(N, q + 2, 3)`` (TX, q interactions,
    RX) with kinds (N, q) REFLECTION / DIFFRACTION and ident (N, q) facet code (wall >= 0, -1
    floor, -2 ceiling) or wedge index."""
    k = geom.wavenumber
    legs = np.diff(chain, axis=1)
    ll = np.linalg.norm(legs, axis=2)
    d = legs / ll[:, :, None]
    n, q = kinds.shape
    cum = np.concatenate([np.zeros((n, 1)), np.cumsum(ll, axis=1)], axis=1)  # at each point
    total = cum[:, -1]
    n_refl = (kinds == REFLECTION).sum(axis=1)
    shadow = n_refl >= max_refl
    e = _vpol(d[:, 0]).astype(np.complex128)
    amp = np.ones(n)
    first = np.ones(n, dtype=bool)
    prev = np.zeros(n)
    z = np.array([0.0, 0.0, 1.0])
    for j in range(q):
        din, dout = d[:, j], d[:, j + 1]
        refl = kinds[:, j] == REFLECTION
        if refl.any():
            code = ident[:, j]
            nrm = np.zeros((n, 3))
            wall = refl & (code >= 0)
            nrm[wall, :2] = geom.n[code[wall]]
            nrm[refl & (code == FLOOR_CODE), 2] = 1.0
            nrm[refl & (code == CEILING_CODE), 2] = -1.0
            mat = np.where(
                wall,
                geom.wall_mat[np.maximum(code, 0)],
                np.where(code == FLOOR_CODE, geom.floor_mat, geom.ceiling_mat),
            )
            cos = np.abs((din * nrm).sum(axis=1))
            r_s, r_p, _, _ = field.material_coefficients(geom, mat[refl], cos[refl])
            s = np.cross(din[refl], nrm[refl])
            sn = np.linalg.norm(s, axis=1)
            deg = sn < 1e-12
            if deg.any():
                s[deg] = np.cross(din[refl][deg], _vpol(din[refl][deg]))
                sn[deg] = np.linalg.norm(s[deg], axis=1)
            s = s / sn[:, None]
            p_in = np.cross(s, din[refl])
            p_out = np.cross(s, dout[refl])
            ee = e[refl]
            a_s = (ee * s).sum(axis=1) * r_s
            a_p = (ee * p_in).sum(axis=1) * r_p
            e[refl] = a_s[:, None] * s + a_p[:, None] * p_out
        dif = kinds[:, j] == DIFFRACTION
        if dif.any():
            idx = np.flatnonzero(dif)
            w = ident[idx, j]
            di, do = din[idx], dout[idx]
            sin_b = np.hypot(di[:, 0], di[:, 1])
            beta0 = np.arccos(np.clip(di[:, 2], -1.0, 1.0))
            phi_i = ccw_angle(geom.wedge_u0[w], -di[:, :2])
            phi_d = ccw_angle(geom.wedge_u0[w], do[:, :2])
            s_tx = cum[idx, j + 1]
            ls = s_tx - prev[idx]
            later = np.where(kinds[idx, j + 1 :] == DIFFRACTION, cum[idx, j + 2 : q + 1], np.inf)
            nxt = np.minimum(later.min(axis=1, initial=np.inf), total[idx])
            sn_ = nxt - s_tx
            big_l = ls * sn_ * sin_b**2 / (ls + sn_)
            m0, mn = geom.wall_mat[geom.wedge_wall0[w]], geom.wall_mat[geom.wedge_walln[w]]

            def face_r(face, cos_t, m0=m0, mn=mn):
                r = field.material_coefficients(geom, m0 if face == 0 else mn, cos_t)
                return r[0], r[1]

            d_s, d_h = utd_wedge_coefficients(
                geom.wedge_n[w],
                k,
                big_l,
                phi_i,
                phi_d,
                beta0,
                face_angle="reciprocal",
                face_reflection=face_r,
                shadow_reflection_terms=shadow[idx],
            )
            fp = -np.cross(z, di)
            fp /= np.linalg.norm(fp, axis=1, keepdims=True)
            bp = np.cross(fp, di)
            fo = np.cross(z, do)
            fo /= np.linalg.norm(fo, axis=1, keepdims=True)
            bo = np.cross(fo, do)
            ee = e[idx]
            a_b = (ee * bp).sum(axis=1) * d_s
            a_f = (ee * fp).sum(axis=1) * d_h
            e[idx] = -a_b[:, None] * bo - a_f[:, None] * fo
            amp[idx] = np.where(first[idx], amp[idx] / (2.0 * k * s_tx), amp[idx])
            amp[idx] *= np.sqrt(s_tx / (sn_ * (s_tx + sn_)))
            first[idx] = False
            prev[idx] = s_tx
    proj = (e * _vpol(d[:, -1])).sum(axis=1)
    return amp * np.exp(-1j * k * total) * proj


def _group(geom, tx, rx, link, chain, kinds, ident, max_refl, depth, strict) -> PathGroup | None:
    if len(link) == 0:
        return None
    gain = chain_field(geom, chain, kinds, ident, max_refl)
    legs = np.diff(chain, axis=1)
    length = np.linalg.norm(legs, axis=2).sum(axis=1)
    q = kinds.shape[1]
    n = len(link)
    kinds_p = np.full((n, depth), -1, np.int8)
    kinds_p[:, :q] = kinds
    pts = np.full((n, depth, 3), np.nan)
    pts[:, :q] = chain[:, 1:-1]
    aod = legs[:, 0] / np.linalg.norm(legs[:, 0], axis=1, keepdims=True)
    aoa = -legs[:, -1] / np.linalg.norm(legs[:, -1], axis=1, keepdims=True)
    if strict:
        check_reflection_paths(geom, chain, np.where(kinds == REFLECTION, ident, -9), kinds)

    def materialize(sel: np.ndarray) -> Detail:
        return Detail(np.full(len(sel), q, np.int8), kinds_p[sel], pts[sel], aod[sel], aoa[sel])

    return PathGroup(
        link=link,
        gain=gain,
        length_m=length,
        n_interactions=np.full(n, q, np.int8),
        materialize=materialize,
        diffracted=True,
    )


def diffraction_groups_reference(
    geom: Geometry,
    tx: np.ndarray,
    rx: np.ndarray,
    max_refl: int,
    max_diff: int,
    depth: int,
    codes,
    p0,
    nrm,
    occluded_any,
    strict: bool = False,
) -> list[PathGroup]:
    """Steps 1-6 for every edge (pair) and facet sequences; ``occluded_any(p, q)`` is the
    brute-force 2D leg occlusion. One group per (edges, sequences) combination."""
    n_fac = len(codes)
    seqs = {m: list(_sequences(n_fac, m)) for m in range(max_refl + 1)}
    # RX images through each sequence after the last edge (reversed), shared by all edges.
    rx_img = {s: _image_chain(rx, s[::-1], p0, nrm) for m in seqs for s in seqs[m]}
    groups = []
    txs = np.broadcast_to(tx, (1, 3))
    for e in range(len(geom.wedge_pos)):
        pe = geom.wedge_pos[e]
        for m1 in range(max_refl + 1):
            for s1 in seqs[m1]:
                if not _edge_in_front(pe, s1[::-1], codes, p0, nrm):
                    continue
                img1, ok1 = _image_chain(txs, s1, p0, nrm)
                if not ok1[0]:
                    continue
                for m2 in range(max_refl - m1 + 1):
                    for s2 in seqs[m2]:
                        if not _edge_in_front(pe, s2, codes, p0, nrm):
                            continue
                        g = _single(
                            geom,
                            tx,
                            rx,
                            e,
                            pe,
                            s1,
                            s2,
                            img1,
                            rx_img[s2],
                            codes,
                            p0,
                            nrm,
                            occluded_any,
                            max_refl,
                            depth,
                            strict,
                        )
                        if g is not None:
                            groups.append(g)
    if max_diff >= 2:
        groups += _double(
            geom, tx, rx, seqs, rx_img, codes, p0, nrm, occluded_any, max_refl, depth, strict
        )
    return groups


def _edge_in_front(pe: np.ndarray, facets, codes, p0, nrm) -> bool:
    """The images of the vertical edge at ``pe`` (2,) through ``facets`` are each strictly in
    front of the next facet (walls: a condition on xy only; a floor or ceiling always faces a
    vertical edge and mirrors it onto itself in xy)."""
    x = np.asarray(pe, dtype=np.float64)
    for f in facets:
        if codes[f] >= 0:
            h = (x - p0[f][:2]) @ nrm[f][:2]
            if h <= SIDE_EPS_M:
                return False
            x = x - 2.0 * h * nrm[f][:2]
    return True


def _single(
    geom, tx, rx, e, pe, s1, s2, img1, rx_img, codes, p0, nrm, occ, max_refl, depth, strict
):
    img2, ok = rx_img
    if not ok.any():
        return None
    h, n_rx = geom.height_m, len(rx)
    i1 = img1[0, -1]
    j = img2[:, -1]
    r1 = np.hypot(*(pe - i1[:2]))
    r2 = np.hypot(j[:, 0] - pe[0], j[:, 1] - pe[1])
    z = np.zeros(n_rx)
    live = np.flatnonzero(ok)
    z[live] = _root_1d(r1, i1[2], r2[live], j[live, 2])
    ok = ok & (z >= 0.0) & (z <= h)
    p = np.column_stack([np.broadcast_to(pe, (n_rx, 2)), z])
    pts1, ok1 = _backtrack(
        geom, p, np.broadcast_to(img1, (n_rx, *img1.shape[1:])), s1, codes, p0, nrm
    )
    ok &= ok1
    imgp, okp = _image_chain(p, s2, p0, nrm)
    ok &= okp
    pts2, ok2 = _backtrack(geom, rx, imgp, s2, codes, p0, nrm)
    ok &= ok2
    idx = np.flatnonzero(ok)
    if len(idx) == 0:
        return None
    txb = np.broadcast_to(tx, (len(idx), 1, 3))
    chain = np.concatenate([txb, pts1[idx], p[idx, None], pts2[idx], rx[idx, None]], axis=1)
    m1 = len(s1)
    good, _, _ = _edge_ok(geom, e, chain[:, m1], chain[:, m1 + 1], chain[:, m1 + 2])
    for leg in range(chain.shape[1] - 1):
        good &= ~occ(chain[:, leg, :2], chain[:, leg + 1, :2])
    idx, chain = idx[good], chain[good]
    q = chain.shape[1] - 2
    kinds = np.full((len(idx), q), REFLECTION, np.int8)
    kinds[:, m1] = DIFFRACTION
    ident = np.array([codes[f] for f in s1] + [e] + [codes[f] for f in s2], dtype=np.int64)
    ident = np.broadcast_to(ident, kinds.shape)
    return _group(geom, tx, rx, idx, chain, kinds, ident, max_refl, depth, strict)


def _double(geom, tx, rx, seqs, rx_img, codes, p0, nrm, occ, max_refl, depth, strict):
    """Two edges e1 != e2 with facet sequences s1, s2, s3 (before, between, after)."""
    groups = []
    h = geom.height_m
    n_rx = len(rx)
    txs = np.broadcast_to(tx, (1, 3))
    n_e = len(geom.wedge_pos)
    for e1, e2 in itertools.product(range(n_e), repeat=2):
        if e1 == e2:
            continue
        p1, p2 = geom.wedge_pos[e1], geom.wedge_pos[e2]
        for m1 in range(max_refl + 1):
            for s1 in seqs[m1]:
                if not _edge_in_front(p1, s1[::-1], codes, p0, nrm):
                    continue
                img1, ok1 = _image_chain(txs, s1, p0, nrm)
                if not ok1[0]:
                    continue
                i1 = img1[0, -1]
                for m2 in range(max_refl - m1 + 1):
                    for s2 in seqs[m2]:
                        if not (
                            _edge_in_front(p1, s2, codes, p0, nrm)
                            and _edge_in_front(p2, s2[::-1], codes, p0, nrm)
                        ):
                            continue
                        # Mirror image of the second edge point through s2 reversed: xy fixed,
                        # z -> sig z + c12.
                        probe = np.array([[p2[0], p2[1], 0.0], [p2[0], p2[1], 1.0]])
                        im, _ = _image_chain(probe, s2[::-1], p0, nrm)
                        k0, k1 = im[0, -1], im[1, -1]
                        sig, c12 = k1[2] - k0[2], k0[2]
                        r12 = np.hypot(k0[0] - p1[0], k0[1] - p1[1])
                        for m3 in range(max_refl - m1 - m2 + 1):
                            for s3 in seqs[m3]:
                                if not _edge_in_front(p2, s3, codes, p0, nrm):
                                    continue
                                img3, ok = rx_img[s3]
                                ok = ok.copy()
                                if not ok.any():
                                    continue
                                j = img3[:, -1]
                                r1 = np.hypot(*(p1 - i1[:2]))
                                r2 = np.hypot(j[:, 0] - p2[0], j[:, 1] - p2[1])
                                za, zb = _root_2d(r1, i1[2], r12, sig, c12, r2, j[:, 2], h)
                                ok &= (za >= 0) & (za <= h) & (zb >= 0) & (zb <= h)
                                pa = np.column_stack([np.broadcast_to(p1, (n_rx, 2)), za])
                                pb = np.column_stack([np.broadcast_to(p2, (n_rx, 2)), zb])
                                ia = np.broadcast_to(img1, (n_rx, *img1.shape[1:]))
                                q1, o1 = _backtrack(geom, pa, ia, s1, codes, p0, nrm)
                                ima, oa = _image_chain(pa, s2, p0, nrm)
                                q2, o2 = _backtrack(geom, pb, ima, s2, codes, p0, nrm)
                                imb, ob = _image_chain(pb, s3, p0, nrm)
                                q3, o3 = _backtrack(geom, rx, imb, s3, codes, p0, nrm)
                                ok &= o1 & oa & o2 & ob & o3
                                idx = np.flatnonzero(ok)
                                if len(idx) == 0:
                                    continue
                                txb = np.broadcast_to(tx, (len(idx), 1, 3))
                                chain = np.concatenate(
                                    [
                                        txb,
                                        q1[idx],
                                        pa[idx, None],
                                        q2[idx],
                                        pb[idx, None],
                                        q3[idx],
                                        rx[idx, None],
                                    ],
                                    axis=1,
                                )
                                a, b = len(s1) + 1, len(s1) + len(s2) + 2
                                g1, _, _ = _edge_ok(
                                    geom, e1, chain[:, a - 1], chain[:, a], chain[:, a + 1]
                                )
                                g2, _, _ = _edge_ok(
                                    geom, e2, chain[:, b - 1], chain[:, b], chain[:, b + 1]
                                )
                                good = g1 & g2
                                for leg in range(chain.shape[1] - 1):
                                    good &= ~occ(chain[:, leg, :2], chain[:, leg + 1, :2])
                                idx, chain = idx[good], chain[good]
                                q = chain.shape[1] - 2
                                kinds = np.full((len(idx), q), REFLECTION, np.int8)
                                kinds[:, a - 1] = DIFFRACTION
                                kinds[:, b - 1] = DIFFRACTION
                                ident = np.array(
                                    [codes[f] for f in s1]
                                    + [e1]
                                    + [codes[f] for f in s2]
                                    + [e2]
                                    + [codes[f] for f in s3],
                                    dtype=np.int64,
                                )
                                g = _group(
                                    geom,
                                    tx,
                                    rx,
                                    idx,
                                    chain,
                                    kinds,
                                    np.broadcast_to(ident, kinds.shape),
                                    max_refl,
                                    depth,
                                    strict,
                                )
                                if g is not None:
                                    groups.append(g)
    return groups
