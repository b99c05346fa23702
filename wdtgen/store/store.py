"""Create, fill, finalise and open wdtgen Zarr v3 stores (layout: :mod:`wdtgen.store.schema`).

Life cycle of a store::

    create_store(path, layout, config, attrs, static)   # validated first, created atomically
    write_unit(store, tx, rx_slice, arrays)             # data first, then unit_done[tx, block] = 1
    mark_complete(path, stage_timings_s)                # counts, complete = true, consolidation
    open_dataset(path)                                  # xarray.Dataset; refuses incomplete stores

``create_store`` on an existing *incomplete* store built with the same configuration reopens it,
so a killed build resumes; any other existing store is refused (see its docstring).
"""

from __future__ import annotations

import asyncio
import contextlib
import datetime as _dt
import hashlib
import json
import math
import os
import shutil
import uuid
import warnings
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import zarr
from zarr.codecs import Crc32cCodec, ZstdCodec
from zarr.core.sync import sync as zarr_sync

from .. import __version__
from ..errors import ConfigError, OutputError, StoreError
from . import schema
from .card import dataset_card
from .schema import SCHEMA_ATTR, VARIABLES_BY_NAME, StoreLayout, Variable

StorePath = str | os.PathLike

#: Prefixes of unit-result keys that are metadata (e.g. ``timing_trace``), never stored as data.
METADATA_PREFIXES = ("timing_", "__")

#: Root attributes the caller must supply in ``attrs``.
REQUIRED_ATTRS = ("seed", "map_name", "map_source", "map_sha256")


@contextlib.contextmanager
def _writing() -> Iterator[None]:
    """Write every chunk, also one equal to the fill value, so that a chunk missing from a
    written unit is damage (detected by :func:`wdtgen.store.verify_store`), never a shortcut."""
    with zarr.config.set({"array.write_empty_chunks": True}):
        yield


