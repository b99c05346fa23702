"""Chains that start at an edge (``wedges.py`` steps 2-4): the per-scene cache of the sequences
discovered from every lit edge (:class:`EdgeCache`), tails (edge -> RX) and mids (edge -> edge),
and heads extended by a mid.
"""

from __future__ import annotations

import numpy as np

from .chains import Chains, concat
from .config import MIN_EDGE_DISTANCE_M
from .diffraction_search import by_end
from .discovery import discover_sectors
from .geometry import Geometry, WallRays
from .image2d import images, solve_sources
from .kernels import utd_bounds
from .paths import DIFFRACTION
from .wedges import _from_chains, _in_wedge, _unit, _visible, alloc_chains, edge_sector, fill_chains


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
    by_dst: bool = False,
) -> Chains:
    """Visible chains from each of ``edges`` through ``min_walls`` .. ``max_walls`` (per edge)
    walls to each of ``dst_xy`` (D, 2), leaving inside the free angle; ordered by (walls, edge,
    sequence, destination cell), or with ``by_dst`` by destination first (a stable counting
    sort: the records of one destination contiguous, in that order). All edges at once: one
    direct-leg pass, one multi-source image solve (``image2d.solve_sources``) and one batch of
    Embree queries per wall count. ``keep(chains) -> (N,) bool`` may discard candidates before
    their legs are tested."""
    n_d = len(dst_xy)
    parts = []

    def add(e_of, d_idx, walls, chain, ok):
        # ``walls``: (N, m) or (seq (S, m), s_idx (N,)), gathered for the survivors only.
        def walls_at(sel):
            return walls[sel] if not isinstance(walls, tuple) else walls[0][walls[1][sel]]

        if keep is not None and ok.any():
            idx = np.flatnonzero(ok)
            cand = _from_chains(geom, e_of[idx], d_idx[idx], walls_at(idx), chain[idx], False, q)
            ok = np.zeros_like(ok)
            ok[idx[keep(cand)]] = True
        ok = _visible(rays, chain, ok)
        idx = np.flatnonzero(ok)
        parts.append((e_of[idx], d_idx[idx], walls_at(idx), chain[idx]))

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
        add(e_of, d_idx, (seq.astype(np.int64, copy=False), s_idx), chain, ok)
    # One allocation for all wall counts (no concatenation copy), each record written into its
    # final row.
    n_out = sum(len(p[0]) for p in parts)
    out = alloc_chains(n_out, q)
    rows = np.arange(n_out, dtype=np.int64)
    if by_dst and n_out:
        order, _ = by_end(np.concatenate([p[1] for p in parts]), n_d)
        rows[order] = rows.copy()
    row = 0
    for e_of, d_idx, walls, chain in parts:
        fill_chains(out, rows[row : row + len(e_of)], geom, e_of, d_idx, walls, chain, False)
        row += len(e_of)
    return out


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
    ``max_walls`` (per edge) walls; ``keep`` as in ``_chains_from_edges``. Receiver-major
    (``by_dst``): the search reads the tails of one receiver after the other, so they lie
    contiguous in memory; within a receiver the order of ``_chains_from_edges``."""
    return _chains_from_edges(
        geom, rays, cache, edges, max_walls, rx_xy, q, min_walls, keep, by_dst=True
    )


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
