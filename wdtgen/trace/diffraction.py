"""First-order UTD diffraction on the vertical wedges of the walls (TX -> edge -> RX).

Wedges are the ring vertices where the free-space angle exceeds pi (``geometry.wedges``): convex
corners, wall ends and door frames, each a vertical edge from z = 0 to z = H. Steps:

1. TX side: incidence angle ``phi_i`` measured counter-clockwise from the 0-face through free
   space; a wedge counts when ``0 < phi_i < n pi`` and the TX sees the edge (occlusion query
   TX -> edge, which by 2.5D holds at every height).
2. Per receiver: ``phi_d`` likewise, ``0 <= phi_d <= n pi``, and the edge sees the RX.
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
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .assemble import Detail, PathGroup
from .coefficients import diffracted_field_gain, utd_distance_parameter, utd_wedge_coefficients
from .geometry import Geometry, ccw_angle
from .paths import DIFFRACTION

#: Receivers closer than this to an edge (horizontally) get no diffracted path from it [m].
_MIN_EDGE_DISTANCE_M = 1e-6


def visible_wedges(
    geom: Geometry, tx: np.ndarray, occluded: Callable[[np.ndarray, np.ndarray], np.ndarray]
) -> tuple[np.ndarray, np.ndarray]:
    """Step 1: indices (E_v,) of wedges lit by the TX and their incidence angles phi_i [rad]."""
    if len(geom.wedge_pos) == 0:
        return np.zeros(0, np.int64), np.zeros(0)
    d = tx[None, :2] - geom.wedge_pos
    dist = np.hypot(d[:, 0], d[:, 1])
    phi_i = ccw_angle(geom.wedge_u0, d)
    ok = (dist > _MIN_EDGE_DISTANCE_M) & (phi_i > 0.0) & (phi_i < geom.wedge_n * np.pi)
    idx = np.flatnonzero(ok)
    vis = ~occluded(np.broadcast_to(tx[:2], (len(idx), 2)).copy(), geom.wedge_pos[idx])
    idx = idx[vis]
    return idx, phi_i[idx]


def diffraction_group(
    geom: Geometry,
    tx: np.ndarray,
    rx: np.ndarray,
    wedge_idx: np.ndarray,
    phi_i: np.ndarray,
    occluded: Callable[[np.ndarray, np.ndarray], np.ndarray],
    depth: int,
) -> PathGroup:
    """Steps 2-4 for the receivers ``rx (L, 3)``: one :class:`PathGroup` (wedge-major order)."""
    n_e, n_r = len(wedge_idx), len(rx)
    e_rep = np.repeat(np.arange(n_e), n_r)
    r_rep = np.tile(np.arange(n_r, dtype=np.int64), n_e)
    w = wedge_idx[e_rep]
    pos = geom.wedge_pos[w]
    d = rx[r_rep, :2] - pos
    d_d = np.hypot(d[:, 0], d[:, 1])
    phi_d = ccw_angle(geom.wedge_u0[w], d)
    ok = (d_d > _MIN_EDGE_DISTANCE_M) & (phi_d <= geom.wedge_n[w] * np.pi)
    idx = np.flatnonzero(ok)
    idx = idx[~occluded(pos[idx], rx[r_rep[idx], :2])]
    e_rep, r_rep, w, pos, d_d, phi_d = (
        e_rep[idx],
        r_rep[idx],
        w[idx],
        pos[idx],
        d_d[idx],
        phi_d[idx],
    )

    zt = float(tx[2])
    zr = rx[r_rep, 2]
    d_i = np.hypot(tx[0] - pos[:, 0], tx[1] - pos[:, 1])
    z_d = zt + (zr - zt) * d_i / (d_i + d_d)
    s_i = np.hypot(d_i, z_d - zt)
    s_d = np.hypot(d_d, zr - z_d)
    beta0 = np.arccos(np.clip((z_d - zt) / s_i, -1.0, 1.0))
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
    point = np.concatenate([pos, z_d[:, None]], axis=1)

    def materialize(sel: np.ndarray) -> Detail:
        n = len(sel)
        kinds = np.full((n, depth), -1, dtype=np.int8)
        kinds[:, 0] = DIFFRACTION
        pts = np.full((n, depth, 3), np.nan)
        pts[:, 0] = point[sel]
        aod = (point[sel] - tx) / s_i[sel, None]
        aoa = (point[sel] - rx[r_rep[sel]]) / s_d[sel, None]
        return Detail(np.ones(n, dtype=np.int8), kinds, pts, aod, aoa)

    return PathGroup(link=r_rep, gain=gain, length_m=s_i + s_d, materialize=materialize)