@contextlib.contextmanager
def _quiet() -> Iterator[None]:
    """Silence zarr's 'consolidated metadata is not in the v3 spec' warning."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*[Cc]onsolidated metadata.*")
        yield


# --- configuration hashing -------------------------------------------------------------------


def canonical_json(obj: object) -> str:
    """Canonical JSON text (sorted keys, no whitespace, no NaN) of a JSON-able object."""
    try:
        return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise ConfigError(
            f"the configuration must be a JSON-able dict of str/int/float/bool/list/dict "
            f"(finite numbers only) to be stored in the store attributes: {exc}"
        ) from exc


def config_hash(config: Mapping) -> str:
    """sha256 hex digest of the canonical JSON of ``config``."""
    return hashlib.sha256(canonical_json(config).encode()).hexdigest()


def _flatten(d: object, prefix: str = "") -> dict[str, object]:
    if isinstance(d, Mapping):
        out: dict[str, object] = {}
        for k, v in d.items():
            out.update(_flatten(v, f"{prefix}{k}."))
        return out
    return {prefix[:-1]: d}


def config_diff(old: Mapping, new: Mapping, limit: int = 10) -> list[str]:
    """Human-readable differences ``key: old -> new`` between two configurations."""
    a, b = _flatten(json.loads(canonical_json(old))), _flatten(json.loads(canonical_json(new)))
    lines = []
    for key in sorted(set(a) | set(b)):
        if a.get(key, "<missing>") != b.get(key, "<missing>"):
            lines.append(f"{key}: {a.get(key, '<missing>')!r} -> {b.get(key, '<missing>')!r}")
    if len(lines) > limit:
        lines = [*lines[:limit], f"... and {len(lines) - limit} more"]
    return lines


# --- status -----------------------------------------------------------------------------------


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


def _open_group(path: StorePath, mode: str = "r") -> zarr.Group:
    with _quiet():
        return zarr.open_group(str(path), mode=mode, use_consolidated=False)


def store_status(path: StorePath) -> StoreStatus:
    """Inspect ``path`` without modifying it."""
    p = Path(path)
    if not p.exists():
        return StoreStatus(p, exists=False, is_store=False)
    try:
        group = _open_group(p, "r")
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


def read_layout(group: zarr.Group) -> StoreLayout:
    return StoreLayout.from_dict(group.attrs["layout"])


# --- creation ---------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class StaticData:
    """The static arrays of a store, known before any unit is computed.

    tx_position (T, 3) float64 [m]; rx_position (R, 3) float64 [m]; rx_grid_index (R, 2) int32;
    floor_map (H, W) uint8 with floor_resolution_m [m] and floor_origin_xy_m [m];
    nav_map (h, w) uint8 (1 free) with nav_resolution_m [m] and nav_origin_xy_m [m].
    """

    tx_position: np.ndarray
    rx_position: np.ndarray
    rx_grid_index: np.ndarray
    floor_map: np.ndarray
    floor_resolution_m: float
    floor_origin_xy_m: tuple[float, float]
    nav_map: np.ndarray
    nav_resolution_m: float
    nav_origin_xy_m: tuple[float, float]

    @classmethod
    def from_stages(cls, floorplan, rx_grid, nav_grid, tx_position: np.ndarray) -> StaticData:
        """From a ``Floorplan``, an ``RxGrid``, a ``NavGrid`` and (T, 3) TX positions [m]."""
        return cls(
            tx_position=np.asarray(tx_position, np.float64).reshape(-1, 3),
            rx_position=np.asarray(rx_grid.positions, np.float64),
            rx_grid_index=np.asarray(rx_grid.index, np.int32),
            floor_map=np.asarray(floorplan.grid, np.uint8),
            floor_resolution_m=float(floorplan.resolution_m),
            floor_origin_xy_m=tuple(float(v) for v in floorplan.origin_xy_m),
            nav_map=np.asarray(nav_grid.free, np.uint8),
            nav_resolution_m=float(nav_grid.resolution_m),
            nav_origin_xy_m=tuple(float(v) for v in nav_grid.origin_xy_m),
        )

    def arrays(self) -> dict[str, np.ndarray]:
        """Every static variable; the coordinate variables derived from the positions."""
        tx = np.asarray(self.tx_position, np.float64)
        rx = np.asarray(self.rx_position, np.float64)
        idx = np.asarray(self.rx_grid_index)
        for name, arr, cols in (("tx_position", tx, 3), ("rx_position", rx, 3),
                                ("rx_grid_index", idx, 2)):  # fmt: skip
            if arr.ndim != 2 or arr.shape[1] != cols:
                raise ConfigError(f"store: {name} must be (n, {cols}), got shape {arr.shape}")
        derived = {"tx": np.arange(len(tx), dtype=np.int32)}
        derived["rx"] = np.arange(len(rx), dtype=np.int32)
        for i, a in enumerate("xyz"):
            derived[f"tx_{a}"], derived[f"rx_{a}"] = tx[:, i], rx[:, i]
        derived["rx_row"], derived["rx_col"] = idx[:, 0], idx[:, 1]
        return {
            name: derived[name] if name in derived else getattr(self, name)
            for name in schema.STATIC_VARIABLES
        }

    def grid_attrs(self, name: str) -> dict:
        prefix = "floor" if name == "floor_map" else "nav"
        return {
            "resolution_m": float(getattr(self, f"{prefix}_resolution_m")),
            "origin_xy_m": [float(v) for v in getattr(self, f"{prefix}_origin_xy_m")],
        }


def map_attrs(floorplan, seed: int) -> dict:
    """The required root attributes (seed, map name/source/sha256) from a ``Floorplan``."""
    return {
        "seed": int(seed),
        "map_name": floorplan.name,
        "map_source": floorplan.source,
        "map_sha256": floorplan.sha256,
    }


def _validate_static(layout: StoreLayout, static: StaticData) -> dict[str, np.ndarray]:
    out = {}
    derived = {"tx", "rx", *schema.COORDINATES}  # after the arrays they come from
    for name, arr in sorted(static.arrays().items(), key=lambda kv: kv[0] in derived):
        var = VARIABLES_BY_NAME[name]
        arr = np.asarray(arr)
        want = layout.shape(var)
        if arr.shape != want:
            raise ConfigError(f"store: {name} has shape {arr.shape}, the layout expects {want}")
        if name in ("tx_position", "rx_position") and not np.all(np.isfinite(arr)):
            raise ConfigError(f"store: {name} contains non-finite coordinates")
        out[name] = np.ascontiguousarray(arr.astype(var.np_dtype, casting="same_kind"))
    for prefix in ("floor", "nav"):
        res = getattr(static, f"{prefix}_resolution_m")
        org = tuple(getattr(static, f"{prefix}_origin_xy_m"))
        if not (isinstance(res, int | float) and math.isfinite(res) and res > 0):
            raise ConfigError(f"store: {prefix}_resolution_m must be > 0 m, got {res!r}")
        if len(org) != 2 or not all(math.isfinite(float(v)) for v in org):
            raise ConfigError(f"store: {prefix}_origin_xy_m must be two finite numbers, got {org}")
    return out


def _validate_attrs(attrs: Mapping) -> dict:
    missing = [k for k in REQUIRED_ATTRS if k not in attrs]
    if missing:
        raise ConfigError(f"store: missing root attributes {missing} (expected {REQUIRED_ATTRS})")
    reserved = {SCHEMA_ATTR, "config", "config_sha256", "layout", "complete", "created_utc"}
    reserved |= {"coordinates", "dataset_card"}
    clash = sorted(reserved & set(attrs))
    if clash:
        raise ConfigError(f"store: attributes {clash} are set by wdtgen itself")
    canonical_json(dict(attrs))  # JSON-able
    return dict(attrs)


def _utc_now() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")


def _create_array(group: zarr.Group, var: Variable, layout: StoreLayout, attrs: dict) -> zarr.Array:
    chunks, shards = layout.chunks_and_shards(var)
    return group.create_array(
        var.name,
        shape=layout.shape(var),
        dtype=var.np_dtype,
        chunks=chunks,
        shards=shards,
        compressors=(ZstdCodec(level=schema.ZSTD_LEVEL), Crc32cCodec()),
        fill_value=var.fill,
        dimension_names=var.dims,
        attributes=attrs,
    )


def _write_skeleton(
    path: Path, layout: StoreLayout, config: dict, attrs: dict, static: dict, static_obj: StaticData
) -> None:
    root_attrs = {
        SCHEMA_ATTR: schema.SCHEMA_VERSION,
        "wdtgen_version": __version__,
        "config": config,
        "config_sha256": config_hash(config),
        "layout": layout.to_dict(),
        "created_utc": _utc_now(),
        "complete": False,
        "coordinates": " ".join(schema.COORDINATES),
        **attrs,
    }
    root_attrs["dataset_card"] = dataset_card(root_attrs)
    with _quiet(), _writing():
        group = zarr.open_group(str(path), mode="w-", attributes=root_attrs, zarr_format=3)
        for var in schema.VARIABLES:
            var_attrs = var.attrs()
            if var.name in ("floor_map", "nav_map"):
                var_attrs.update(static_obj.grid_attrs(var.name))
            if var.name == "unit_done":
                var_attrs["rx_block_size"] = layout.rx_block
            arr = _create_array(group, var, layout, var_attrs)
            if var.name in static:
                arr[...] = static[var.name]
        zarr.consolidate_metadata(str(path))


def _check_resumable(
    path: Path, layout: StoreLayout, config: dict, new_attrs: dict, static: dict
) -> zarr.Group:
    group = _open_group(path, "r+")
    attrs = group.attrs.asdict()
    if attrs.get(SCHEMA_ATTR) != schema.SCHEMA_VERSION:
        raise StoreError(
            f"{path} was written with store schema {attrs.get(SCHEMA_ATTR)!r}, this wdtgen writes "
            f"{schema.SCHEMA_VERSION}; rebuild it with --overwrite"
        )
    if attrs.get("config_sha256") != config_hash(config):
        diff = "\n  ".join(config_diff(attrs.get("config", {}), config))
        raise StoreError(
            f"{path} is an unfinished store of a different configuration; refusing to mix "
            f"builds. Differences (stored -> requested):\n  {diff}\nRerun with the stored "
            f"configuration (`wdtgen build --config {path}`) to finish it, or pass --overwrite "
            "to start again."
        )
    changed = [k for k in REQUIRED_ATTRS if attrs.get(k) != new_attrs.get(k)]
    if changed:
        diff = ", ".join(f"{k}: {attrs.get(k)!r} -> {new_attrs.get(k)!r}" for k in changed)
        raise StoreError(
            f"{path} is an unfinished store of another run ({diff}); refusing to mix builds. "
            "Use the stored seed and map to finish it, or pass --overwrite to start again."
        )
    stored = attrs.get("layout")
    if stored != layout.to_dict():
        raise StoreError(
            f"{path} is an unfinished store with layout {stored}, the build asks for "
            f"{layout.to_dict()}; pass --overwrite to start again"
        )
    derived = {"tx", "rx", *schema.COORDINATES}  # checked after the arrays they come from
    for name, arr in sorted(static.items(), key=lambda kv: kv[0] in derived):
        if not np.array_equal(np.asarray(group[name][...]), arr, equal_nan=arr.dtype.kind == "f"):
            raise StoreError(
                f"{path}: stored {name} differs from this build's; pass --overwrite to start again"
            )
    return group


def create_store(
    path: StorePath,
    layout: StoreLayout,
    config: Mapping,
    attrs: Mapping,
    static: StaticData,
    overwrite: bool = False,
) -> zarr.Group:
    """Create (or reopen, to resume) the store at ``path``; returns the zarr group (r+).

    Everything is validated before anything is written, and a new store is assembled in a hidden
    sibling directory and renamed into place, so bad input never leaves a half-written store.

    * nothing at ``path``: create it;
    * an incomplete store of the same configuration, layout and static arrays: reopen (resume);
    * an incomplete store of another configuration: StoreError listing the differences;
    * a complete store: OutputError unless ``overwrite``;
    * anything else at ``path`` (a file, a foreign directory): OutputError.
    ``overwrite=True`` replaces an existing wdtgen store or an empty directory, never a foreign
    one.
    """
    config = json.loads(canonical_json(dict(config)))
    attrs = _validate_attrs(attrs)
    static_arrays = _validate_static(layout, static)
    path = Path(path)
    status = store_status(path)
    if status.exists and not status.is_store:
        empty_dir = path.is_dir() and not any(path.iterdir())
        if not empty_dir:
            raise OutputError(
                f"{path} exists and is not a wdtgen store; refusing to replace it. Choose "
                "another output path or remove it yourself."
            )
    if status.is_store and not overwrite:
        if status.complete:
            raise OutputError(
                f"{path} is a complete wdtgen store; pass --overwrite (overwrite=True) to "
                "replace it, or choose another output path"
            )
        return _check_resumable(path, layout, config, attrs, static_arrays)

    parent = path.parent if str(path.parent) else Path(".")
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create the output directory {parent}: {exc}") from exc
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(f"the output directory {parent} is not writable")

    for stale in (
        *parent.glob(f".{path.name}.creating-*"),
        *parent.glob(f".{path.name}.replaced-*"),
    ):
        shutil.rmtree(stale, ignore_errors=True)  # left by a create killed midway
    tmp = parent / f".{path.name}.creating-{uuid.uuid4().hex[:12]}"
    try:
        _write_skeleton(tmp, layout, config, attrs, static_arrays, static)
    except OSError as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        raise OutputError(f"cannot write the store {path}: {exc}") from exc
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    old = None
    if status.exists:
        old = parent / f".{path.name}.replaced-{uuid.uuid4().hex[:12]}"
        os.rename(path, old)
    try:
        os.rename(tmp, path)
    except OSError as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        if old is not None:
            os.rename(old, path)
        raise OutputError(f"cannot move the new store into place at {path}: {exc}") from exc
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
    return _open_group(path, "r+")


# --- writing units ----------------------------------------------------------------------------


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
    ``unit_done[tx, rx_slice.start // rx_block] = 1`` — in that order, so a kill at any moment
    leaves either a finished unit or one the next run redoes (writes are atomic per file).
    """

    def __init__(self, store: zarr.Group | StorePath):
        self.group = store if isinstance(store, zarr.Group) else _open_group(store, "r+")
        self.layout = read_layout(self.group)
        self.arrays = {name: self.group[name] for name in (*schema.UNIT_VARIABLES, "unit_done")}

    def check(self, tx_index: int, rx_slice: slice, arrays: Mapping[str, np.ndarray]) -> dict:
        lay = self.layout
        start, stop = rx_slice.start or 0, rx_slice.stop
        if not (0 <= tx_index < lay.n_tx):
            raise IndexError(f"tx index {tx_index} outside 0..{lay.n_tx - 1}")
        expect_stop = min(start + lay.rx_block, lay.n_rx)
        if start % lay.rx_block or stop != expect_stop or rx_slice.step not in (None, 1):
            raise ValueError(
                f"rx slice {rx_slice} is not one rx block ({start}:{expect_stop}, "
                f"rx_block {lay.rx_block})"
            )
        return check_unit_arrays(lay, stop - start, arrays)

    def write(self, tx_index: int, rx_slice: slice, arrays: Mapping[str, np.ndarray]) -> None:
        data = self.check(tx_index, rx_slice, arrays)
        sl = slice(rx_slice.start or 0, rx_slice.stop)
        region = (slice(tx_index, tx_index + 1), sl)

        async def _write_all() -> None:  # the unit's variables concurrently (distinct files)
            await asyncio.gather(
                *(
                    self.arrays[name].async_array.setitem(region, arr[None])
                    for name, arr in data.items()
                )
            )

        with _writing():
            zarr_sync(_write_all())  # every data write has finished before the record below
            block = sl.start // self.layout.rx_block
            self.arrays["unit_done"][tx_index, block] = 1

    def done(self) -> np.ndarray:
        """(n_tx, n_blocks) bool: units already written."""
        return np.asarray(self.arrays["unit_done"][...]).astype(bool)


