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

from .assemble import Detail, PathGroup
from .checks import check_reflection_paths
from .config import SIDE_EPS_M
from .geometry import Geometry
from .paths import DIFFRACTION, REFLECTION
from .reference_chain_field import chain_field
from .reference_roots import _edge_ok, _image_chain, _root_1d, _root_2d, _sequences, backtrack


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
    pts1, ok1 = backtrack(
        geom, p, np.broadcast_to(img1, (n_rx, *img1.shape[1:])), s1, codes, p0, nrm
    )
    ok &= ok1
    imgp, okp = _image_chain(p, s2, p0, nrm)
    ok &= okp
    pts2, ok2 = backtrack(geom, rx, imgp, s2, codes, p0, nrm)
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
                                q1, o1 = backtrack(geom, pa, ia, s1, codes, p0, nrm)
                                ima, oa = _image_chain(pa, s2, p0, nrm)
                                q2, o2 = backtrack(geom, pb, ima, s2, codes, p0, nrm)
                                imb, ob = _image_chain(pb, s3, p0, nrm)
                                q3, o3 = backtrack(geom, rx, imb, s3, codes, p0, nrm)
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
