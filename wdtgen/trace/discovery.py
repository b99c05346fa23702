"""Candidate discovery: which wall sequences can a specular path from the TX follow?

Exhaustive enumeration explodes (W^m sequences), so the Embree engine shoots rays instead:

1. Shoot ``n_rays`` horizontal rays from the TX at uniformly spaced azimuths (mid height, walls-only
   mesh; 2.5D: the horizontal projection of every specular path is such a ray).
2. Bounce each ray specularly on the walls it hits, up to ``max_order`` walls; a ray hitting a wall
   from behind (TX outside the free region) stops. Each ray yields a wall sequence; all its prefixes
   are candidates. With transmissions allowed, each free-face hit also spawns a ray through the
   wall (a ray tree per azimuth; transmissions do not enter the sequence, the image method is
   unchanged by a thin slab) and a ray inside an obstacle leaves it at the next back face.
3. Bisection refinement: wherever two neighbouring rays disagree (their trees' order-independent
   64-bit signatures differ), a beam boundary (a wall end) lies between them; shoot the mid
   azimuth, ``refine_levels`` times. Beams thinner
   than the base spacing are found this way; between two rays that agree no wall can hide unless it
   is shorter than the ray spacing times the unfolded distance (< 1 cm for the defaults).
4. Unique sequences per order, sorted lexicographically (deterministic, independent of threads).

Every valid path of order m is itself such a ray, so its sequence is found unless its beam is
narrower than the refined spacing. The image method (``image2d.py``) then verifies each candidate
exactly; discovery only decides which sequences are tried.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .geometry import Geometry, WallRays

#: Bisection levels of step 3.
REFINE_LEVELS = 10
#: Offset of a bounced ray's origin off the wall, along its normal [m].
_BOUNCE_OFFSET_M = 1e-5


def _mix(x: np.ndarray) -> np.ndarray:
    """splitmix64 finaliser (uint64 -> uint64), for order-independent ray signatures."""
    with np.errstate(over="ignore"):
        x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        return x ^ (x >> np.uint64(31))


def shoot(
    rays: WallRays,
    geom: Geometry,
    tx_xy: np.ndarray,
    azimuth: np.ndarray,
    max_order: int,
    max_transmissions: int = 0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Trace rays from ``tx_xy`` at ``azimuth (N,)`` [rad] through up to ``max_order`` bounces.

    With ``max_transmissions`` > 0 every free-face hit also spawns a ray that passes through the
    wall (until the budget is used), and a ray inside an obstacle leaves it at the next (back)
    face. Returns the leaves' wall sequences (n_leaf, max_order) int32 (-1 padded), the ray each
    leaf came from (n_leaf,) int64, and a per-ray signature (N,) uint64 of all its leaves.
    """
    n = len(azimuth)
    o = np.broadcast_to(np.asarray(tx_xy, dtype=np.float64), (n, 2)).copy()
    d = np.stack([np.cos(azimuth), np.sin(azimuth)], axis=1)
    if max_transmissions == 0:
        return _shoot_reflect(rays, geom, o, d, max_order)
    return _shoot_numpy(rays, geom, o, d, max_order, max_transmissions)


