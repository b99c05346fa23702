"""From candidate path groups to :class:`Paths`: strongest ``max_paths`` per link, angles, states.

Engines hand over :class:`PathGroup` objects: cheap per-path arrays (link, complex gain, length) for
ranking, and a ``materialize`` callback that builds interaction kinds, points and directions only
for the paths that are kept. Steps:

1. Concatenate the groups in generation order (deterministic) and rank each link's paths by power
   ``|a|^2`` descending with a *stable* sort, so ties keep generation order.
2. Keep the first ``max_paths`` per link; materialise them group by group.
3. Scatter into (L, K) / (L, K, D) arrays, angles from the direction vectors (world frame).
4. Link states with :func:`wdtgen.trace.paths.link_states` on the stored (complex64) gains.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .geometry import SPEED_OF_LIGHT, azimuth_elevation_deg
from .paths import Paths, link_states


@dataclass(frozen=True, eq=False)
class Detail:
    """Materialised paths: n_interactions (n,) int8, kinds (n, D) int8 (-1 pad), points (n, D, 3)
    float64 [m] (NaN pad), aod (n, 3) unit departure direction at the TX, aoa (n, 3) unit vector
    pointing from the RX towards where the wave arrives from."""

    n_interactions: np.ndarray
    kinds: np.ndarray
    points: np.ndarray
    aod: np.ndarray
    aoa: np.ndarray


@dataclass(frozen=True, eq=False)
class PathGroup:
    """Candidate paths of one kind: link (N,) int64 receiver index in the block, gain (N,)
    complex128 field transfer, length_m (N,) float64 [m]; ``materialize(idx)`` -> Detail."""

    link: np.ndarray
    gain: np.ndarray
    length_m: np.ndarray
    materialize: Callable[[np.ndarray], Detail]


def assemble(
    groups: list[PathGroup],
    tx: np.ndarray,
    rx: np.ndarray,
    max_paths: int,
    depth: int,
    threshold_db: float,
) -> Paths:
    """Paths of one TX to the receivers ``rx (L, 3)`` from candidate ``groups``."""
    n_links, k_max = len(rx), max_paths
    groups = [g for g in groups if len(g.link)]
    if groups:
        link = np.concatenate([g.link for g in groups])
        power = np.concatenate([np.abs(g.gain) ** 2 for g in groups])
        gid = np.concatenate(
            [np.full(len(g.link), i, dtype=np.int64) for i, g in enumerate(groups)]
        )
        local = np.concatenate([np.arange(len(g.link), dtype=np.int64) for g in groups])
    else:
        link = power = gid = local = np.zeros(0, dtype=np.int64)
    order = np.lexsort((-power, link))  # stable: ties keep generation order
    link_s = link[order]
    starts = np.searchsorted(link_s, np.arange(n_links))
    rank = np.arange(len(order)) - starts[link_s]
    keep = rank < k_max
    order, link_s, rank = order[keep], link_s[keep], rank[keep]

    gain = np.zeros((n_links, k_max), dtype=np.complex64)
    delay = np.full((n_links, k_max), np.nan)
    angles = np.full((4, n_links, k_max), np.nan, dtype=np.float32)
    n_int = np.full((n_links, k_max), -1, dtype=np.int8)
    kinds = np.full((n_links, k_max, depth), -1, dtype=np.int8)
    points = np.full((n_links, k_max, depth, 3), np.nan, dtype=np.float32)
    valid = np.zeros((n_links, k_max), dtype=bool)
    sel_g, sel_l = gid[order], local[order]
    for i, g in enumerate(groups):
        mine = np.flatnonzero(sel_g == i)
        if len(mine) == 0:
            continue
        idx = sel_l[mine]
        rows, cols = link_s[mine], rank[mine]
        det = g.materialize(idx)
        gain[rows, cols] = g.gain[idx].astype(np.complex64)
        delay[rows, cols] = g.length_m[idx] / SPEED_OF_LIGHT
        d = det.kinds.shape[1]
        kinds[rows, cols, :d] = det.kinds
        points[rows, cols, :d] = det.points.astype(np.float32)
        n_int[rows, cols] = det.n_interactions
        angles[2, rows, cols], angles[3, rows, cols] = azimuth_elevation_deg(det.aod)
        angles[0, rows, cols], angles[1, rows, cols] = azimuth_elevation_deg(det.aoa)
        valid[rows, cols] = True
    with np.errstate(divide="ignore"):
        gain_db = np.where(valid, 20.0 * np.log10(np.abs(gain.astype(np.complex128))), -np.inf)
    state, strongest = link_states(gain_db, n_int, valid, threshold_db)
    return Paths(
        tx_position=np.asarray(tx, dtype=np.float64).copy(),
        rx_position=np.asarray(rx, dtype=np.float64).copy(),
        gain=gain,
        delay_s=delay,
        aoa_az_deg=angles[0],
        aoa_el_deg=angles[1],
        aod_az_deg=angles[2],
        aod_el_deg=angles[3],
        n_interactions=n_int,
        kinds=kinds,
        points=points,
        valid=valid,
        link_state=state,
        strongest_n_interactions=strongest,
    )


def concatenate(blocks: list[Paths], tx: np.ndarray) -> Paths:
    """Join per-block :class:`Paths` of the same TX along the link axis."""
    if len(blocks) == 1:
        return blocks[0]
    cat = {
        name: np.concatenate([getattr(b, name) for b in blocks])
        for name in (
            "rx_position",
            "gain",
            "delay_s",
            "aoa_az_deg",
            "aoa_el_deg",
            "aod_az_deg",
            "aod_el_deg",
            "n_interactions",
            "kinds",
            "points",
            "valid",
            "link_state",
            "strongest_n_interactions",
        )
    }
    return Paths(tx_position=np.asarray(tx, dtype=np.float64).copy(), **cat)