def write_unit(
    store: zarr.Group | UnitWriter | StorePath,
    tx_index: int,
    rx_slice: slice,
    arrays: Mapping[str, np.ndarray],
) -> None:
    """Write one unit's arrays ``{name: (n_links, ...)}`` and then its completion record.

    Keys starting with ``timing_`` (per-unit stage seconds) or ``__`` are metadata, ignored."""
    writer = store if isinstance(store, UnitWriter) else UnitWriter(store)
    writer.write(tx_index, rx_slice, arrays)


# --- finalising and reading -------------------------------------------------------------------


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
    group = store if isinstance(store, zarr.Group) else _open_group(store, "r+")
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
        "completed_utc": _utc_now(),
        **dict(extra_attrs or {}),
    }
    canonical_json(new)
    group.attrs.update({**new, "complete": True})  # one atomic write of the root zarr.json
    with _quiet():  # then the consolidated copy (open_dataset copes with a kill in between)
        zarr.consolidate_metadata(group.store)
    return counts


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
    with _quiet():
        root = json.loads((Path(path) / "zarr.json").read_text())
        consolidated = root.get("consolidated_metadata") is not None
        try:
            return xr.open_zarr(str(path), consolidated=consolidated, zarr_format=3, chunks=chunks)
        except Exception as exc:  # noqa: BLE001 - e.g. a corrupt coordinate chunk
            raise StoreError(
                f"{path} cannot be opened ({type(exc).__name__}: {exc}); the store is damaged: "
                f"`wdtgen inspect --verify {path}` locates the damage"
            ) from None


def store_size_bytes(path: StorePath) -> tuple[int, int]:
    """(bytes on disk, number of files) of a local store."""
    total, files = 0, 0
    for root, _dirs, names in os.walk(path):
        for n in names:
            total += os.path.getsize(os.path.join(root, n))
            files += 1
    return total, files


def remove_partial_files(path: StorePath) -> int:
    """Delete temporary ``*.partial`` files a killed writer left behind; returns their count."""
    n = 0
    for p in Path(path).rglob("*.partial"):
        with contextlib.suppress(FileNotFoundError):
            p.unlink()
            n += 1
    return n
