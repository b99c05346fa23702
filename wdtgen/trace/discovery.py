"""Candidate discovery: which wall sequences can a specular path from the TX follow?

Exhaustive enumeration explodes (W^m sequences), so the Embree engine shoots rays instead:

1. Shoot ``n_rays`` horizontal rays from the TX at uniformly spaced azimuths (mid height, walls-only
   mesh; 2.5D: the horizontal projection of every specular path is such a ray).
2. Bounce each ray specularly on the walls it hits, up to ``max_order`` walls; a ray that hits a wall
   from behind (TX outside the free region) stops. Each ray yields a wall sequence; all its prefixes
   are candidates.
3. Bisection refinement: wherever two neighbouring rays disagree on their sequence, a beam boundary
   (a wall end) lies between them; shoot the mid azimuth, ``refine_levels`` times. Beams thinner than
   the base spacing are found this way; between two rays that agree no wall can hide unless it is
   shorter than the ray spacing times the unfolded distance (< 1 cm for the defaults).
4. Unique sequences per order, sorted lexicographically (deterministic, independent of threads).

Every valid path of order m is itself such a ray, so its sequence is found unless its beam is
narrower than the refined spacing. The image method (``image2d.py``) then verifies each candidate
exactly; discovery only decides which sequences are tried.
"""

from __future__ import annotations

import numpy as np

from .geometry import Geometry, WallRays

#: Bisection levels of step 3.
REFINE_LEVELS = 10
#: Offset of a bounced ray's origin off the wall, along its normal [m].
_BOUNCE_OFFSET_M = 1e-5


def shoot(
    rays: WallRays, geom: Geometry, tx_xy: np.ndarray, azimuth: np.ndarray, max_order: int
) -> np.ndarray:
    """(N, max_order) int32 wall sequences of rays from ``tx_xy`` at ``azimuth (N,)`` [rad], -1 padded."""
    n = len(azimuth)
    seq = np.full((n, max_order), -1, dtype=np.int32)
    o = np.broadcast_to(np.asarray(tx_xy, dtype=np.float64), (n, 2)).copy()
    d = np.stack([np.cos(azimuth), np.sin(azimuth)], axis=1)
    act = np.arange(n)
    for m in range(max_order):
        if len(act) == 0:
            break
        wall, t = rays.first_hit(o[act], d[act])
        hit = wall >= 0
        act, wall, t = act[hit], wall[hit], t[hit]
        nrm = geom.n[wall]
        dd = d[act]
        cos = (dd * nrm).sum(axis=1)
        front = cos < 0.0
        act, wall, t, nrm, dd, cos = (
            act[front],
            wall[front],
            t[front],
            nrm[front],
            dd[front],
            cos[front],
        )
        seq[act, m] = wall
        o[act] = o[act] + t[:, None] * dd + _BOUNCE_OFFSET_M * nrm
        d[act] = dd - 2.0 * cos[:, None] * nrm
    return seq


def discover_sequences(
    rays: WallRays,
    geom: Geometry,
    tx_xy: np.ndarray,
    max_order: int,
    n_rays: int,
    refine_levels: int = REFINE_LEVELS,
) -> list[np.ndarray]:
    """Candidate wall sequences from ``tx_xy`` (2,): element m-1 is (S_m, m) int32, sorted, unique."""
    if max_order == 0:
        return []
    az = (np.arange(n_rays, dtype=np.float64) + 0.5) * (2.0 * np.pi / n_rays)
    seq = shoot(rays, geom, tx_xy, az, max_order)
    all_seq = [seq]
    for _ in range(refine_levels):
        # Neighbours (cyclic) that disagree anywhere in their sequence -> shoot the mid azimuth.
        order = np.argsort(az, kind="stable")
        az, seq = az[order], seq[order]
        nxt = np.roll(np.arange(len(az)), -1)
        differ = np.any(seq != seq[nxt], axis=1)
        if not differ.any():
            break
        a0, a1 = az[differ], az[nxt[differ]]
        a1 = np.where(a1 < a0, a1 + 2.0 * np.pi, a1)
        mid = np.mod(0.5 * (a0 + a1), 2.0 * np.pi)
        new = shoot(rays, geom, tx_xy, mid, max_order)
        az = np.concatenate([az, mid])
        seq = np.concatenate([seq, new])
        all_seq.append(new)
    seq = np.concatenate(all_seq)
    return [
        _unique_rows(seq[seq[:, m - 1] >= 0, :m], geom.n_walls) for m in range(1, max_order + 1)
    ]


def _unique_rows(rows: np.ndarray, n_walls: int) -> np.ndarray:
    """Unique rows of ``rows (N, m)`` int32 in lexicographic order."""
    m = rows.shape[1]
    if len(rows) == 0:
        return np.zeros((0, m), dtype=np.int32)
    if float(n_walls) ** m < 2.0**62:
        key = np.zeros(len(rows), dtype=np.int64)
        for j in range(m):
            key = key * n_walls + rows[:, j]
        _, first = np.unique(key, return_index=True)
        return np.ascontiguousarray(rows[first], dtype=np.int32)
    return np.unique(rows, axis=0).astype(np.int32)
