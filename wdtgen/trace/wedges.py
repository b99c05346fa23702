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

from dataclasses import dataclass, fields

import numpy as np

from .config import EDGE_ORIGIN_OFFSET_M, MIN_EDGE_DISTANCE_M, PHI_EPS
from .discovery import discover_sectors
from .geometry import Geometry, WallRays, ccw_angle
from .image2d import images, solve, solve_sources
from .kernels import utd_bounds
from .paths import DIFFRACTION, REFLECTION


@dataclass(frozen=True, eq=False)
class Chains:
    """2D chains that end (heads) or start (tails, mids) at a diffracting edge, struct of arrays.

    edge    (N,) int64 the edge (wedge index) at the join
    end     (N,) int64 tails: receiver index in the block; mids: the target edge; heads: -1
    nv      (N,) int64 vertices besides the join edge (q <= Q)
    kind    (N, Q) int8 REFLECTION (wall) / DIFFRACTION (edge), -1 padding, in path order
    ident   (N, Q) int64 wall or wedge index of each vertex (-1 padding)
    xy      (N, Q, 2) float64 [m] vertex positions
    cum     (N, Q) float64 [m] 2D arclength of each vertex from the chain's start (heads: from
            the TX; tails, mids: from the join edge)
    length  (N,) float64 [m] 2D length of the chain
    dir     (N, 2) unit 2D direction of the chain at the join edge (heads: arriving; tails, mids:
            leaving)
    phi     (N,) [rad] angle at the join edge from its 0-face (heads: phi_i; tails, mids: phi_d)
    n_walls (N,) int64 wall reflections; n_diff (N,) int64 diffractions besides the join edge
    ls      (N,) float64 [m] heads: 2D length since the last diffraction (or the TX)
    bound   (N,) float64 heads: upper bound of the field amplitude arriving at the join edge for
            horizontal propagation (1 / (2 k length) without a diffraction; ``extend_heads``)
    wcos    (N, Q) float64 |cos| of the 2D incidence angle at each wall vertex (NaN otherwise)
    """

    edge: np.ndarray
    end: np.ndarray
    nv: np.ndarray
    kind: np.ndarray
    ident: np.ndarray
    xy: np.ndarray
    cum: np.ndarray
    length: np.ndarray
    dir: np.ndarray
    phi: np.ndarray
    n_walls: np.ndarray
    n_diff: np.ndarray
    ls: np.ndarray
    bound: np.ndarray
    wcos: np.ndarray

    def __len__(self) -> int:
        return int(self.edge.shape[0])

    @property
    def q(self) -> int:
        return int(self.kind.shape[1])

    def take(self, idx: np.ndarray) -> Chains:
        return Chains(*(getattr(self, f.name)[idx] for f in fields(Chains)))

    def padded(self, q: int) -> Chains:
        """The same chains with vertex arrays padded to ``q`` columns."""
        if q == self.q:
            return self
        n, extra = len(self), q - self.q
        return Chains(
            **{
                **{f.name: getattr(self, f.name) for f in fields(Chains)},
                "kind": np.concatenate([self.kind, np.full((n, extra), -1, np.int8)], axis=1),
                "ident": np.concatenate([self.ident, np.full((n, extra), -1, np.int64)], axis=1),
                "xy": np.concatenate([self.xy, np.full((n, extra, 2), np.nan)], axis=1),
                "cum": np.concatenate([self.cum, np.full((n, extra), np.nan)], axis=1),
                "wcos": np.concatenate([self.wcos, np.full((n, extra), np.nan)], axis=1),
            }
        )


def concat(parts: list[Chains], q: int) -> Chains:
    """Chains of ``parts`` (padded to ``q`` vertex columns) one after the other."""
    parts = [p.padded(q) for p in parts if len(p)]
    if not parts:
        return empty(q)
    return Chains(*(np.concatenate([getattr(p, f.name) for p in parts]) for f in fields(Chains)))


