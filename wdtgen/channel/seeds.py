"""Per-link seeds: a pure function of (run seed, map, tx, rx), independent of batching."""

from __future__ import annotations

import zlib
from collections.abc import Sequence

import numpy as np

_M1, _M2 = np.uint64(0xBF58476D1CE4E5B9), np.uint64(0x94D049BB133111EB)


def _splitmix64(x: np.ndarray) -> np.ndarray:
    x = (x + np.uint64(0x9E3779B97F4A7C15)).astype(np.uint64)
    x = (x ^ (x >> np.uint64(30))) * _M1
    x = (x ^ (x >> np.uint64(27))) * _M2
    return x ^ (x >> np.uint64(31))


def link_seeds(
    run_seed: int, map_name: str, tx_index: int, rx_index: np.ndarray | Sequence[int]
) -> np.ndarray:
    """(L,) uint64 seeds, one per RX point, mixed from (run_seed, crc32(map_name), tx, rx)."""
    rx = np.asarray(rx_index, dtype=np.int64).astype(np.uint64)
    with np.errstate(over="ignore"):
        h = _splitmix64(np.uint64(int(run_seed) % 2**64))
        h = _splitmix64(h ^ np.uint64(zlib.crc32(map_name.encode("utf-8"))))
        h = _splitmix64(h ^ np.uint64(int(tx_index) % 2**64))
        return _splitmix64(h ^ rx)


def link_generators(seeds, n_links: int) -> list[np.random.Generator]:
    """One Generator per link from (L,) integer seeds, a list of SeedSequences or one
    SeedSequence (spawned; then link i's stream depends on its position in the batch)."""
    if isinstance(seeds, np.random.SeedSequence):
        return [np.random.default_rng(s) for s in seeds.spawn(n_links)]
    seeds = list(seeds) if not isinstance(seeds, np.ndarray) else seeds
    if len(seeds) != n_links:
        from ..errors import ConfigError

        raise ConfigError(f"need one seed per link: got {len(seeds)} seeds for {n_links} links")
    if isinstance(seeds, np.ndarray):
        return [np.random.default_rng(int(s)) for s in seeds]
    return [np.random.default_rng(s) for s in seeds]
