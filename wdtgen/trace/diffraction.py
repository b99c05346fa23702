"""Diffracted paths: one (or two) UTD edge diffractions anywhere in a chain of reflections.

A diffracted path is a head (2D chain TX -> walls [-> edge -> walls] -> edge) joined to a tail
(2D chain edge -> walls -> RX) at a vertical edge (``wedges.py``), with ``k`` floor/ceiling
bounces, walls + k <= ``max_reflections``. Per block of receivers, link by link (``_search``):

1. Candidates and their bounds: every (head, tail of this receiver at the head's edge, vertical
   variant) gets an upper bound of its field amplitude: the UTD term bounds at horizontal
   incidence (``kernels.utd_term_bounds``, |R| bounded by the faces' reflection envelopes), the
   chain's spreading, the reflection envelopes of its walls at the variant's 3D incidence and of
   its floor/ceiling bounces, times sqrt(c) for one diffraction (more inclined variants are never
   stronger; docs/tracer.md). Heads are sorted by (edge, walls, incidence-angle bin, decreasing
   bound), so whole groups are skipped at once: by ``2 bound(head)`` (the diffracted field is at
   most twice the incident one) and by an interval UTD bound over the angles of a bin's heads
   (``kernels.utd_bound_interval``); with the walls' suffix envelopes at the steepest elevation
   a variant can have (``diffraction_bounds.head_wall_bounds``), pairs (edge, walls), bins,
   heads and all variants of a join are skipped before the per-variant bound. Every skip
   dominates the per-variant bound, so the candidates bounded per variant are those without it.
   Candidates are then walked best first (a max-heap of their bounds) until the bound falls below
   the link's limit (``_limit``): the ``max_paths``-th strongest power found so far (per-link
   min-heaps, specular paths first) or the strongest times ``diffraction_range_db``. A skipped
   candidate can neither be kept nor be the link's strongest path, so the output equals that of
   evaluating every candidate (bitwise).
2. Vertical variants: k = 0 .. max_reflections - walls floor/ceiling bounces, floor-first and
   ceiling-first, unfolded exactly like specular paths: the path is a straight line in the
   unfolded (s, z) plane from the TX height to the RX image height, so every diffraction point
   sits at the height of that line (the Fermat / Keller-cone root of each edge, in closed form in
   2.5D: equal elevation before and after a vertical edge) and each bounce at its arclength.
3. Field (``_walk``, numba), in path order: the TX radiates the vertical polarisation of the
   departure direction; wall, floor and ceiling reflections apply the material's TE / TM
   coefficients in the basis of ``field.jones_gain``; an edge applies the UTD dyadic
   ``-beta0' beta0 D_s - phi' phi D_h`` (Kouyoumjian-Pathak, lossy faces by the reciprocal
   Luebbers heuristic with the face wall's own reflection coefficient, so the reflection
   boundary matches the reflected ray exactly) with the distance parameter and spreading of the
   whole chain: amplitude ``1/(2k s'_1) prod_i A_i``, ``A_i = sqrt(rho_i / (s_i (rho_i + s_i)))``
   with rho_i the unfolded length from the TX to edge i and s_i the length to the next edge or
   the RX, ``L_i = l_i s_i sin^2(beta0) / (l_i + s_i)`` with l_i the length since the previous
   edge (or the TX); reflections on planar facets leave the ray tube unchanged. Reflection-
   boundary terms of a path whose reflected companion would exceed ``max_reflections`` use the
   shadow branch (``kernels`` docstring), keeping the total field continuous. The RX projects on
   its vertical polarisation.
4. The same walk writes the kept paths' interaction points (walls, edges at the Keller height,
   floor/ceiling bounces), kinds and facet codes in path order, departure and arrival directions.

This module is the Python driver (:class:`Joins`); the bounds of step 1 are in
``diffraction_bounds.py``, the numba search kernel ``_search`` in ``diffraction_search.py`` and the
field walk ``_walk`` of steps 2-4 in ``diffraction_walk.py``.
"""

from __future__ import annotations

import numpy as np

from .assemble import Detail, PathGroup
from .chains import Chains
from .checks import check_reflection_paths
from .diffraction_bounds import (
    TopK,
    group_phi_ranges,
    head_bins,
    head_keys,
    head_offsets,
    head_wall_bounds,
    suffix_envelope,
)
from .diffraction_search import _search, by_end
from .geometry import Geometry