def empty(q: int) -> Chains:
    z = np.zeros(0)
    zi = np.zeros(0, np.int64)
    return Chains(
        zi,
        zi,
        zi,
        np.zeros((0, q), np.int8),
        np.zeros((0, q), np.int64),
        np.zeros((0, q, 2)),
        np.zeros((0, q)),
        z,
        np.zeros((0, 2)),
        z,
        zi,
        zi,
        z,
        z,
        np.zeros((0, q)),
    )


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
    n, m = walls.shape
    seg = chain[:, 1:] - chain[:, :-1]
    leg = np.hypot(seg[..., 0], seg[..., 1])
    cum_all = np.cumsum(leg, axis=1)
    kind = np.full((n, q), -1, np.int8)
    ident = np.full((n, q), -1, np.int64)
    xy = np.full((n, q, 2), np.nan)
    cum = np.full((n, q), np.nan)
    wcos = np.full((n, q), np.nan)
    kind[:, :m] = REFLECTION
    ident[:, :m] = walls
    xy[:, :m] = chain[:, 1 : m + 1]
    cum[:, :m] = cum_all[:, :m]
    if m:
        unit_in = seg[:, :m] / leg[:, :m, None]
        wcos[:, :m] = np.abs((unit_in * geom.n[walls]).sum(axis=2))
    length = cum_all[:, -1]
    if head:
        d, _ = _unit(chain[:, -1] - chain[:, -2])  # arriving at the edge
        phi, _ = _in_wedge(geom, edge, -d)
        bound = 1.0 / (2.0 * geom.wavenumber * length)
    else:
        d, _ = _unit(chain[:, 1] - chain[:, 0])  # leaving the edge
        phi, _ = _in_wedge(geom, edge, d)
        bound = np.zeros(n)
    return Chains(
        edge=edge.astype(np.int64),
        end=end.astype(np.int64),
        nv=np.full(n, m, np.int64),
        kind=kind,
        ident=ident,
        xy=xy,
        cum=cum,
        length=length,
        dir=d,
        phi=phi,
        n_walls=np.full(n, m, np.int64),
        n_diff=np.zeros(n, np.int64),
        ls=length.copy(),
        bound=bound,
        wcos=wcos,
    )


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


class EdgeCache:
    """Step 2 (and the mids of step 4): per-edge work that depends only on the scene.

    ``sequences(e)``: wall sequences discovered from edge ``e`` up to ``max_order`` walls;
    ``mids(e)``: visible 2D chains from edge ``e`` through 0 .. ``max_order`` walls to the other
    edges (leaving and arriving inside the free angles). Both are computed on first use and kept.
    """

    def __init__(self, geom: Geometry, rays: WallRays, max_order: int, n_rays: int) -> None:
        self.geom, self.rays, self.max_order, self.n_rays = geom, rays, max_order, n_rays
        self._seq: dict[int, list[np.ndarray]] = {}
        self._mids: dict[int, Chains] = {}

    def prepare(self, edges: np.ndarray) -> None:
        """Discover the sequences of every edge of ``edges`` not yet known, all at once
        (``discovery.discover_sectors``)."""
        new = [int(e) for e in edges if int(e) not in self._seq]
        if not new:
            return
        origins, sectors = zip(*(edge_sector(self.geom, e) for e in new), strict=True)
        found = discover_sectors(
            self.rays,
            self.geom,
            np.array(origins),
            np.array(sectors),
            self.max_order,
            self.n_rays,
        )
        for e, seqs in zip(new, found, strict=True):
            self._seq[e] = seqs

    def sequences(self, e: int) -> list[np.ndarray]:
        if e not in self._seq:
            self.prepare(np.array([e]))
        return self._seq[e]

    def mids(self, e: int, q: int) -> Chains:
        if e not in self._mids:
            geom = self.geom
            ch = _chains_from_edges(
                geom,
                self.rays,
                self,
                np.array([e]),
                np.array([self.max_order]),
                geom.wedge_pos,
                q,
            )
            # To another edge, arriving inside its free angle.
            _, ok = _in_wedge(geom, ch.end, -_arrival(ch, geom))
            self._mids[e] = ch.take(np.flatnonzero(ok & (ch.end != e)))
        return self._mids[e].padded(q)


