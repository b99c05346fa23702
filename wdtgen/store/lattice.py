"""Per-receiver variables on the RX lattice: the ``rx`` dimension as a 2-D ``(y, x)`` image.

Receivers sit on a world-anchored lattice, receiver ``r`` at ``x = rx_col[r] * spacing``,
``y = -rx_row[r] * spacing`` (only lattice points on free floor are receivers).
:func:`lattice` turns any variable with an ``rx`` dimension into a grid with coordinates ``x``
and ``y`` [m] (both increasing), lattice points without a receiver holding the variable's fill
value (NaN, or -1 for integers), so::

    g = wdtgen.store.lattice(ds["est_snr_db"].isel(tx=0, est=0))
    g.sel(x=3.2, y=-4.1, method="nearest")      # the receiver nearest (3.2, -4.1)
    g.plot()                                    # an image of the map

A ``rx_index`` variable on the grid gives the receiver index of each cell (-1: none).
"""

from __future__ import annotations

import numpy as np

from ..errors import ConfigError


def lattice_spacing_m(ds) -> float:
    """RX lattice pitch [m] of a store: the configured ``rx.spacing_m`` when recorded, else
    fitted from the receiver positions and their lattice columns / rows."""
    cfg = ds.attrs.get("config")
    try:
        return float(cfg["build"]["rx"]["spacing_m"])
    except (TypeError, KeyError, ValueError):
        pass
    row, col = _row_col(ds)
    if _has(ds, "rx_x"):
        x, y = _get(ds, "rx_x"), _get(ds, "rx_y")
    else:
        x, y = _get(ds, "rx_position")[:, 0], _get(ds, "rx_position")[:, 1]
    a = np.concatenate([col, -row]).astype(np.float64)
    b = np.concatenate([x, y])
    if not np.any(a):
        raise ConfigError("cannot infer the RX lattice spacing from a single lattice point")
    return float(np.dot(a, b) / np.dot(a, a))


def _has(obj, name: str) -> bool:
    return name in obj.coords or name in getattr(obj, "data_vars", {})


def _get(obj, name: str) -> np.ndarray:
    return np.asarray(obj[name].values)


def _row_col(ds) -> tuple[np.ndarray, np.ndarray]:
    if _has(ds, "rx_row") and _has(ds, "rx_col"):
        return _get(ds, "rx_row").astype(np.int64), _get(ds, "rx_col").astype(np.int64)
    if _has(ds, "rx_grid_index"):  # schema 1 stores
        idx = _get(ds, "rx_grid_index").astype(np.int64)
        return idx[:, 0], idx[:, 1]
    raise ConfigError(
        "no RX lattice coordinates (rx_row / rx_col) here: pass the store dataset as ds="
    )


def lattice(obj, ds=None):
    """``obj`` (a Dataset or DataArray with an ``rx`` dimension) on the RX lattice.

    Returns the same type with ``rx`` replaced by dimensions ``y`` and ``x`` (coordinates in
    metres, increasing) plus a ``rx_index (y, x)`` coordinate. ``ds`` is the store dataset that
    holds the lattice coordinates when ``obj`` is a DataArray without them.
    """
    import xarray as xr

    src = ds if ds is not None else obj
    if "rx" not in obj.dims:
        raise ConfigError(f"lattice() needs a variable with an 'rx' dimension, got {obj.dims}")
    row, col = _row_col(src)
    if len(row) != obj.sizes["rx"]:
        raise ConfigError(
            f"{obj.sizes['rx']} receivers in the variable but {len(row)} in the lattice; "
            "pass the store dataset as ds= or select receivers after lattice()"
        )
    s = lattice_spacing_m(src)
    r0, r1 = int(row.min()), int(row.max())
    c0, c1 = int(col.min()), int(col.max())
    index = np.full((r1 - r0 + 1, c1 - c0 + 1), -1, np.int64)
    index[r1 - row, col - c0] = np.arange(len(row))  # y increasing = row decreasing
    y = -(r1 - np.arange(r1 - r0 + 1)) * s
    x = (c0 + np.arange(c1 - c0 + 1)) * s
    have = xr.DataArray(index >= 0, dims=("y", "x"))
    pick = xr.DataArray(np.maximum(index, 0), dims=("y", "x"))
    drop = [c for c in obj.coords if "rx" in obj[c].dims]
    picked = obj.drop_vars(drop).isel(rx=pick)
    if isinstance(picked, xr.Dataset):
        out = picked.map(lambda v: _mask(v, have), keep_attrs=True)
        out.attrs = dict(obj.attrs)
    else:
        out = _mask(picked, have)
    return out.assign_coords(
        x=("x", x, {"units": "m", "description": "world x of the lattice column"}),
        y=("y", y, {"units": "m", "description": "world y of the lattice row"}),
        rx_index=(("y", "x"), index, {"description": "receiver index, -1: no receiver"}),
    )


def _mask(da, have):
    """Cells without a receiver: NaN for floats, -1 (0 unsigned) for integers, dtype kept."""
    if "y" not in da.dims or da.dtype.kind not in "fiu":
        return da
    if da.dtype.kind == "f":
        return da.where(have)
    return da.where(have, -1 if da.dtype.kind == "i" else 0).astype(da.dtype)
