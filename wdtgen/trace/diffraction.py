"""UTD edge diffraction on the vertical wedges of the walls (TX -> edge -> RX, plus floor/ceiling).

Wedges are the ring vertices where the free-space angle exceeds pi (``geometry.wedges``): convex
corners, wall ends and door frames, each a vertical edge from z = 0 to z = H. Steps:

1. TX side: incidence angle ``phi_i`` measured counter-clockwise from the 0-face through free
   space; a wedge counts when ``0 < phi_i < n pi`` and the TX sees the edge (occlusion query
   TX -> edge, which by 2.5D holds at every height).
2. Per receiver: ``phi_d`` likewise, ``0 < phi_d < n pi``, and the edge sees the RX. (On a face,
   phi = 0 or n pi, the soft coefficient vanishes; excluding both ends on both sides keeps the
   path set reciprocal for points exactly on a face's extension, common on lattice grids.)
3. Diffraction point on the edge from the Keller cone: with horizontal distances ``d_i``, ``d_d``
   the unfolded TX-edge-RX line is straight, so ``z_D = z_tx + (z_rx - z_tx) d_i / (d_i + d_d)``;
   ``s' = |D - TX|``, ``s = |RX - D|``, ``cos beta0 = (z_D - z_tx) / s'``.
4. Field: ``a = lambda / (4 pi s') D_s A(s', s) e^{-jk(s' + s)}`` (``diffracted_field_gain``) with
   the soft coefficient ``D_s`` of ``utd_wedge_coefficients`` (Kouyoumjian-Pathak, lossy faces by
   the reciprocal variant of the Luebbers heuristic with the two walls' permittivities).
   Polarisation: for a vertical edge the unit vector beta0_hat lies in the plane of the edge and
   the ray, so it *is* the vertical-polarisation vector of an isotropic vertically polarised
   antenna at every elevation: the soft coefficient applies exactly and the diffracted field
   couples fully into the vertically polarised RX.
5. Vertical companions: the floor/ceiling images of the RX (``geometry.image_height``, k = 1 ..
   ``max_vertical`` bounces, floor-first and ceiling-first) are diffracted by the same edge: in
   the unfolded (s, z) plane the path is again a straight line, so steps 3-4 apply with the image
   height, times the TM slab coefficient of each bounce at the common elevation (for a vertical
   edge and vertical-plane bounces this scalar product is the exact polarisation transfer).
   Without them every floor/ceiling-bounced GO ray would switch off at its own shadow boundary
   with nothing to fill the shadow. Bounces are ordered along the path by arclength.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .assemble import Detail, PathGroup
from .checks import check_reflection_paths
from .coefficients import (
    diffracted_field_gain,
    slab_coefficients,
    utd_distance_parameter,
    utd_wedge_coefficients,
)
from .geometry import Geometry, ccw_angle, crossing_heights, fold_height, image_height
from .paths import DIFFRACTION, REFLECTION

#: Receivers closer than this to an edge (horizontally) get no diffracted path from it [m].
_MIN_EDGE_DISTANCE_M = 1e-6
#: Angles closer than this to a face (phi = 0 or n pi) count as on the face: no diffraction [rad].
_PHI_EPS = 1e-9


def visible_wedges(
    geom: Geometry, tx: np.ndarray, occluded: Callable[[np.ndarray, np.ndarray], np.ndarray]
) -> tuple[np.ndarray, np.ndarray]:
    """Step 1: indices (E_v,) of wedges lit by the TX and their incidence angles phi_i [rad]."""
    if len(geom.wedge_pos) == 0:
        return np.zeros(0, np.int64), np.zeros(0)
    d = tx[None, :2] - geom.wedge_pos
    dist = np.hypot(d[:, 0], d[:, 1])
    phi_i = ccw_angle(geom.wedge_u0, d)
    ok = (
        (dist > _MIN_EDGE_DISTANCE_M)
        & (phi_i > _PHI_EPS)
        & (phi_i < geom.wedge_n * np.pi - _PHI_EPS)
    )
    idx = np.flatnonzero(ok)
    vis = ~occluded(np.broadcast_to(tx[:2], (len(idx), 2)).copy(), geom.wedge_pos[idx])
    idx = idx[vis]
    return idx, phi_i[idx]


def diffraction_groups(
    geom: Geometry,
    tx: np.ndarray,
    rx: np.ndarray,
    wedge_idx: np.ndarray,
    phi_i: np.ndarray,
    occluded: Callable[[np.ndarray, np.ndarray], np.ndarray],
    depth: int,
    max_vertical: int = 0,
    strict: bool = False,
) -> list[PathGroup]:
    """Steps 2-5 for the receivers ``rx (L, 3)``: one :class:`PathGroup` per vertical variant
    (k = 0 .. ``max_vertical`` floor/ceiling bounces, floor-first and ceiling-first)."""
    n_e, n_r = len(wedge_idx), len(rx)
    e_rep = np.repeat(np.arange(n_e), n_r)
    r_rep = np.tile(np.arange(n_r, dtype=np.int64), n_e)
    w = wedge_idx[e_rep]
    pos = geom.wedge_pos[w]
    d = rx[r_rep, :2] - pos
    d_d = np.hypot(d[:, 0], d[:, 1])
    phi_d = ccw_angle(geom.wedge_u0[w], d)
    ok = (
        (d_d > _MIN_EDGE_DISTANCE_M)
        & (phi_d > _PHI_EPS)
        & (phi_d < geom.wedge_n[w] * np.pi - _PHI_EPS)
    )
    idx = np.flatnonzero(ok)
    # Always query towards the edge (as for the TX): the same (point, edge) pair gets the same
    # float32 answer whichever end is the TX, which keeps grazing legs reciprocal.
    idx = idx[~occluded(rx[r_rep[idx], :2], pos[idx])]
    e_rep, r_rep, w, pos = e_rep[idx], r_rep[idx], w[idx], pos[idx]
    d_d, phi_d = d_d[idx], phi_d[idx]
    d_i = np.hypot(tx[0] - pos[:, 0], tx[1] - pos[:, 1])
    groups = []
    for k in range(max_vertical + 1):
        for up in (False, True) if k else (False,):
            groups.append(
                _variant(
                    geom, tx, rx, e_rep, r_rep, w, pos, d_i, d_d, phi_i, phi_d, k, up, depth, strict
                )
            )
    return groups


def _variant(geom, tx, rx, e_rep, r_rep, w, pos, d_i, d_d, phi_i, phi_d, k, up, depth, strict):
    h = geom.height_m
    zt = float(tx[2])
    z_img = image_height(rx[r_rep, 2], k, up, h)
    l2 = d_i + d_d
    dz = z_img - zt
    z_unf = zt + dz * d_i / l2  # step 3 in the unfolded (s, z) plane
    s_i = np.hypot(d_i, z_unf - zt)
    s_d = np.hypot(d_d, z_img - z_unf)
    length = s_i + s_d
    beta0 = np.arccos(np.clip((z_unf - zt) / s_i, -1.0, 1.0))
    big_l = utd_distance_parameter(s_i, s_d, beta0)
    d_soft, _ = utd_wedge_coefficients(
        geom.wedge_n[w],
        geom.wavenumber,
        big_l,
        phi_i[e_rep],
        phi_d,
        beta0,
        eta_0face=geom.wall_eta[geom.wedge_wall0[w]],
        eta_nface=geom.wall_eta[geom.wedge_walln[w]],
        face_angle="reciprocal",
    )
    gain = diffracted_field_gain(d_soft, s_i, s_d, geom.wavenumber)
    heights, codes = crossing_heights(k, up, h)
    if k:
        cos_v = np.abs(dz) / length
        r_f = slab_coefficients(geom.floor_eta, geom.floor_thickness, geom.frequency_hz, cos_v)[1]
        r_c = slab_coefficients(geom.ceiling_eta, geom.ceiling_thickness, geom.frequency_hz, cos_v)[
            1
        ]
        for code in codes:
            gain = gain * (r_f if code == -1 else r_c)

    def build(sel: np.ndarray):
        n = len(sel)
        p_tx = np.broadcast_to(tx[:2], (n, 2))
        p_e, p_r = pos[sel], rx[r_rep[sel], :2]
        li, l2s, dzs = d_i[sel], l2[sel], dz[sel]
        edge = np.concatenate([p_e, fold_height(z_unf[sel], h)[:, None]], axis=1)
        if k:
            # Bounces in path order (their arclengths increase with c); the edge slots in at
            # the number of bounces before it.
            with np.errstate(divide="ignore", invalid="ignore"):
                s_c = l2s[:, None] * (heights[None, :] - zt) / dzs[:, None]
            first = s_c < li[:, None]
            f1 = np.where(first, s_c / li[:, None], (s_c - li[:, None]) / d_d[sel, None])
            a = np.where(first[:, :, None], p_tx[:, None], p_e[:, None])
            b = np.where(first[:, :, None], p_e[:, None], p_r[:, None])
            xy = a + f1[:, :, None] * (b - a)
            z = np.broadcast_to(np.where(codes == -1, 0.0, h), (n, k))
            bounce = np.concatenate([xy, z[:, :, None]], axis=2)
            cols = np.arange(k + 1)[None, :]
            at = first.sum(axis=1)[:, None]
            is_edge = cols == at
            src = np.clip(cols - (cols > at), 0, k - 1)
            gathered = np.take_along_axis(bounce, src[:, :, None], axis=1)
            pts = np.where(is_edge[:, :, None], edge[:, None, :], gathered)
            kinds = np.where(is_edge, DIFFRACTION, REFLECTION).astype(np.int8)
            codes_s = np.where(is_edge, -9, codes[src])
        else:
            pts = edge[:, None, :]
            kinds = np.full((n, 1), DIFFRACTION, dtype=np.int8)
            codes_s = np.full((n, 1), -9, dtype=np.int64)
        hf = (l2s / length[sel])[:, None]
        vz = dzs / length[sel]
        u_i = (p_e - p_tx) / li[:, None]
        u_d = (p_e - p_r) / d_d[sel, None]
        aod = np.concatenate([u_i * hf, vz[:, None]], axis=1)
        aoa = np.concatenate([u_d * hf, (-vz * (-1.0) ** k)[:, None]], axis=1)
        return pts, kinds, codes_s, aod, aoa

    def materialize(sel: np.ndarray) -> Detail:
        pts, kinds, _, aod, aoa = build(sel)
        return Detail(np.full(len(sel), kinds.shape[1], dtype=np.int8), kinds, pts, aod, aoa)

    if strict and len(r_rep):
        pts, kinds, codes_s, _, _ = build(np.arange(len(r_rep)))
        chain = np.concatenate(
            [np.broadcast_to(tx, (len(r_rep), 1, 3)), pts, rx[r_rep][:, None]], axis=1
        )
        check_reflection_paths(geom, chain, codes_s, kinds)
    n_int = np.full(len(r_rep), 1 + k, dtype=np.int8)
    return PathGroup(
        link=r_rep, gain=gain, length_m=length, n_interactions=n_int, materialize=materialize
    )
