"""Strict-mode invariants of traced paths (switched on by ``TraceConfig(strict=True)`` in tests).

At every reflection vertex P of every path (previous point A, next point B, facet normal n):

1. Law of reflection in vector form: ``unit(B - P) == r(unit(P - A))`` with
   ``r(d) = d - 2 (d . n) n`` (equal angles *and* coplanarity), within ``STRICT_ANGLE_TOL``.
2. Both neighbours strictly in front of the facet (the path bounces off its free side).
3. Containment: on a wall, P lies on the wall's plane within its segment and 0 <= z <= H; on the
   floor (z = 0) or ceiling (z = H), P lies inside the free region (even-odd rule over all rings).
Transmission points must lie on their wall (steps 3 only).
"""

from __future__ import annotations

import numpy as np

from .config import STRICT_ANGLE_TOL
from .geometry import Geometry
from .paths import REFLECTION, TRANSMISSION

#: Facet codes of the horizontal facets in per-interaction facet arrays (walls are >= 0).
FLOOR_CODE, CEILING_CODE = -1, -2
#: Position tolerance of the containment checks [m].
POSITION_TOL_M = 1e-6


class StrictCheckError(AssertionError):
    """A traced path violates the law of reflection or facet containment (a tracer bug)."""


def inside_free_region(geom: Geometry, xy: np.ndarray) -> np.ndarray:
    """(N,) bool: points ``xy (N, 2)`` inside the free region (even-odd rule over the wall rings)."""
    px, py = xy[:, 0:1], xy[:, 1:2]
    ax, ay, bx, by = geom.a[:, 0], geom.a[:, 1], geom.b[:, 0], geom.b[:, 1]
    straddle = (ay > py) != (by > py)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_cross = ax + (py - ay) * (bx - ax) / (by - ay)
    return (np.sum(straddle & (px < x_cross), axis=1) % 2) == 1


def facet_normals(geom: Geometry, codes: np.ndarray) -> np.ndarray:
    """(..., 3) unit normals into the room of facet ``codes`` (walls >= 0, FLOOR_CODE, CEILING_CODE)."""
    nrm = np.zeros((*codes.shape, 3))
    wall = codes >= 0
    nrm[wall, :2] = geom.n[codes[wall]]
    nrm[codes == FLOOR_CODE, 2] = 1.0
    nrm[codes == CEILING_CODE, 2] = -1.0
    return nrm


def check_reflection_paths(
    geom: Geometry, chain: np.ndarray, codes: np.ndarray, kinds: np.ndarray
) -> None:
    """Raise :class:`StrictCheckError` unless every vertex of every path satisfies the invariants.

    chain (N, q + 2, 3) [m]: TX, q interaction points, RX; codes (N, q) facet of each interaction;
    kinds (N, q) REFLECTION / TRANSMISSION / -1 (padding, ignored).
    """
    problems = []
    h = geom.height_m
    for i in range(codes.shape[1]):
        p = chain[:, i + 1]
        code = codes[:, i]
        refl = kinds[:, i] == REFLECTION
        on_facet = refl | (kinds[:, i] == TRANSMISSION)
        if not on_facet.any():
            continue
        nrm = facet_normals(geom, code)
        if refl.any():
            a, b = chain[refl, i], chain[refl, i + 2]
            pp, nn = p[refl], nrm[refl]
            d_in = (pp - a) / np.linalg.norm(pp - a, axis=1, keepdims=True)
            d_out = (b - pp) / np.linalg.norm(b - pp, axis=1, keepdims=True)
            mirrored = d_in - 2.0 * (d_in * nn).sum(axis=1, keepdims=True) * nn
            err = np.linalg.norm(d_out - mirrored, axis=1)
            if np.any(err > STRICT_ANGLE_TOL):
                problems.append(
                    f"law of reflection violated at vertex {i} (max error {err.max():.3g})"
                )
            front = np.minimum(((a - pp) * nn).sum(axis=1), ((b - pp) * nn).sum(axis=1))
            if np.any(front <= 0.0):
                problems.append(f"vertex {i}: a neighbour is not in front of the facet")
        wall = on_facet & (code >= 0)
        if wall.any():
            w = code[wall]
            rel = p[wall, :2] - geom.a[w]
            off = np.abs((rel * geom.n[w]).sum(axis=1))
            t = (rel * geom.u[w]).sum(axis=1)
            z = p[wall, 2]
            bad = (
                (off > POSITION_TOL_M)
                | (t < -POSITION_TOL_M)
                | (t > geom.length[w] + POSITION_TOL_M)
                | (z < -POSITION_TOL_M)
                | (z > h + POSITION_TOL_M)
            )
            if bad.any():
                problems.append(f"vertex {i}: {int(bad.sum())} wall points outside their wall")
        for fc, z0 in ((FLOOR_CODE, 0.0), (CEILING_CODE, h)):
            sel = refl & (code == fc)
            if sel.any():
                zbad = np.abs(p[sel, 2] - z0) > POSITION_TOL_M
                inside = inside_free_region(geom, p[sel, :2])
                if zbad.any() or not inside.all():
                    problems.append(f"vertex {i}: floor/ceiling point off its facet")
    if problems:
        raise StrictCheckError("; ".join(problems))
