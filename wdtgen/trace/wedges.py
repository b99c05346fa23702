"""2D chains around the diffracting edges: heads (TX -> edge), tails (edge -> RX), mids (edge ->
edge), for paths with a diffraction anywhere in a chain of wall reflections.

2.5D: a vertical edge diffracts a ray into the Keller cone, which keeps the elevation, and so do
the vertical walls; the horizontal projection of any path TX -> walls -> edge -> walls -> RX is
a 2D path whose vertices are the wall reflection points and the edge's 2D position. Its
height profile unfolds into a straight line exactly like a specular path (``diffraction.py``).
So a diffracted path is a *head* (the 2D specular chain from the TX to the edge, which the 2D
image method solves with the edge as the receiver) joined to a *tail* (the 2D specular chain from
the edge to the RX, the image method with the edge as the source).

1. Heads (per TX, ``tx_heads``): the edges the TX sees directly (``0 < phi_i < n pi``, TX ->
   edge visible) and, for every wall sequence discovered from the TX, the edges that sequence
   reaches (``image2d.solve`` with the edge positions as receivers; every leg visible with
   Embree; the arriving direction inside the wedge's free angle).
2. Edge discovery (per scene, ``EdgeCache``): each edge that any TX lights shoots rays into its
   own free angle from a point 10 um off its vertex (``discovery.discover_sequences`` with a
   sector), up to ``max_reflections`` walls, once per Tracer and independent of the TX, so the
   candidate set never depends on which TX came first.
3. Tails (per RX block, ``tails``): for each lit edge, direct edge -> RX legs and every
   discovered sequence solved for the receivers, legs visible, the leaving direction inside the
   free angle (``0 < phi_d < n pi``).
4. Mids (per scene, ``EdgeCache.mids``; ``max_diffractions=2``): the same with the other edges as
   receivers; a head extended by a mid is a head of the next edge with one diffraction in it
   (``extend_heads``).

Every leg is an Embree occlusion query from its lexicographically smaller end (``canonical``), so
the same leg gets the same answer in a head, a tail or the reversed path (reciprocity).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from .chains import Chains, concat, empty
from .config import EDGE_ORIGIN_OFFSET_M, MIN_EDGE_DISTANCE_M, PHI_EPS
from .geometry import Geometry, WallRays, ccw_angle
from .image2d import images, solve
from .paths import REFLECTION


def _unit(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    n = np.hypot(v[:, 0], v[:, 1])
    return v / np.where(n > 0, n, 1.0)[:, None], n


def _in_wedge(geom: Geometry, edge: np.ndarray, away: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """phi (N,) [rad] of the directions ``away`` (N, 2) (pointing away from the edge) from the
    0-face, and (N,) bool strictly inside the free angle (0, n pi)."""
    phi = ccw_angle(geom.wedge_u0[edge], away)
    ok = (phi > PHI_EPS) & (phi < geom.wedge_n[edge] * np.pi - PHI_EPS)
    return phi, ok


def _visible(rays: WallRays, chain: np.ndarray, alive: np.ndarray) -> np.ndarray:
    """Occlusion of every leg of ``chain (N, m + 2, 2)`` (last leg first), survivors only."""
    alive = alive.copy()
    m = chain.shape[1] - 2
    for leg in [m, *range(m)]:
        idx = np.flatnonzero(alive)
        if len(idx) == 0:
            break
        occ = rays.occluded_legs(chain, leg, idx)  # (the legs read in place, no gathers)
        alive[idx[occ]] = False
    return alive


def _specular_chains(
    geom: Geometry,
    rays: WallRays,
    src_xy: np.ndarray,
    seq: np.ndarray,
    dst_xy: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Visible 2D specular chains src -> seq walls -> each dst point.

    Returns (dst index (N,), walls (N, m), chain (N, m + 2, 2) [m]) in sequence-major order,
    destinations ascending.
    """
    m = seq.shape[1]
    img, ok = images(src_xy, seq, geom.a, geom.n)
    seq = seq[ok]
    s_idx, d_idx, pts = solve(seq, img[ok], geom.a, geom.u, geom.n, geom.length, dst_xy)
    chain = np.empty((len(s_idx), m + 2, 2))
    chain[:, 0] = src_xy
    chain[:, 1 : m + 1] = pts
    chain[:, m + 1] = dst_xy[d_idx]
    alive = _visible(rays, chain, np.ones(len(s_idx), dtype=bool))
    return d_idx[alive], seq[s_idx[alive]].astype(np.int64), chain[alive]


