"""Creating a store: validate everything, then write the skeleton atomically (or resume).

``create_store(path, layout, config, attrs, static)`` writes the root attributes, every array
of the schema (chunked and sharded as the layout says) and the static arrays, in a hidden
sibling folder that is renamed into place; an existing *incomplete* store of the same build is
reopened instead, so a killed build resumes.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import zarr
from zarr.codecs import Crc32cCodec, ZstdCodec

from .. import __version__
from ..atomic import atomic_path, remove_stale_temporaries, writable_folder
from ..errors import ConfigError, OutputError, StoreError
from . import schema
from .attrs import (
    canonical_json,
    changed_run_attrs,
    config_diff,
    config_hash,
    same_build,
    utc_now,
    validate_attrs,
)
from .card import dataset_card
from .read import StorePath, open_group, quiet_zarr, read_attrs, store_status
from .schema import SCHEMA_ATTR, VARIABLES_BY_NAME, StoreLayout, Variable
from .write import writing_every_chunk

#: Static variables derived from others (checked after the arrays they come from).
_DERIVED = frozenset({"tx", "rx", *schema.COORDINATES})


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
        columns = (("tx_position", tx, 3), ("rx_position", rx, 3), ("rx_grid_index", idx, 2))
        for name, arr, cols in columns:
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
        """``resolution_m`` and ``origin_xy_m`` of ``floor_map`` or ``nav_map``."""
        prefix = "floor" if name == "floor_map" else "nav"
        return {
            "resolution_m": float(getattr(self, f"{prefix}_resolution_m")),
            "origin_xy_m": [float(v) for v in getattr(self, f"{prefix}_origin_xy_m")],
        }


def _validate_static(layout: StoreLayout, static: StaticData) -> dict[str, np.ndarray]:
    out = {}
    for name, arr in sorted(static.arrays().items(), key=lambda kv: kv[0] in _DERIVED):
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
    path: Path,
    layout: StoreLayout,
    config: dict,
    attrs: dict,
    arrays: dict[str, np.ndarray],
    static: StaticData,
) -> None:
    """The whole store at ``path``: root attributes, every schema array, the static ``arrays``
    (validated) and the grid attributes of ``static``."""
    root_attrs = {
        SCHEMA_ATTR: schema.SCHEMA_VERSION,
        "wdtgen_version": __version__,
        "config": config,
        "config_sha256": config_hash(config),
        "layout": layout.to_dict(),
        "created_utc": utc_now(),
        "complete": False,
        "coordinates": " ".join(schema.COORDINATES),
        **attrs,
    }
    root_attrs["dataset_card"] = dataset_card(root_attrs)
    with quiet_zarr(), writing_every_chunk():
        group = zarr.open_group(str(path), mode="w-", attributes=root_attrs, zarr_format=3)
        for var in schema.VARIABLES:
            var_attrs = var.attrs()
            if var.name in ("floor_map", "nav_map"):
                var_attrs.update(static.grid_attrs(var.name))
            if var.name == "unit_done":
                var_attrs[schema.UNIT_SIZE_ATTR] = layout.rx_per_unit
            arr = _create_array(group, var, layout, var_attrs)
            if var.name in arrays:
                arr[...] = arrays[var.name]
        zarr.consolidate_metadata(str(path))


def _check_resumable(
    path: Path, layout: StoreLayout, config: dict, new_attrs: dict, static: dict
) -> zarr.Group:
    group = open_group(path, "r+")
    attrs = read_attrs(group)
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
    changed = changed_run_attrs(attrs, new_attrs)
    if changed:
        diff = ", ".join(f"{k}: {attrs.get(k)!r} -> {new_attrs.get(k)!r}" for k in changed)
        raise StoreError(
            f"{path} is an unfinished store of another run ({diff}); refusing to mix builds. "
            "Use the stored seed and map to finish it, or pass --overwrite to start again."
        )
    stored = attrs.get("layout")
    if StoreLayout.from_dict(stored) != layout:
        raise StoreError(
            f"{path} is an unfinished store with layout {stored}, the build asks for "
            f"{layout.to_dict()}; pass --overwrite to start again"
        )
    for name, arr in sorted(static.items(), key=lambda kv: kv[0] in _DERIVED):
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
    sibling directory and renamed into place (:func:`wdtgen.atomic.atomic_path`), so bad input
    never leaves a half-written store.

    * nothing at ``path``: create it;
    * an incomplete store of the same configuration, layout and static arrays: reopen (resume);
    * an incomplete store of another configuration: StoreError listing the differences;
    * a complete store: OutputError unless ``overwrite``;
    * anything else at ``path`` (a file, a foreign directory): OutputError.
    ``overwrite=True`` replaces an existing wdtgen store or an empty directory, never a foreign
    one.
    """
    config = json.loads(canonical_json(dict(config)))
    attrs = validate_attrs(attrs)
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

    writable_folder(path.parent)
    remove_stale_temporaries(path)  # left by a create killed midway
    with atomic_path(path, directory=True) as tmp:
        _write_skeleton(tmp, layout, config, attrs, static_arrays, static)
    return open_group(path, "r+")


def is_complete_build(path: StorePath, config: Mapping, attrs: Mapping) -> bool:
    """Whether ``path`` holds a complete store of this configuration, seed and map (so that a
    build has nothing to do)."""
    status = store_status(path)
    return status.is_store and status.complete and same_build(read_attrs(path), config, attrs)