class Joins:
    """The heads of one TX prepared for the search (sorted, grouped, bounded) and the
    diffracted paths they form with the tails of a receiver block (``group``, ``_search``)."""

    def __init__(
        self,
        geom: Geometry,
        tx: np.ndarray,
        rx: np.ndarray,
        heads: Chains,
        max_reflections: int,
        depth: int,
        strict: bool,
        env: np.ndarray,
        coef: np.ndarray,
        env_tm: np.ndarray | None = None,
    ) -> None:
        self.geom, self.tx, self.rx = geom, np.asarray(tx, np.float64), np.asarray(rx, np.float64)
        self.max_refl, self.depth, self.strict, self.env = max_reflections, depth, strict, env
        self.env_suf = suffix_envelope(env)
        self.env_tm = env if env_tm is None else env_tm
        self.coef = coef
        # Heads by edge, walls, incidence-angle bin, then decreasing bound (the search leaves a
        # group at its first head too weak for the link).
        n_e = len(geom.wedge_pos)
        hbin = head_bins(heads, geom)
        order = np.lexsort((-heads.bound, hbin, heads.n_walls, heads.edge))
        self.heads = heads.take(order)
        self.h_off3 = head_offsets(self.heads, hbin[order], n_e, max_reflections)
        key = head_keys(self.heads, hbin[order], max_reflections)
        self.h_clo, self.h_wenv, self.h_smax = head_wall_bounds(
            self.heads, geom, key, max_reflections, self.env_suf
        )
        self.h_plo3, self.h_phi3 = group_phi_ranges(self.heads, key, n_e, max_reflections)
        # Per (edge, walls): the largest smax of its heads (a tail skips the pair at once).
        self.h_emax = np.zeros((n_e, max_reflections + 1))
        np.maximum.at(
            self.h_emax,
            (self.heads.edge, np.minimum(self.heads.n_walls, max_reflections)),
            self.h_smax,
        )
        self.counts = np.zeros(4, np.int64)

    def _scene_args(self):
        g = self.geom
        return (
            g.wedge_u0,
            g.wedge_n,
            g.wedge_wall0.astype(np.int64),
            g.wedge_walln.astype(np.int64),
            g.n,
            g.wall_mat.astype(np.int64),
            self.coef,
            g.floor_mat,
            g.ceiling_mat,
            g.height_m,
            g.wavenumber,
            self.max_refl,
        )

    def group(self, tails: Chains, top: TopK) -> PathGroup | None:
        """Steps 1-3 for every link of the block with ``tails`` (``top`` is updated); None if
        no path."""
        h = self.heads
        # Tails grouped by receiver through an index (a stable counting sort: the order of the
        # search's candidate buffer, hence its tie-breaks, is that of a sorted copy; no copy).
        t = tails
        if len(h) == 0 or len(t) == 0:
            return None
        order, t_off = by_end(t.end, len(self.rx))
        link, ch, ct, cv, gain, length, n_int, pts, kinds, codes, dirs, counts = _search(
            t_off,
            order,
            self.h_off3,
            self.h_plo3,
            self.h_phi3,
            top.heap,
            top.size,
            top.best,
            top.range_factor,
            h.nv,
            h.kind,
            h.ident,
            h.xy,
            h.cum,
            h.length,
            h.edge,
            h.ls,
            h.phi,
            h.bound,
            h.n_diff,
            h.n_walls,
            h.wcos,
            self.h_clo,
            self.h_wenv,
            self.h_smax,
            self.h_emax,
            t.edge,
            t.end,
            t.nv,
            t.ident,
            t.xy,
            t.cum,
            t.length,
            t.phi,
            t.n_walls,
            t.wcos,
            self.tx,
            self.rx,
            self.geom.wedge_pos,
            *self._scene_args(),
            self.env,
            self.env_suf,
            self.env_tm,
            self.depth,
        )
        self.counts = counts  # joins bounded, candidates bounded, walked, kept
        if len(link) == 0:
            return None

        def materialize(idx: np.ndarray) -> Detail:
            return Detail(
                n_int[idx].astype(np.int8), kinds[idx], pts[idx], dirs[idx, 0], dirs[idx, 1]
            )

        if self.strict:
            total = len(link)
            rxp = self.rx[link]
            pp = np.where((kinds < 0)[:, :, None], rxp[:, None, :], pts)
            chain = np.concatenate(
                [np.broadcast_to(self.tx, (total, 1, 3)), pp, rxp[:, None]], axis=1
            )
            check_reflection_paths(self.geom, chain, np.where(kinds >= 0, codes, -9), kinds)
        return PathGroup(
            link=link,
            gain=gain,
            length_m=length,
            n_interactions=n_int.astype(np.int8),
            materialize=materialize,
            diffracted=True,
        )


__all__ = ["Joins"]