def _shoot_numpy(
    rays: WallRays,
    geom: Geometry,
    o: np.ndarray,
    d: np.ndarray,
    max_order: int,
    max_transmissions: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``shoot`` from origins ``o`` (N, 2) along ``d`` (N, 2), any transmission budget, in
    NumPy (without transmissions ``_shoot_reflect`` does the same faster, bitwise)."""
    n = len(o)
    seq = np.full((n, max_order), -1, dtype=np.int32)
    base = np.arange(n, dtype=np.int64)
    m = np.zeros(n, dtype=np.int64)
    tr = np.zeros(n, dtype=np.int64)
    code = np.zeros(n, dtype=np.uint64)
    inside = np.zeros(n, dtype=bool)
    leaves = []
    for _ in range(max_order + 2 * max_transmissions + 1):
        if len(base) == 0:
            break
        wall, t = rays.first_hit(o, d)
        hit = wall >= 0
        w = np.where(hit, wall, 0)
        nrm = geom.n[w]
        cos = (d * nrm).sum(axis=1)
        front = hit & (cos < 0.0)
        leave = hit & ~front & inside  # back face from inside an obstacle: continue outside it
        refl = front & (m < max_order)
        trans = front & (tr < max_transmissions)
        done = ~(refl | trans | leave)
        leaves.append((seq[done], base[done], code[done]))
        p_hit = o + np.where(hit, t, 0.0)[:, None] * d
        parts = []
        if refl.any():
            s2 = seq[refl]  # (a copy: boolean indexing)
            s2[np.arange(refl.sum()), m[refl]] = wall[refl]
            dd = d[refl] - 2.0 * cos[refl, None] * nrm[refl]
            parts.append(
                (
                    p_hit[refl] + _BOUNCE_OFFSET_M * nrm[refl],
                    dd,
                    s2,
                    base[refl],
                    m[refl] + 1,
                    tr[refl],
                    code[refl],
                    np.zeros(refl.sum(), bool),
                )
            )
        for sel, ins in ((trans, True), (leave, False)):
            if sel.any():
                c2 = code[sel]
                if ins:  # encode "transmitted after m reflections" as the next base-(M+2) digit
                    digit = (m[sel] + 1).astype(np.uint64)
                    c2 = c2 * np.uint64(max_order + 2) + digit
                parts.append(
                    (
                        p_hit[sel] + _BOUNCE_OFFSET_M * d[sel],
                        d[sel].copy(),
                        seq[sel],
                        base[sel],
                        m[sel],
                        tr[sel] + (1 if ins else 0),
                        c2,
                        np.full(sel.sum(), ins),
                    )
                )
        if not parts:
            base = base[:0]
            break
        if len(parts) == 1:  # (no transmission: the reflected rays only, no copy)
            o, d, seq, base, m, tr, code, inside = parts[0]
        else:
            o, d, seq, base, m, tr, code, inside = (
                np.concatenate(x) for x in zip(*parts, strict=True)
            )
    if len(base):
        leaves.append((seq, base, code))
    leaf_seq = np.concatenate([x[0] for x in leaves])
    leaf_base = np.concatenate([x[1] for x in leaves])
    leaf_code = np.concatenate([x[2] for x in leaves])
    return leaf_seq, leaf_base, _signatures(leaf_seq, leaf_base, leaf_code, n, max_order)


def _signatures(leaf_seq, leaf_base, leaf_code, n, max_order) -> np.ndarray:
    """(n,) uint64 order-independent signature of each ray's leaves (sequences and codes)."""
    key = np.zeros(len(leaf_seq), dtype=np.uint64)
    with np.errstate(over="ignore"):
        for j in range(max_order):
            key = _mix(key * np.uint64(1_000_003) + (leaf_seq[:, j] + 1).astype(np.uint64))
        key = _mix(key ^ _mix(leaf_code + np.uint64(0x9E3779B97F4A7C15)))
    sig = np.zeros(n, dtype=np.uint64)
    np.add.at(sig, leaf_base, key)
    return sig


def _shoot_reflect(
    rays: WallRays, geom: Geometry, o: np.ndarray, d: np.ndarray, max_order: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``shoot`` without transmissions: one Embree query per bounce, the bookkeeping of each
    bounce in one numba pass (``_bounce``) with the arithmetic of the NumPy expressions of
    ``shoot`` operation by operation, so the rays (and the sequences) are bitwise the same."""
    n = len(o)
    seq = np.full((n, max_order), -1, dtype=np.int32)
    base = np.arange(n, dtype=np.int64)
    o32, d32 = rays._rays(o, d)
    leaves = []
    prim_wall = np.ascontiguousarray(rays._prim_wall, dtype=np.int32)
    for m in range(max_order + 1):
        if len(base) == 0:
            break
        prim, tfar = rays.first_hit_raw(o32, d32)
        o, d, o32, d32, nseq, nbase, lseq, lbase = _bounce(
            o, d, prim, tfar, prim_wall, geom.n, seq, base, m, max_order, _BOUNCE_OFFSET_M,
            rays._z,
        )  # fmt: skip
        leaves.append((lseq, lbase))
        seq, base = nseq, nbase
    leaf_seq = np.concatenate([x[0] for x in leaves])
    leaf_base = np.concatenate([x[1] for x in leaves])
    leaf_code = np.zeros(len(leaf_seq), dtype=np.uint64)
    return leaf_seq, leaf_base, _signatures(leaf_seq, leaf_base, leaf_code, n, max_order)


@nb.njit(cache=True)
def _bounce(o, d, prim, tfar, prim_wall, wall_n, seq, base, m, max_order, offset, z):
    """One bounce of ``_shoot_reflect`` for the rays (o, d) (N, 2) after m reflections with
    Embree's hits (prim, tfar): the reflected rays (origins, directions, float32 rays at height
    z, sequences, base rays) and the rays that end here (their sequences and base rays)."""
    n = len(base)
    refl = np.zeros(n, np.bool_)
    k = 0
    for i in range(n):
        p = prim[i]
        if p >= 0 and m < max_order:
            w = prim_wall[p]
            if w >= 0 and d[i, 0] * wall_n[w, 0] + d[i, 1] * wall_n[w, 1] < 0.0:
                refl[i] = True
                k += 1
    n_o = np.empty((k, 2))
    n_d = np.empty((k, 2))
    o32 = np.empty((k, 3), np.float32)
    d32 = np.zeros((k, 3), np.float32)
    n_seq = np.empty((k, seq.shape[1]), np.int32)
    n_base = np.empty(k, np.int64)
    l_seq = np.empty((n - k, seq.shape[1]), np.int32)
    l_base = np.empty(n - k, np.int64)
    j = 0
    lj = 0
    for i in range(n):
        if refl[i]:
            w = prim_wall[prim[i]]
            nx, ny = wall_n[w, 0], wall_n[w, 1]
            dx, dy = d[i, 0], d[i, 1]
            cos = dx * nx + dy * ny
            t = np.float64(tfar[i])
            px = o[i, 0] + t * dx
            py = o[i, 1] + t * dy
            ox = px + offset * nx
            oy = py + offset * ny
            c2 = 2.0 * cos
            ex = dx - c2 * nx
            ey = dy - c2 * ny
            n_o[j, 0], n_o[j, 1] = ox, oy
            n_d[j, 0], n_d[j, 1] = ex, ey
            o32[j, 0], o32[j, 1], o32[j, 2] = np.float32(ox), np.float32(oy), z
            d32[j, 0], d32[j, 1] = np.float32(ex), np.float32(ey)
            for c in range(seq.shape[1]):
                n_seq[j, c] = seq[i, c]
            n_seq[j, m] = w
            n_base[j] = base[i]
            j += 1
        else:
            for c in range(seq.shape[1]):
                l_seq[lj, c] = seq[i, c]
            l_base[lj] = base[i]
            lj += 1
    return n_o, n_d, o32, d32, n_seq, n_base, l_seq, l_base


def discover_sequences(
    rays: WallRays,
    geom: Geometry,
    tx_xy: np.ndarray,
    max_order: int,
    n_rays: int,
    max_transmissions: int = 0,
    refine_levels: int = REFINE_LEVELS,
    sector: tuple[float, float] | None = None,
) -> list[np.ndarray]:
    """Candidate wall sequences from ``tx_xy`` (2,): item m-1 is (S_m, m) int32, sorted, unique.

    ``sector = (start, span)`` [rad] shoots only azimuths start + (0, span) (a diffracting edge
    radiates into its free angle only); the bisection then pairs neighbours inside the sector
    only. Default: the full circle (cyclic neighbours).
    """
    if max_order == 0:
        return []
    start, span = (0.0, 2.0 * np.pi) if sector is None else (float(sector[0]), float(sector[1]))
    cyclic = sector is None
    az = start + (np.arange(n_rays, dtype=np.float64) + 0.5) * (span / n_rays)
    leaf_seq, _, sig = shoot(rays, geom, tx_xy, az, max_order, max_transmissions)
    all_seq = [leaf_seq]
    for _ in range(refine_levels):
        # Neighbours (cyclic on the full circle) whose ray trees disagree -> shoot the mid azimuth.
        order = np.argsort(az, kind="stable")
        az, sig = az[order], sig[order]
        nxt = np.roll(np.arange(len(az)), -1)
        differ = sig != sig[nxt]
        if not cyclic:
            differ[-1] = False
        if not differ.any():
            break
        a0, a1 = az[differ], az[nxt[differ]]
        a1 = np.where(a1 < a0, a1 + 2.0 * np.pi, a1)
        mid = 0.5 * (a0 + a1)
        if cyclic:
            mid = np.mod(mid, 2.0 * np.pi)
        new_seq, _, new_sig = shoot(rays, geom, tx_xy, mid, max_order, max_transmissions)
        az = np.concatenate([az, mid])
        sig = np.concatenate([sig, new_sig])
        all_seq.append(new_seq)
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


def discover_sectors(
    rays: WallRays,
    geom: Geometry,
    origins: np.ndarray,
    sectors: np.ndarray,
    max_order: int,
    n_rays: int,
    refine_levels: int = REFINE_LEVELS,
) -> list[list[np.ndarray]]:
    """``discover_sequences`` for many origins (E, 2) with azimuth sectors (E, 2) (start, span)
    [rad] at once (the lit edges of ``wedges.EdgeCache``): one ``shoot`` per refinement level for
    all of them. Ray i of origin e sits at the sector coordinate u = e + (az - start_e) / span_e
    in [e, e + 1); bisection pairs neighbours of the same origin only. Returns, per origin, the
    list of (S_m, m) int32 sorted unique sequences, m = 1 .. max_order."""
    n_e = len(origins)
    if max_order == 0 or n_e == 0:
        return [[] for _ in range(n_e)]
    start, span = sectors[:, 0], sectors[:, 1]

    def az_of(u):
        e = np.minimum(np.floor(u).astype(np.int64), n_e - 1)
        return start[e] + (u - e) * span[e], e

    u = np.repeat(np.arange(n_e), n_rays) + np.tile((np.arange(n_rays) + 0.5) / n_rays, n_e)
    az, e_of = az_of(u)
    leaf_seq, leaf_base, sig = shoot(rays, geom, origins[e_of], az, max_order)
    all_seq, all_edge = [leaf_seq], [e_of[leaf_base]]
    for _ in range(refine_levels):
        # u is sorted (the base rays are; each level merges its sorted mids in below).
        differ = (sig[:-1] != sig[1:]) & (e_of[:-1] == e_of[1:])
        if not differ.any():
            break
        mid = 0.5 * (u[:-1][differ] + u[1:][differ])
        az_m, e_m = az_of(mid)
        new_seq, new_base, new_sig = shoot(rays, geom, origins[e_m], az_m, max_order)
        # The stable merge of (u, mid) (= a stable argsort of their concatenation).
        at = np.searchsorted(u, mid, side="right")
        u = np.insert(u, at, mid)
        sig = np.insert(sig, at, new_sig)
        e_of = np.insert(e_of, at, e_m)
        all_seq.append(new_seq)
        all_edge.append(e_m[new_base])
    seq = np.concatenate(all_seq)
    edge = np.concatenate(all_edge)
    order = np.argsort(edge, kind="stable")
    seq, edge = seq[order], edge[order]
    bounds = np.searchsorted(edge, np.arange(n_e + 1))
    out = []
    for i in range(n_e):
        s = seq[bounds[i] : bounds[i + 1]]
        out.append(
            [_unique_rows(s[s[:, m - 1] >= 0, :m], geom.n_walls) for m in range(1, max_order + 1)]
        )
    return out
