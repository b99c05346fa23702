"""Work units and their random seeds.

A build is split into units ``(tx, rx block)``: one transmitter and ``rx_per_unit`` consecutive
receivers (the last block may be shorter). A unit is the grain of parallelism, of the store's
chunks along ``rx`` and of resumption.

Randomness (never global RNG state): every random draw of a unit comes from

    unit_seed(run_seed, map_name, tx, block)
        = SeedSequence(entropy=run_seed, spawn_key=(crc32(map_name), tx, 0, block))

and, where a stage needs draws that do not depend on the block size (the channel's noise and
random phases), from the per-link seeds of :func:`wdtgen.channel.link_seeds` (a splitmix64 hash
of run seed, crc32(map_name), tx and rx, vectorised over receivers),

so the data of a unit depends only on (run seed, map, tx, block or rx) — never on the worker
that computes it, the order units run in, or how often a build was interrupted.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError

_UNIT_TAG = 0


def map_key(map_name: str) -> int:
    """crc32 of the UTF-8 map name: the map's word in every spawn key."""
    return zlib.crc32(map_name.encode("utf-8")) & 0xFFFFFFFF


def _check_seed(run_seed: int) -> int:
    if isinstance(run_seed, bool) or not isinstance(run_seed, int | np.integer) or run_seed < 0:
        raise ConfigError(f"the run seed must be an integer >= 0, got {run_seed!r}")
    return int(run_seed)


def unit_seed(run_seed: int, map_name: str, tx_index: int, block: int) -> np.random.SeedSequence:
    """The SeedSequence of unit (tx_index, rx block ``block``) of ``map_name`` in ``run_seed``."""
    key = (map_key(map_name), int(tx_index), _UNIT_TAG, int(block))
    return np.random.SeedSequence(entropy=_check_seed(run_seed), spawn_key=key)


@dataclass(frozen=True, order=True)
class Unit:
    """One work unit: transmitter ``tx`` and receivers ``rx_start:rx_stop`` (block ``block``)."""

    tx: int
    block: int
    rx_start: int
    rx_stop: int
    map_name: str = "map"
    run_seed: int = 0

    @property
    def rx_slice(self) -> slice:
        return slice(self.rx_start, self.rx_stop)

    @property
    def n_links(self) -> int:
        return self.rx_stop - self.rx_start

    @property
    def key(self) -> str:
        """A stable name, e.g. ``Bowlus-tx3-b2``."""
        return f"{self.map_name}-tx{self.tx}-b{self.block}"

    def seed(self) -> np.random.SeedSequence:
        """:func:`unit_seed` of this unit."""
        return unit_seed(self.run_seed, self.map_name, self.tx, self.block)

    def rng(self) -> np.random.Generator:
        """A fresh PCG64 generator seeded by :meth:`seed` (same draws on every call)."""
        return np.random.Generator(np.random.PCG64(self.seed()))


def make_units(
    n_tx: int, n_rx: int, rx_per_unit: int = 1024, map_name: str = "map", run_seed: int = 0
) -> list[Unit]:
    """All units of a map, tx-major then block order."""
    for name, v in (("n_tx", n_tx), ("n_rx", n_rx), ("rx_per_unit", rx_per_unit)):
        if not isinstance(v, int | np.integer) or v < 1:
            raise ConfigError(f"{name} must be an integer >= 1, got {v!r}")
    _check_seed(run_seed)
    n_blocks = -(-n_rx // rx_per_unit)
    return [
        Unit(t, b, b * rx_per_unit, min((b + 1) * rx_per_unit, n_rx), map_name, int(run_seed))
        for t in range(n_tx)
        for b in range(n_blocks)
    ]
