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
        if len(idx) == len(alive):  # (all alive: slices, no gathers)
            occ = rays.occluded(chain[:, leg], chain[:, leg + 1], canonical=True)
        else:
            occ = rays.occluded(chain[idx, leg], chain[idx, leg + 1], canonical=True)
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
    fill_chains(out, 0, geom, edge, end, walls, chain, head)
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
    row0: int,
    geom: Geometry,
    edge: np.ndarray,
    end: np.ndarray,
    walls: np.ndarray,
    chain: np.ndarray,
    head: bool,
) -> None:
    """Write the records of the plain 2D chains ``chain (N, m + 2, 2)`` (walls (N, m), as in
    ``_from_chains``) into rows ``row0 .. row0 + N`` of ``out``, padding included."""
    n, m = walls.shape
    sl = slice(row0, row0 + n)
    seg = chain[:, 1:] - chain[:, :-1]
    leg = np.hypot(seg[..., 0], seg[..., 1])
    cum_all = np.cumsum(leg, axis=1)
    out.kind[sl, :m] = REFLECTION
    out.kind[sl, m:] = -1
    out.ident[sl, :m] = walls
    out.ident[sl, m:] = -1
    out.xy[sl, :m] = chain[:, 1 : m + 1]
    out.xy[sl, m:] = np.nan
    out.cum[sl, :m] = cum_all[:, :m]
    out.cum[sl, m:] = np.nan
    out.wcos[sl, m:] = np.nan
    if m:
        unit_in = seg[:, :m] / leg[:, :m, None]
        out.wcos[sl, :m] = np.abs((unit_in * geom.n[walls]).sum(axis=2))
    length = cum_all[:, -1]
    if head:
        d, _ = _unit(chain[:, -1] - chain[:, -2])  # arriving at the edge
        phi, _ = _in_wedge(geom, edge, -d)
        out.bound[sl] = 1.0 / (2.0 * geom.wavenumber * length)
    else:
        d, _ = _unit(chain[:, 1] - chain[:, 0])  # leaving the edge
        phi, _ = _in_wedge(geom, edge, d)
        out.bound[sl] = 0.0
    out.edge[sl] = edge
    out.end[sl] = end
    out.nv[sl] = m
    out.length[sl] = length
    out.dir[sl] = d
    out.phi[sl] = phi
    out.n_walls[sl] = m
    out.n_diff[sl] = 0
    out.ls[sl] = length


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
