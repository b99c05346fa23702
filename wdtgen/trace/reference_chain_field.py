"""The oracle's field of one 3D diffracted chain (``reference_diffraction.py`` step 6, numpy): Jones
tracking through reflections and UTD edges with the distance parameter and spreading from the 3D
leg lengths.
"""

from __future__ import annotations

import numpy as np

from . import field
from .checks import CEILING_CODE, FLOOR_CODE
from .coefficients import utd_wedge_coefficients
from .geometry import Geometry, ccw_angle
from .paths import DIFFRACTION, REFLECTION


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
