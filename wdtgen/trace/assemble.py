"""From candidate path groups to :class:`Paths`: strongest ``max_paths`` per link, angles, states.

Engines hand over :class:`PathGroup` objects: cheap per-path arrays (link, complex gain, length) for
ranking, and a ``materialize`` callback that builds interaction kinds, points and directions only
for the paths that are kept. Steps:

1. Concatenate the groups in generation order (deterministic) and rank each link's paths by power
   ``|a|^2`` descending with a *stable* sort, so ties keep generation order.
2. Keep the first ``max_paths`` per link; materialise them group by group.
3. Scatter into the preallocated (L, K) / (L, K, D) arrays of :class:`Output` (rows of the
   block), angles from the direction vectors (world frame).
4. Link states with :func:`wdtgen.trace.paths.link_states` over *all* candidates of a link (not
   only the kept ones), via a two-column summary per link: the strongest counting path and
   the counting path with the fewest interactions (LOS when that is 0).

Step 1b: diffracted paths (``PathGroup.diffracted``) weaker than the link's strongest candidate
by more than ``diffraction_range_db`` are dropped before ranking.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..constants import SPEED_OF_LIGHT
from .geometry import azimuth_elevation_deg
from .paths import Paths, link_states


@dataclass(frozen=True, eq=False)
class Detail:
    """Materialised paths: n_interactions (n,) int8, kinds (n, q) int8 (-1 pad), points (n, q, 3)
    float64 [m] (NaN pad) with q <= D (the output is padded to D), aod (n, 3) unit departure
    direction at the TX, aoa (n, 3) unit vector from the RX towards where the wave comes from."""

    n_interactions: np.ndarray
    kinds: np.ndarray
    points: np.ndarray
    aod: np.ndarray
    aoa: np.ndarray


@dataclass(frozen=True, eq=False)
class PathGroup:
    """Candidate paths of one kind: link (N,) int64 receiver index in the block, gain (N,)
    complex128 field transfer, length_m (N,) float64 [m], n_interactions (N,) int8;
    ``materialize(idx)`` -> Detail; ``diffracted``: the group's paths are subject to
    ``TraceConfig.diffraction_range_db``."""

    link: np.ndarray
    gain: np.ndarray
    length_m: np.ndarray
    n_interactions: np.ndarray
    materialize: Callable[[np.ndarray], Detail]
    diffracted: bool = False


class Output:
    """Preallocated output arrays of one TX to ``n_links`` receivers (padding values filled)."""

    def __init__(
        self,
        n_links: int,
        max_paths: int,
        depth: int,
        threshold_db: float,
        diffraction_range_db: float | None = None,
    ) -> None:
        k = max_paths
        self.max_paths = k
        self.threshold_db = threshold_db
        self.range_db = diffraction_range_db
        # Link-state summary over *all* candidates (not only the kept ones): the strongest path
        # and the fewest interactions of any path above the threshold.
        self.best_db = np.full(n_links, -np.inf)
        self.best_n = np.full(n_links, -1, dtype=np.int8)
        self.fewest_n = np.full(n_links, 127, dtype=np.int8)
        self.gain = np.zeros((n_links, k), dtype=np.complex64)
        self.delay = np.full((n_links, k), np.nan)
        self.angles = np.full((4, n_links, k), np.nan, dtype=np.float32)
        self.n_int = np.full((n_links, k), -1, dtype=np.int8)
        self.kinds = np.full((n_links, k, depth), -1, dtype=np.int8)
        self.points = np.full((n_links, k, depth, 3), np.nan, dtype=np.float32)
        self.valid = np.zeros((n_links, k), dtype=bool)

    def fill(self, groups: list[PathGroup], row0: int, n_block: int) -> None:
        """Steps 1-3 for the block of receivers ``row0 .. row0 + n_block``."""
        k_max = self.max_paths
        groups = [g for g in groups if len(g.link)]
        if not groups:
            return
        link = np.concatenate([g.link for g in groups])
        power = np.concatenate([np.abs(g.gain) ** 2 for g in groups])
        gid = np.concatenate(
            [np.full(len(g.link), i, dtype=np.int64) for i, g in enumerate(groups)]
        )
        local = np.concatenate([np.arange(len(g.link), dtype=np.int64) for g in groups])
        n_int = np.concatenate([g.n_interactions for g in groups])
        if self.range_db is not None and any(g.diffracted for g in groups):
            # Step 1b: diffracted paths far below their link's strongest path are dropped.
            diff = np.concatenate([np.full(len(g.link), g.diffracted) for g in groups])
            best = np.zeros(n_block)
            np.maximum.at(best, link, power)
            keep = ~diff | (power >= best[link] * 10.0 ** (-self.range_db / 10.0))
            link, power, gid, local, n_int = (x[keep] for x in (link, power, gid, local, n_int))
        order = np.lexsort((-power, link))  # stable: ties keep generation order
        link_s = link[order]
        starts = np.searchsorted(link_s, np.arange(n_block))
        rank = np.arange(len(order)) - starts[link_s]
        with np.errstate(divide="ignore"):
            db = 10.0 * np.log10(power)
        counts = db > self.threshold_db
        fewest = np.full(n_block, 127, dtype=np.int8)
        np.minimum.at(fewest, link[counts], n_int[counts])
        top = order[rank == 0]
        self.fewest_n[row0 + link[top]] = fewest[link[top]]
        self.best_db[row0 + link[top]] = db[top]
        self.best_n[row0 + link[top]] = n_int[top]
        keep = rank < k_max
        order, link_s, rank = order[keep], link_s[keep], rank[keep]
        sel_g, sel_l = gid[order], local[order]
        for i, g in enumerate(groups):
            mine = np.flatnonzero(sel_g == i)
            if len(mine) == 0:
                continue
            idx = sel_l[mine]
            rows, cols = row0 + link_s[mine], rank[mine]
            det = g.materialize(idx)
            self.gain[rows, cols] = g.gain[idx].astype(np.complex64)
            self.delay[rows, cols] = g.length_m[idx] / SPEED_OF_LIGHT
            d = det.kinds.shape[1]
            self.kinds[rows, cols, :d] = det.kinds
            self.points[rows, cols, :d] = det.points.astype(np.float32)
            self.n_int[rows, cols] = det.n_interactions
            self.angles[2, rows, cols], self.angles[3, rows, cols] = azimuth_elevation_deg(det.aod)
            self.angles[0, rows, cols], self.angles[1, rows, cols] = azimuth_elevation_deg(det.aoa)
            self.valid[rows, cols] = True

    def paths(self, tx: np.ndarray, rx: np.ndarray) -> Paths:
        """Step 4: the :class:`Paths` with link states over all candidates."""
        # link_states on a two-column summary (strongest path, fewest-interaction counting path)
        # gives the same states as on every candidate path of the link.
        summary_db = np.stack([self.best_db, self.best_db], axis=1)
        summary_n = np.stack([self.best_n, self.fewest_n], axis=1)
        summary_valid = np.stack([self.best_n >= 0, self.fewest_n < 127], axis=1)
        state, strongest = link_states(summary_db, summary_n, summary_valid, self.threshold_db)
        a = self.angles
        return Paths(
            tx_position=np.asarray(tx, dtype=np.float64).copy(),
            rx_position=np.asarray(rx, dtype=np.float64).copy(),
            gain=self.gain,
            delay_s=self.delay,
            aoa_az_deg=a[0],
            aoa_el_deg=a[1],
            aod_az_deg=a[2],
            aod_el_deg=a[3],
            n_interactions=self.n_int,
            kinds=self.kinds,
            points=self.points,
            valid=self.valid,
            link_state=state,
            strongest_n_interactions=strongest,
        )


def assemble(
    groups: list[PathGroup],
    tx: np.ndarray,
    rx: np.ndarray,
    max_paths: int,
    depth: int,
    threshold_db: float,
    diffraction_range_db: float | None = None,
) -> Paths:
    """Paths of one TX to the receivers ``rx (L, 3)`` from candidate ``groups`` (one block)."""
    out = Output(len(rx), max_paths, depth, threshold_db, diffraction_range_db)
    out.fill(groups, 0, len(rx))
    return out.paths(tx, rx)