def _from_chains(
    geom: Geometry,
    edge: np.ndarray,
    end: np.ndarray,
    walls: np.ndarray,
    chain: np.ndarray,
    head: bool,
    q: int,
) -> Chains:
    """Chains records of plain (wall-only) 2D chains; ``chain (N, m + 2, 2)`` runs from the TX to
    the edge (``head``) or from the edge to the end point."""
    out = alloc_chains(len(edge), q)
    fill_chains(out, np.arange(len(edge), dtype=np.int64), geom, edge, end, walls, chain, head)
    return out


def alloc_chains(n: int, q: int) -> Chains:
    """Uninitialised :class:`Chains` of ``n`` records with ``q`` vertex columns (to be filled
    by ``fill_chains``)."""
    return Chains(
        edge=np.empty(n, np.int64),
        end=np.empty(n, np.int64),
        nv=np.empty(n, np.int64),
        kind=np.empty((n, q), np.int8),
        ident=np.empty((n, q), np.int64),
        xy=np.empty((n, q, 2)),
        cum=np.empty((n, q)),
        length=np.empty(n),
        dir=np.empty((n, 2)),
        phi=np.empty(n),
        n_walls=np.empty(n, np.int64),
        n_diff=np.empty(n, np.int64),
        ls=np.empty(n),
        bound=np.empty(n),
        wcos=np.empty((n, q)),
    )


def fill_chains(
    out: Chains,
    rows: np.ndarray,
    geom: Geometry,
    edge: np.ndarray,
    end: np.ndarray,
    walls: np.ndarray,
    chain: np.ndarray,
    head: bool,
) -> None:
    """Write the records of the plain 2D chains ``chain (N, m + 2, 2)`` (walls (N, m), as in
    ``_from_chains``) into the rows ``rows (N,)`` of ``out``, padding included."""
    n = walls.shape[0]
    if n == 0:
        return
    # One pass per record (``_fill``): the arithmetic of the NumPy expressions it replaces,
    # operation by operation (2D legs with hypot, running sums, the unit direction at the edge
    # then phi below), so the records are bitwise the same.
    d = np.empty((n, 2))  # the directions again, in record order (for phi)
    _fill(
        rows,
        REFLECTION,
        head,
        float(geom.wavenumber),
        np.ascontiguousarray(walls, dtype=np.int64),
        np.ascontiguousarray(chain, dtype=np.float64),
        np.ascontiguousarray(edge, dtype=np.int64),
        np.ascontiguousarray(end, dtype=np.int64),
        geom.n,
        out.kind,
        out.ident,
        out.xy,
        out.cum,
        out.wcos,
        out.edge,
        out.end,
        out.nv,
        out.length,
        out.dir,
        out.n_walls,
        out.n_diff,
        out.ls,
        out.bound,
        d,
    )
    # phi with NumPy's arctan2 (its SIMD loops may round differently from libm's atan2).
    out.phi[rows] = _in_wedge(geom, edge, -d if head else d)[0]