def _arrival(ch: Chains, geom: Geometry) -> np.ndarray:
    """(N, 2) unit direction in which tails / mids arrive at their end point."""
    last = np.where(ch.nv > 0, ch.nv - 1, 0)
    prev = np.where((ch.nv > 0)[:, None], ch.xy[np.arange(len(ch)), last], geom.wedge_pos[ch.edge])
    d, _ = _unit(geom.wedge_pos[ch.end] - prev)
    return d


def _chains_from_edges(
    geom: Geometry,
    rays: WallRays,
    cache: EdgeCache,
    edges: np.ndarray,
    max_walls: np.ndarray,
    dst_xy: np.ndarray,
    q: int,
    min_walls: int = 0,
    keep=None,
) -> Chains:
    """Visible chains from each of ``edges`` through ``min_walls`` .. ``max_walls`` (per edge)
    walls to each of ``dst_xy`` (D, 2), leaving inside the free angle; ordered by (walls, edge,
    sequence, destination cell). All edges at once: one direct-leg pass, one multi-source image
    solve (``image2d.solve_sources``) and one batch of Embree queries per wall count.
    ``keep(chains) -> (N,) bool`` may discard candidates before their legs are tested."""
    n_d = len(dst_xy)
    parts = []

    def add(e_of, d_idx, walls, chain, ok):
        if keep is not None and ok.any():
            idx = np.flatnonzero(ok)
            cand = _from_chains(geom, e_of[idx], d_idx[idx], walls[idx], chain[idx], False, q)
            ok = np.zeros_like(ok)
            ok[idx[keep(cand)]] = True
        ok = _visible(rays, chain, ok)
        parts.append(_from_chains(geom, e_of[ok], d_idx[ok], walls[ok], chain[ok], False, q))

    if min_walls == 0:
        e_rep = np.repeat(edges, n_d)
        d_rep = np.tile(np.arange(n_d, dtype=np.int64), len(edges))
        p = geom.wedge_pos[e_rep]
        d, dist = _unit(dst_xy[d_rep] - p)
        ok = _in_wedge(geom, e_rep, d)[1] & (dist > MIN_EDGE_DISTANCE_M)
        chain = np.stack([p, dst_xy[d_rep]], axis=1)
        add(e_rep, d_rep, np.zeros((len(e_rep), 0), np.int64), chain, ok)
    for m in range(max(min_walls, 1), int(max_walls.max(initial=0)) + 1):
        rows, eid = [], []
        for e, mw in zip(edges, max_walls, strict=True):
            seqs = cache.sequences(int(e))
            if mw >= m and len(seqs) >= m and len(seqs[m - 1]):
                rows.append(seqs[m - 1])
                eid.append(np.full(len(seqs[m - 1]), e, np.int64))
        if not rows:
            continue
        seq = np.concatenate(rows)
        eid = np.concatenate(eid)
        src = geom.wedge_pos[eid]
        img, good = images(src, seq, geom.a, geom.n)
        seq, img, eid, src = seq[good], img[good], eid[good], src[good]
        s_idx, d_idx, pts = solve_sources(seq, img, geom.a, geom.u, geom.n, geom.length, dst_xy)
        chain = np.empty((len(s_idx), m + 2, 2))
        chain[:, 0] = src[s_idx]
        chain[:, 1 : m + 1] = pts
        chain[:, m + 1] = dst_xy[d_idx]
        e_of = eid[s_idx]
        d0, dist = _unit(chain[:, 1] - chain[:, 0])
        ok = _in_wedge(geom, e_of, d0)[1] & (dist > MIN_EDGE_DISTANCE_M)
        add(e_of, d_idx, seq[s_idx].astype(np.int64), chain, ok)
    return concat(parts, q)


