"""The 2D chains of diffracted paths (:class:`Chains`: heads, tails, mids; struct of arrays) and
their concatenation.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np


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
