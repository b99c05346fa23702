"""The files of a Zarr v3 array, read without zarr: chunk keys, shard indexes, crc32c checksums.

:func:`array_meta` reads what :mod:`wdtgen.store.verify` needs from an array's ``zarr.json``
(chunk and shard shapes, key separator, whether chunks and shard indexes carry a crc32c);
:func:`scan_file` finds the absent and corrupt inner chunks of one chunk file (a shard: an index
of ``(offset, nbytes)`` uint64 pairs at its end, ``2**64 - 1`` twice for an absent chunk).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import StoreError

#: Offset and length of an absent chunk in a shard index.
EMPTY = np.uint64(2**64 - 1)


@dataclass(frozen=True)
class ArrayMeta:
    """What the checks need of one array's ``zarr.json``."""

    name: str
    shape: tuple[int, ...]
    outer: tuple[int, ...]  # chunk shape of one file (shard or chunk)
    inner: tuple[int, ...] | None  # inner chunk shape of a shard, None when unsharded
    separator: str
    chunk_crc: bool
    index_crc: bool

    def outer_grid(self) -> tuple[int, ...]:
        return tuple(-(-s // c) for s, c in zip(self.shape, self.outer))

    def per_file(self) -> tuple[int, ...]:
        """Inner chunks per file along each axis (all 1 when unsharded)."""
        if self.inner is None:
            return (1,) * len(self.shape)
        return tuple(o // i for o, i in zip(self.outer, self.inner))

    def key(self, idx: Sequence[int]) -> str:
        return "c" + self.separator + self.separator.join(str(i) for i in idx)


def array_meta(name: str, meta: dict) -> ArrayMeta:
    codecs = meta["codecs"]
    outer = tuple(meta["chunk_grid"]["configuration"]["chunk_shape"])
    enc = meta.get("chunk_key_encoding", {})
    sep = enc.get("configuration", {}).get("separator", "/")
    if enc.get("name", "default") != "default":
        raise StoreError(f"{name}: unsupported chunk key encoding {enc!r}")
    inner = None
    index_crc = False
    if codecs and codecs[0]["name"] == "sharding_indexed":
        cfg = codecs[0]["configuration"]
        inner = tuple(cfg["chunk_shape"])
        if cfg.get("index_location", "end") != "end":
            raise StoreError(f"{name}: shard index at the start is not supported")
        index_crc = any(c["name"] == "crc32c" for c in cfg["index_codecs"])
        codecs = cfg["codecs"]
    chunk_crc = any(c["name"] == "crc32c" for c in codecs)
    return ArrayMeta(name, tuple(meta["shape"]), outer, inner, sep, chunk_crc, index_crc)


def crc_ok(data: memoryview | bytes) -> bool:
    import google_crc32c

    if len(data) < 4:
        return False
    body, stored = bytes(data[:-4]), bytes(data[-4:])
    return np.uint32(google_crc32c.value(body)).tobytes() == stored


def scan_file(
    am: ArrayMeta, data: bytes, size: int | None = None
) -> tuple[dict[tuple[int, ...], str], int]:
    """Inner chunk (local index) -> 'missing' / 'corrupt' for a file's bad chunks; chunks read.

    ``data`` is the whole file, or only its tail (the shard index) of a file of ``size`` bytes.
    """
    size = len(data) if size is None else size
    per = am.per_file()
    n = int(np.prod(per))
    bad: dict[tuple[int, ...], str] = {}
    if am.inner is None:
        if am.chunk_crc and not crc_ok(data):
            bad[(0,) * len(per)] = "corrupt"
        return bad, 1
    index_len = n * 16 + (4 if am.index_crc else 0)
    if len(data) < index_len:
        return {tuple(i): "corrupt" for i in np.ndindex(*per)}, n
    raw = data[len(data) - index_len :]
    if am.index_crc and not crc_ok(raw):
        return {tuple(i): "corrupt" for i in np.ndindex(*per)}, n
    table = np.frombuffer(raw[: n * 16], dtype="<u8").reshape(n, 2)
    body_len = size - index_len
    for flat, local in enumerate(np.ndindex(*per)):
        off, nbytes = table[flat]
        if off == EMPTY and nbytes == EMPTY:
            bad[tuple(local)] = "missing"
        elif off + nbytes > body_len:
            bad[tuple(local)] = "corrupt"
        elif am.chunk_crc and not crc_ok(memoryview(data)[int(off) : int(off + nbytes)]):
            # (only with the whole file in data: chunk_crc is off in quick mode)
            bad[tuple(local)] = "corrupt"
    return bad, n


def read_chunk_file(f: Path, am: ArrayMeta, quick: bool) -> tuple[bytes, int]:
    """(bytes, file size) of a chunk file; ``quick``: only a shard's index (nothing of a
    single chunk)."""
    if not quick:
        data = f.read_bytes()
        return data, len(data)
    if am.inner is None:
        return b"", f.stat().st_size  # FileNotFoundError when absent
    n = int(np.prod(am.per_file())) * 16 + (4 if am.index_crc else 0)
    with open(f, "rb") as fh:
        size = fh.seek(0, 2)
        fh.seek(max(size - n, 0))
        return fh.read(), size