def tails(
    geom: Geometry,
    rays: WallRays,
    cache: EdgeCache,
    edges: np.ndarray,
    max_walls: np.ndarray,
    rx_xy: np.ndarray,
    q: int,
    min_walls: int = 0,
    keep=None,
) -> Chains:
    """Step 3: tails of the ``edges`` to the receivers ``rx_xy (L, 2)`` with ``min_walls`` ..
    ``max_walls`` (per edge) walls; ``keep`` as in ``_chains_from_edges``."""
    return _chains_from_edges(geom, rays, cache, edges, max_walls, rx_xy, q, min_walls, keep)


def extend_heads(geom: Geometry, heads: Chains, cache: EdgeCache, max_walls: int, q: int) -> Chains:
    """Step 4: every plain head at an edge e1, extended by a mid e1 -> (walls) -> e2 with at most
    ``max_walls`` walls in total, is a head of e2 with the diffraction at e1 inside it.

    Its ``bound`` is the amplitude bound arriving at e2 for horizontal propagation:
    ``bound(e1) |D(e1)|_max A(s', d12)`` (``kernels.utd_bound``, |R| <= 1), and ``ls`` = d12.
    """
    k = geom.wavenumber
    parts = []
    for e1 in np.unique(heads.edge):
        mids = cache.mids(int(e1), q)
        if len(mids) == 0:
            continue
        hs = np.flatnonzero(heads.edge == e1)
        hi = np.repeat(hs, len(mids))
        mi = np.tile(np.arange(len(mids)), len(hs))
        ok = heads.n_walls[hi] + mids.n_walls[mi] <= max_walls
        if not ok.any():
            continue
        h, m = heads.take(hi[ok]), mids.take(mi[ok])
        n = len(h)
        # Vertex columns: the head's, the edge e1, the mid's, padding (gathered per row).
        pad = np.full((n, 1), -1)
        cat_kind = np.concatenate([h.kind, np.full((n, 1), DIFFRACTION), m.kind, pad], axis=1)
        cat_id = np.concatenate([h.ident, np.full((n, 1), e1), m.ident, pad], axis=1)
        e_xy = np.broadcast_to(geom.wedge_pos[e1], (n, 1, 2))
        cat_xy = np.concatenate([h.xy, e_xy, m.xy, np.full((n, 1, 2), np.nan)], axis=1)
        cat_cum = np.concatenate(
            [h.cum, h.length[:, None], h.length[:, None] + m.cum, np.full((n, 1), np.nan)], axis=1
        )
        cat_wcos = np.concatenate(
            [h.wcos, np.full((n, 1), np.nan), m.wcos, np.full((n, 1), np.nan)], axis=1
        )
        j = np.arange(q)[None, :]
        nh = h.nv[:, None]
        src = np.where(j < nh, j, np.where(j == nh, q, q + j - nh))
        src = np.where(j <= nh + m.nv[:, None], src, 2 * q + 1)
        s_in, d12 = h.length, m.length
        big_l = s_in * d12 / (s_in + d12)
        amp = h.bound * utd_bounds(np.full(n, geom.wedge_n[e1]), k, big_l, h.phi, m.phi)
        amp = amp * np.sqrt(s_in / (d12 * (s_in + d12)))
        arrive = _arrival(m, geom)
        phi_i2, _ = _in_wedge(geom, m.end, -arrive)
        parts.append(
            Chains(
                edge=m.end,
                end=np.full(n, -1, np.int64),
                nv=h.nv + 1 + m.nv,
                kind=np.take_along_axis(cat_kind, src, 1).astype(np.int8),
                ident=np.take_along_axis(cat_id, src, 1).astype(np.int64),
                xy=np.take_along_axis(cat_xy, src[:, :, None], 1),
                cum=np.take_along_axis(cat_cum, src, 1),
                length=s_in + d12,
                dir=arrive,
                phi=phi_i2,
                n_walls=h.n_walls + m.n_walls,
                n_diff=np.ones(n, np.int64),
                ls=d12,
                bound=amp,
                wcos=np.take_along_axis(cat_wcos, src, 1),
            )
        )
    out = concat(parts, q)
    return out.take(np.argsort(out.edge, kind="stable"))


__all__ = ["Chains", "EdgeCache", "extend_heads", "tails", "tx_heads"]
