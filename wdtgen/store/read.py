"""Reading a store: what is at a path, its root attributes and layout, the xarray dataset.

``store_status(path)`` never modifies anything and never raises for a foreign path;
``open_group`` / ``read_attrs`` / ``read_layout`` are the store-level reads the other modules
(and :mod:`wdtgen.pipeline`) use instead of zarr calls of their own; ``open_dataset`` is the
user-facing read.
"""

from __future__ import annotations

import contextlib
import json
import os
import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import zarr

from ..errors import StoreError
from .schema import SCHEMA_ATTR, StoreLayout

StorePath = str | os.PathLike


@contextlib.contextmanager
def quiet_zarr() -> Iterator[None]:
    """Silence zarr's 'consolidated metadata is not in the v3 spec' warning."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*[Cc]onsolidated metadata.*")
        yield


def open_group(path: StorePath, mode: str = "r") -> zarr.Group:
    """The store's root zarr group (``mode`` "r" or "r+"), without consolidated metadata."""
    with quiet_zarr():
        return zarr.open_group(str(path), mode=mode, use_consolidated=False)


@dataclass(frozen=True)
class StoreStatus:
    """What is at a path: exists, is a wdtgen store, complete, units done / total."""

    path: Path
    exists: bool
    is_store: bool
    complete: bool = False
    units_done: int = 0
    units_total: int = 0
    config_sha256: str = ""


def store_status(path: StorePath) -> StoreStatus:
    """Inspect ``path`` without modifying it."""
    p = Path(path)
    if not p.exists():
        return StoreStatus(p, exists=False, is_store=False)
    try:
        group = open_group(p, "r")
    except Exception:  # not a zarr group at all
        return StoreStatus(p, exists=True, is_store=False)
    attrs = group.attrs.asdict()
    if SCHEMA_ATTR not in attrs or "unit_done" not in group:
        return StoreStatus(p, exists=True, is_store=False)
    done = np.asarray(group["unit_done"][...])
    return StoreStatus(
        p,
        exists=True,
        is_store=True,
        complete=bool(attrs.get("complete", False)),
        units_done=int(done.sum()),
        units_total=int(done.size),
        config_sha256=str(attrs.get("config_sha256", "")),
    )


def read_attrs(store: zarr.Group | StorePath) -> dict:
    """The root attributes of a store (a copy)."""
    group = store if isinstance(store, zarr.Group) else open_group(store, "r")
    return group.attrs.asdict()


def read_layout(store: zarr.Group | StorePath) -> StoreLayout:
    """The :class:`~wdtgen.store.schema.StoreLayout` recorded in a store's ``layout``."""
    return StoreLayout.from_dict(read_attrs(store)["layout"])


def store_size_bytes(path: StorePath) -> tuple[int, int]:
    """(bytes on disk, number of files) of a local store."""
    total, files = 0, 0
    for root, _dirs, names in os.walk(path):
        for n in names:
            total += os.path.getsize(os.path.join(root, n))
            files += 1
    return total, files


def open_dataset(path: StorePath, allow_incomplete: bool = False, chunks=None):
    """The store as a lazily loaded ``xarray.Dataset``, with coordinates ``tx``, ``rx``,
    ``tx_x`` ... ``rx_z``, ``rx_row``, ``rx_col`` (schema >= 2).

    ``chunks=None`` (default) reads on access without dask (indexing reads only the chunks it
    needs; loading everything is ~4x faster than through dask); ``chunks={}`` gives dask arrays
    chunked like the store, as ``xarray.open_zarr`` does.

    ``path`` may also be a netCDF-4 / HDF5 file written by ``wdtgen export --format
    netcdf|hdf5`` (or :func:`wdtgen.store.formats.to_netcdf`): its JSON-encoded attributes are
    decoded, so the dataset equals the store's.

    Raises StoreError for a path that is not a wdtgen store, or for an incomplete store unless
    ``allow_incomplete`` (then a RuntimeWarning; unwritten values read as the fill values).
    """
    import xarray as xr

    from .formats import NETCDF_SUFFIXES, decode_file_dataset

    p = Path(path)
    if p.is_file() and p.suffix.lower() in NETCDF_SUFFIXES:
        try:
            ds = xr.open_dataset(p, engine="h5netcdf", chunks=chunks)
        except Exception as exc:  # noqa: BLE001 - any unreadable file is bad input
            raise StoreError(f"{p} is not a readable netCDF-4 / HDF5 file: {exc}") from None
        ds = decode_file_dataset(ds)
        if SCHEMA_ATTR not in ds.attrs:
            raise StoreError(f"{p} holds no wdtgen dataset (no '{SCHEMA_ATTR}' attribute)")
        return ds
    status = store_status(path)
    if not status.exists:
        raise StoreError(f"no store at {path}")
    if not status.is_store:
        raise StoreError(f"{path} is not a wdtgen store (no '{SCHEMA_ATTR}' attribute)")
    if not status.complete:
        msg = (
            f"{path} is incomplete ({status.units_done} of {status.units_total} units written): "
            "finish it by running the same `wdtgen build` command again (it resumes where it "
            "stopped)"
        )
        if not allow_incomplete:
            raise StoreError(msg + ", or open it with allow_incomplete=True")
        warnings.warn(msg, RuntimeWarning, stacklevel=2)
    with quiet_zarr():
        root = json.loads((Path(path) / "zarr.json").read_text())
        consolidated = root.get("consolidated_metadata") is not None
        try:
            return xr.open_zarr(str(path), consolidated=consolidated, zarr_format=3, chunks=chunks)
        except Exception as exc:  # noqa: BLE001 - e.g. a corrupt coordinate chunk
            raise StoreError(
                f"{path} cannot be opened ({type(exc).__name__}: {exc}); the store is damaged: "
                f"`wdtgen inspect --verify {path}` locates the damage"
            ) from None
