"""Writing a store: the units' results, then finalising it.

``UnitWriter(store).write(tx, rx_slice, arrays)`` (the runner keeps one writer per build) or
``write_unit`` (one call) write a unit's data first and its ``unit_done`` record after it;
``mark_complete`` finalises a store whose units are all written. Keys of a unit result that
start with ``timing_`` or ``__`` are metadata (per-unit stage seconds), never stored.
"""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import Iterator, Mapping
from pathlib import Path

import numpy as np
import zarr

from ..errors import StoreError
from . import schema
from .attrs import canonical_json, utc_now
from .read import StorePath, open_group, quiet_zarr, read_layout
from .schema import VARIABLES_BY_NAME, StoreLayout

#: Keys of a unit result starting with this prefix are per-unit stage seconds
#: (``timing_trace: 1.2``), not data (summed by the runner into ``RunReport.stage_seconds``).
TIMING_PREFIX = "timing_"

#: Prefixes of unit-result keys that are metadata (e.g. ``timing_trace``), never stored as data.
METADATA_PREFIXES = (TIMING_PREFIX, "__")


@contextlib.contextmanager
def writing_every_chunk() -> Iterator[None]:
    """Write every chunk, also one equal to the fill value, so that a chunk missing from a
    written unit is damage (detected by :func:`wdtgen.store.verify_store`), never a shortcut."""
    with zarr.config.set({"array.write_empty_chunks": True}):
        yield


def check_unit_arrays(layout: StoreLayout, n_links: int, arrays: Mapping[str, np.ndarray]) -> dict:
    """The unit variables of ``arrays`` as the store's dtypes, after checking that every one is
    there with shape ``(n_links, ...)`` of ``layout`` (ValueError otherwise)."""
    names = {k for k in arrays if not k.startswith(METADATA_PREFIXES)}
    missing = sorted(set(schema.UNIT_VARIABLES) - names)
    extra = sorted(names - set(schema.UNIT_VARIABLES))
    if missing or extra:
        raise ValueError(f"unit arrays: missing {missing}, unexpected {extra}")
    out = {}
    for name in schema.UNIT_VARIABLES:
        var = VARIABLES_BY_NAME[name]
        arr = np.asarray(arrays[name])
        want = (n_links, *layout.shape(var)[2:])
        if arr.shape != want:
            raise ValueError(f"unit array {name} has shape {arr.shape}, expected {want}")
        out[name] = arr.astype(var.np_dtype, casting="same_kind", copy=False)
    return out


