"""A store in other formats: netCDF-4 / HDF5 (whole dataset) and MATLAB (one struct per TX).

netCDF and HDF5 attributes are flat (strings, numbers, arrays), a Zarr store's are JSON. On the
way out :func:`flat_attrs` keeps strings and numbers as they are and JSON-encodes every other
value (dicts, lists, booleans), listing the encoded names in the attribute
``wdtgen_json_attrs``; :func:`nested_attrs` undoes it, and :func:`wdtgen.store.open_dataset`
applies it when it opens a ``.nc`` / ``.h5`` file, so

    open_dataset(store) -> to_netcdf(ds, "x.nc") -> open_dataset("x.nc")

gives back an identical dataset (values, dtypes, coordinates and attributes). The netCDF file is
written with h5netcdf (netCDF-4 is HDF5 underneath, so ``--format hdf5`` writes the same
layout with an ``.h5`` name for h5py / MATLAB ``h5read`` users).

MATLAB (``.mat``, v5, via :func:`scipy.io.savemat`): ``meta`` (map name, schema version, the
dataset card and every root attribute as JSON), ``static`` (the static variables) and
``tx_1`` ... ``tx_T`` (the per-link variables of each transmitter, ``rx`` first), each a struct
whose field names are the variable names of docs/dataset.md. Values and dtypes are as stored
(indices 0-based, NaN / -1 padding).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ..atomic import atomic_path
from ..errors import ConfigError
from . import schema

#: Attribute listing the JSON-encoded attribute names (space-separated).
JSON_ATTRS_KEY = "wdtgen_json_attrs"

#: File suffixes :func:`wdtgen.store.open_dataset` opens as netCDF-4 / HDF5.
NETCDF_SUFFIXES = (".nc", ".nc4", ".h5", ".hdf5")


def _plain(v) -> bool:
    if isinstance(v, bool | np.bool_):
        return False
    return isinstance(v, str | int | float | np.number)


def flat_attrs(attrs: Mapping) -> dict:
    """Attributes a netCDF / HDF5 file can hold: non-(str, number) values as JSON strings."""
    out, encoded = {}, []
    for k, v in attrs.items():
        if k == JSON_ATTRS_KEY:
            continue
        if _plain(v):
            out[k] = v
        else:
            out[k] = json.dumps(_jsonable(v), sort_keys=False, allow_nan=False)
            encoded.append(k)
    if encoded:
        out[JSON_ATTRS_KEY] = " ".join(encoded)
    return out


def _jsonable(v):
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, Mapping):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_jsonable(x) for x in v]
    return v


def nested_attrs(attrs: Mapping) -> dict:
    """The inverse of :func:`flat_attrs` (numpy scalars back to Python numbers)."""
    names = str(attrs.get(JSON_ATTRS_KEY, "")).split()
    out = {}
    for k, v in attrs.items():
        if k == JSON_ATTRS_KEY:
            continue
        if k in names:
            out[k] = json.loads(v)
        elif isinstance(v, np.generic):
            out[k] = v.item()
        else:
            out[k] = v
    return out


def _for_file(ds):
    """A copy of ``ds`` with flat attributes and no Zarr encodings."""
    out = ds.copy(deep=False)
    out.attrs = flat_attrs(ds.attrs)
    for name in out.variables:
        var = out[name].variable
        var.attrs = flat_attrs(var.attrs)
        var.encoding = {}
    return out


def decode_file_dataset(ds):
    """Undo :func:`flat_attrs` on a dataset read from a netCDF / HDF5 file."""
    ds.attrs = nested_attrs(ds.attrs)
    for name in ds.variables:
        var = ds[name].variable
        var.attrs = nested_attrs(var.attrs)
        for key in ("_FillValue", "coordinates"):
            var.encoding.pop(key, None)
    return ds


def to_netcdf(ds, path, engine: str = "h5netcdf", compression_level: int = 1) -> Path:
    """Write ``ds`` (a store opened with :func:`wdtgen.store.open_dataset`) to a netCDF-4 / HDF5
    file that :func:`wdtgen.store.open_dataset` reads back identically. gzip level
    ``compression_level`` (0: none) on every variable. Written atomically."""
    try:
        import h5netcdf  # noqa: F401
    except ImportError as exc:
        raise ConfigError(
            "netCDF / HDF5 export needs h5netcdf: pip install 'wdtgen[interop]'"
        ) from exc
    out = _for_file(ds)
    encoding = {}
    for name, var in out.variables.items():
        enc: dict = {}
        if compression_level and var.ndim:
            enc = {"compression": "gzip", "compression_opts": int(compression_level)}
        if var.dtype.kind == "f":
            enc["_FillValue"] = np.nan
        else:
            enc["_FillValue"] = None
        encoding[name] = enc
    path = Path(path)
    with atomic_path(path) as tmp:
        out.to_netcdf(tmp, engine=engine, encoding=encoding)
    return path


def to_mat(ds, path) -> Path:
    """Write ``ds`` as a MATLAB v5 file (module docstring): ``meta``, ``static``, ``tx_1..T``;
    atomically."""
    from scipy.io import savemat

    meta = {
        "map_name": str(ds.attrs.get("map_name", "")),
        "schema_version": int(ds.attrs.get(schema.SCHEMA_ATTR, 0)),
        "dataset_card": str(ds.attrs.get("dataset_card", "")),
        "attributes_json": json.dumps(_jsonable(dict(ds.attrs)), allow_nan=False),
    }
    static = {}
    unit_vars = []
    for var in schema.VARIABLES:
        if var.name not in ds.variables:
            continue
        if var.group == "unit":
            unit_vars.append(var.name)
        elif var.group == "static":
            static[var.name] = np.asarray(ds[var.name].values)
    mdict = {"meta": meta, "static": static}
    n_tx = ds.sizes["tx"]
    loaded = {name: np.asarray(ds[name].values) for name in unit_vars}
    for t in range(n_tx):
        entry = {"tx_position": np.asarray(ds["tx_position"].values[t])}
        for name in unit_vars:
            entry[name] = np.ascontiguousarray(loaded[name][t])
        mdict[f"tx_{t + 1}"] = entry
    path = Path(path)
    with atomic_path(path) as tmp:
        savemat(tmp, mdict, do_compression=True, oned_as="column", long_field_names=True)
    return path
