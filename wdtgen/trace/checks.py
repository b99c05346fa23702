"""Strict-mode invariants of traced paths (switched on by ``TraceConfig(strict=True)`` in tests).

At every reflection vertex P of every path (previous point A, next point B, facet normal n):

1. Law of reflection in vector form: ``unit(B - P) == r(unit(P - A))`` with
   ``r(d) = d - 2 (d . n) n`` (equal angles *and* coplanarity), within ``STRICT_ANGLE_TOL``.
2. Both neighbours strictly in front of the facet (the path bounces off its free side).
3. Containment: on a wall, P lies on the wall's plane within its segment and 0 <= z <= H; on the
   floor (z = 0) or ceiling (z = H), P lies inside the free region (even-odd rule over all rings).
Transmission points must lie on their wall (step 3 only); at a diffraction vertex (a vertical
edge) the Keller cone law holds: the leg after it has the same elevation as the leg before.
"""

from __future__ import annotations

import numpy as np

from .config import STRICT_ANGLE_TOL
from .geometry import Geometry
from .paths import DIFFRACTION, REFLECTION, TRANSMISSION

#: Facet codes of the horizontal facets in per-interaction facet arrays (walls are >= 0).
FLOOR_CODE, CEILING_CODE = -1, -2
#: Position tolerance of the containment checks [m].
POSITION_TOL_M = 1e-6


class StrictCheckError(AssertionError):
    """A traced path violates the law of reflection or facet containment (a tracer bug)."""


def inside_free_region(geom: Geometry, xy: np.ndarray) -> np.ndarray:
    """(N,) bool: points ``xy (N, 2)`` inside the free region (even-odd rule over all rings)."""
    px, py = xy[:, 0:1], xy[:, 1:2]
    ax, ay, bx, by = geom.a[:, 0], geom.a[:, 1], geom.b[:, 0], geom.b[:, 1]
    straddle = (ay > py) != (by > py)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_cross = ax + (py - ay) * (bx - ax) / (by - ay)
    return (np.sum(straddle & (px < x_cross), axis=1) % 2) == 1


def distance_to_walls(geom: Geometry, xy: np.ndarray) -> np.ndarray:
    """(N,) float64 [m]: distance of the points ``xy (N, 2)`` to the nearest wall segment."""
    rel = xy[:, None, :] - geom.a[None]
    t = np.clip((rel * geom.u[None]).sum(axis=2), 0.0, geom.length[None])
    near = geom.a[None] + t[:, :, None] * geom.u[None]
    return np.linalg.norm(xy[:, None, :] - near, axis=2).min(axis=1)


def facet_normals(geom: Geometry, codes: np.ndarray) -> np.ndarray:
    """(..., 3) unit normals into the room of facet ``codes`` (walls >= 0, FLOOR/CEILING_CODE)."""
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
    kinds (N, q) REFLECTION / TRANSMISSION / -1 (padding, ignored). Coincident consecutive
    vertices (a bounce exactly on the edge between two facets, e.g. where a wall meets the floor)
    are checked as one composite reflection: the direction is propagated through every facet of
    the run and compared with the next leg of non-zero length.
    """
    problems = []
    h = geom.height_m
    legs = np.diff(chain, axis=1)
    leg_len = np.linalg.norm(legs, axis=2)
    real = leg_len > POSITION_TOL_M
    unit = legs / np.where(real, leg_len, 1.0)[:, :, None]
    d_cur = unit[:, 0].copy()
    free = np.zeros(len(chain), dtype=bool)
    for i in range(codes.shape[1]):
        p = chain[:, i + 1]
        code = codes[:, i]
        refl = kinds[:, i] == REFLECTION
        on_facet = refl | (kinds[:, i] == TRANSMISSION)
        nrm = facet_normals(geom, code)
        # 1. Law of reflection (vector form), composite over coincident vertices; at a vertical
        # edge the law of diffraction (Keller cone: equal angles with the edge, i.e. equal z).
        dn = (d_cur * nrm).sum(axis=1, keepdims=True)
        d_cur = np.where(refl[:, None], d_cur - 2.0 * dn * nrm, d_cur)
        nxt = real[:, i + 1]
        edge = kinds[:, i] == DIFFRACTION
        err = np.where(nxt & ~edge & ~free, np.linalg.norm(unit[:, i + 1] - d_cur, axis=1), 0.0)
        keller = np.where(nxt & edge, np.abs(unit[:, i + 1, 2] - d_cur[:, 2]), 0.0)
        # An edge point that coincides with the next bounce (the edge's foot on the floor) leaves
        # the direction in between undefined: check again from the next leg of non-zero length.
        free = (edge & ~nxt) | (free & ~nxt)
        if np.any(err > STRICT_ANGLE_TOL):
            problems.append(f"law of reflection violated at vertex {i} (max error {err.max():.3g})")
        if np.any(keller > STRICT_ANGLE_TOL):
            problems.append(f"Keller cone violated at vertex {i} (max error {keller.max():.3g})")
        d_cur = np.where(nxt[:, None], unit[:, i + 1], d_cur)
        # 2. Neighbours in front of the facet (where they are distinct points).
        if refl.any():
            before = ((chain[:, i] - p) * nrm).sum(axis=1)
            after = ((chain[:, i + 2] - p) * nrm).sum(axis=1)
            bad = refl & ((real[:, i] & (before <= 0.0)) | (nxt & (after <= 0.0)))
            if bad.any():
                problems.append(f"vertex {i}: a neighbour is not in front of the facet")
        # 3. Containment.
        wall = on_facet & (code >= 0)
        if wall.any():
            w = code[wall]
            rel = p[wall, :2] - geom.a[w]
            off = np.abs((rel * geom.n[w]).sum(axis=1))
            t = (rel * geom.u[w]).sum(axis=1)
            z = p[wall, 2]
            tol = POSITION_TOL_M
            bad = (off > tol) | (t < -tol) | (t > geom.length[w] + tol) | (z < -tol) | (z > h + tol)
            if bad.any():
                problems.append(f"vertex {i}: {int(bad.sum())} wall points outside their wall")
        for fc, z0 in ((FLOOR_CODE, 0.0), (CEILING_CODE, h)):
            sel = refl & (code == fc)
            if sel.any():
                zbad = np.abs(p[sel, 2] - z0) > POSITION_TOL_M
                xy = p[sel, :2]
                # On the boundary (a bounce on the floor-wall edge) counts as inside.
                inside = inside_free_region(geom, xy)
                if not inside.all():
                    out = ~inside
                    inside[out] = distance_to_walls(geom, xy[out]) < POSITION_TOL_M
                if zbad.any() or not inside.all():
                    problems.append(f"vertex {i}: floor/ceiling point off its facet")
    if problems:
        raise StrictCheckError("; ".join(problems))