class UnitWriter:
    """Writes unit results into an open store, caching the array handles.

    ``write(tx, rx_slice, arrays)`` writes every unit variable, then sets
    ``unit_done[tx, rx_slice.start // rx_per_unit] = 1`` — in that order, so a kill at any moment
    leaves either a finished unit or one the next run redoes (writes are atomic per file). The
    variables of a unit go to distinct files and are written concurrently (zarr's public async
    array API on an event loop the writer owns; ``close()`` ends it, as does a ``with`` block).
    """

    def __init__(self, store: zarr.Group | StorePath):
        self.group = store if isinstance(store, zarr.Group) else open_group(store, "r+")
        self.attrs = self.group.attrs.asdict()
        self.layout = read_layout(self.group)
        # zarr fixes an array's write_empty_chunks when the handle is opened, not when it
        # writes: the handles themselves carry it, so that an all-NaN unit (e.g. no path
        # detected in a block of receivers) is a chunk on disk, and a missing chunk is damage.
        self.arrays = {
            name: self.group[name].with_config({"write_empty_chunks": True})
            for name in (*schema.UNIT_VARIABLES, "unit_done")
        }
        self._runner: asyncio.Runner | None = None

    def check(self, tx_index: int, rx_slice: slice, arrays: Mapping[str, np.ndarray]) -> dict:
        lay = self.layout
        start, stop = rx_slice.start or 0, rx_slice.stop
        if not (0 <= tx_index < lay.n_tx):
            raise IndexError(f"tx index {tx_index} outside 0..{lay.n_tx - 1}")
        expect_stop = min(start + lay.rx_per_unit, lay.n_rx)
        if start % lay.rx_per_unit or stop != expect_stop or rx_slice.step not in (None, 1):
            raise ValueError(
                f"rx slice {rx_slice} is not one rx block ({start}:{expect_stop}, "
                f"rx_per_unit {lay.rx_per_unit})"
            )
        return check_unit_arrays(lay, stop - start, arrays)

    def _write_data(self, region: tuple[slice, slice], data: Mapping[str, np.ndarray]) -> None:
        """Every variable of ``data`` into ``region``; returns once all are written."""
        try:
            asyncio.get_running_loop()
        except RuntimeError:  # the usual case: no event loop in this thread
            pass
        else:  # called from a coroutine (e.g. a notebook): one variable after the other
            for name, arr in data.items():
                self.arrays[name][region] = arr[None]
            return

        async def write_all() -> None:
            setters = (self.arrays[n].async_array.setitem(region, a[None]) for n, a in data.items())
            await asyncio.gather(*setters)

        if self._runner is None:
            self._runner = asyncio.Runner()
        self._runner.run(write_all())

    def write(self, tx_index: int, rx_slice: slice, arrays: Mapping[str, np.ndarray]) -> None:
        data = self.check(tx_index, rx_slice, arrays)
        sl = slice(rx_slice.start or 0, rx_slice.stop)
        with writing_every_chunk():
            self._write_data((slice(tx_index, tx_index + 1), sl), data)
            self.arrays["unit_done"][tx_index, sl.start // self.layout.rx_per_unit] = 1

    def done(self) -> np.ndarray:
        """(n_tx, n_blocks) bool: units already written."""
        return np.asarray(self.arrays["unit_done"][...]).astype(bool)

    def close(self) -> None:
        if self._runner is not None:
            self._runner.close()
            self._runner = None

    def __enter__(self) -> UnitWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def write_unit(
    store: zarr.Group | UnitWriter | StorePath,
    tx_index: int,
    rx_slice: slice,
    arrays: Mapping[str, np.ndarray],
) -> None:
    """Write one unit's arrays ``{name: (n_links, ...)}`` and then its completion record.

    Keys starting with ``timing_`` (per-unit stage seconds) or ``__`` are metadata, ignored."""
    if isinstance(store, UnitWriter):
        store.write(tx_index, rx_slice, arrays)
        return
    with UnitWriter(store) as writer:
        writer.write(tx_index, rx_slice, arrays)


def link_state_counts(link_state: np.ndarray) -> dict[str, int]:
    """Counts by link state name of a link_state array."""
    ls = np.asarray(link_state).ravel()
    return {
        name: int(np.count_nonzero(ls == code)) for code, name in schema.LINK_STATE_CODES.items()
    }


def mark_complete(
    store: zarr.Group | StorePath,
    stage_timings_s: Mapping[str, float] | None = None,
    extra_attrs: Mapping | None = None,
) -> dict:
    """Finalise a store whose units are all written: counts, timings, ``complete = true``.

    Raises StoreError when units are missing. Returns the link-state counts.
    """
    group = store if isinstance(store, zarr.Group) else open_group(store, "r+")
    path = str(group.store_path)
    done = np.asarray(group["unit_done"][...])
    if not done.all():
        raise StoreError(
            f"{path}: {int(done.size - done.sum())} of {done.size} units are not written yet; "
            "run the build again (it resumes) before marking the store complete"
        )
    counts = link_state_counts(group["link_state"][...])
    new = {
        "link_state_counts": counts,
        "stage_timings_s": {k: float(v) for k, v in (stage_timings_s or {}).items()},
        "completed_utc": utc_now(),
        **dict(extra_attrs or {}),
    }
    canonical_json(new)
    group.attrs.update({**new, "complete": True})  # one atomic write of the root zarr.json
    with quiet_zarr():  # then the consolidated copy (open_dataset copes with a kill in between)
        zarr.consolidate_metadata(group.store)
    return counts


def remove_partial_files(path: StorePath) -> int:
    """Delete temporary ``*.partial`` files a killed writer left behind; returns their count."""
    n = 0
    for p in Path(path).rglob("*.partial"):
        with contextlib.suppress(FileNotFoundError):
            p.unlink()
            n += 1
    return n
