"""The oracle's 3D geometry of diffracted chains (``reference_diffraction.py`` steps 1-4): facet
sequences, mirror images, the Fermat roots of the diffraction heights (bisection for one edge,
damped Newton for two), back-tracking and the edge conditions.
"""

from __future__ import annotations

import itertools

import numpy as np

from .checks import inside_free_region
from .config import CONTAINMENT_EPS_M, MIN_EDGE_DISTANCE_M, PHI_EPS, SIDE_EPS_M
from .geometry import ccw_angle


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


def backtrack(geom, end: np.ndarray, imgs: np.ndarray, seq, codes, p0, nrm):
    """Reflection points (N, m, 3) of the chain source -> seq -> end, source images
    ``imgs (N, m + 1, 3)``; (N,) bool valid: each point strictly between its neighbours and
    inside its facet (``reference._sequence_group`` step 3, the diffracted chains' step 3)."""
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