@nb.njit(cache=True)
def _fill(
    rows, refl, head, k, walls, chain, edge, end, wall_n,
    kind, ident, xy, cum, wcos, o_edge, o_end, o_nv, o_length, o_dir, o_nw, o_nd, o_ls, o_bound,
    d_seq,
):  # fmt: skip
    n, m = walls.shape
    q = kind.shape[1]
    for i in range(n):
        r = rows[i]
        acc = 0.0
        for j in range(m + 1):
            sx = chain[i, j + 1, 0] - chain[i, j, 0]
            sy = chain[i, j + 1, 1] - chain[i, j, 1]
            lg = math.hypot(sx, sy)
            acc = lg if j == 0 else acc + lg
            if j < m:
                w = walls[i, j]
                kind[r, j] = refl
                ident[r, j] = w
                xy[r, j, 0] = chain[i, j + 1, 0]
                xy[r, j, 1] = chain[i, j + 1, 1]
                cum[r, j] = acc
                wcos[r, j] = abs((sx / lg) * wall_n[w, 0] + (sy / lg) * wall_n[w, 1])
        for j in range(m, q):
            kind[r, j] = -1
            ident[r, j] = -1
            xy[r, j, 0] = np.nan
            xy[r, j, 1] = np.nan
            cum[r, j] = np.nan
            wcos[r, j] = np.nan
        length = acc
        if head:  # arriving at the edge
            vx = chain[i, m + 1, 0] - chain[i, m, 0]
            vy = chain[i, m + 1, 1] - chain[i, m, 1]
        else:  # leaving the edge
            vx = chain[i, 1, 0] - chain[i, 0, 0]
            vy = chain[i, 1, 1] - chain[i, 0, 1]
        nn = math.hypot(vx, vy)
        if not nn > 0:
            nn = 1.0
        dx, dy = vx / nn, vy / nn
        o_bound[r] = 1.0 / (2.0 * k * length) if head else 0.0
        o_edge[r] = edge[i]
        o_end[r] = end[i]
        o_nv[r] = m
        o_length[r] = length
        o_dir[r, 0] = dx
        o_dir[r, 1] = dy
        d_seq[i, 0] = dx
        d_seq[i, 1] = dy
        o_nw[r] = m
        o_nd[r] = 0
        o_ls[r] = length


def tx_heads(
    geom: Geometry, rays: WallRays, tx: np.ndarray, sequences: list[np.ndarray], q: int
) -> Chains:
    """Step 1: plain heads from ``tx (3,)`` to every edge, ordered by (edge, walls, sequence)."""
    n_e = len(geom.wedge_pos)
    tx_xy = np.asarray(tx[:2], dtype=np.float64)
    if n_e == 0:
        return empty(q)
    parts = []
    # m = 0: the edges the TX sees.
    edge = np.arange(n_e, dtype=np.int64)
    chain = np.empty((n_e, 2, 2))
    chain[:, 0], chain[:, 1] = tx_xy, geom.wedge_pos
    d, dist = _unit(geom.wedge_pos - tx_xy)
    _, ok = _in_wedge(geom, edge, -d)
    ok &= dist > MIN_EDGE_DISTANCE_M
    ok = _visible(rays, chain, ok)
    parts.append(
        _from_chains(
            geom,
            edge[ok],
            np.full(ok.sum(), -1),
            np.zeros((ok.sum(), 0), np.int64),
            chain[ok],
            True,
            q,
        )
    )
    for seq in sequences:
        if len(seq) == 0:
            continue
        e_idx, walls, chain = _specular_chains(geom, rays, tx_xy, seq, geom.wedge_pos)
        d, dist = _unit(chain[:, -1] - chain[:, -2])
        _, ok = _in_wedge(geom, e_idx, -d)
        ok &= dist > MIN_EDGE_DISTANCE_M
        parts.append(
            _from_chains(geom, e_idx[ok], np.full(ok.sum(), -1), walls[ok], chain[ok], True, q)
        )
    heads = concat(parts, q)
    return heads.take(np.argsort(heads.edge, kind="stable"))


def edge_sector(geom: Geometry, e: int) -> tuple[np.ndarray, tuple[float, float]]:
    """Discovery origin (2,) [m] of edge ``e`` (just inside its free angle, on the bisector) and
    its azimuth sector (start, span) [rad]: the free angle (0, n pi) from the 0-face."""
    u0 = geom.wedge_u0[e]
    start = float(np.arctan2(u0[1], u0[0]))
    span = float(geom.wedge_n[e] * np.pi)
    mid = start + 0.5 * span
    origin = geom.wedge_pos[e] + EDGE_ORIGIN_OFFSET_M * np.array([np.cos(mid), np.sin(mid)])
    return origin, (start, span)


__all__ = ["tx_heads"]
