"""Exports of a store to other formats, and the summary ``wdtgen inspect`` prints.

``nyu-csv``: one ``{map}_Tx_{n}_beam_search.csv`` per transmitter (n from 1) in the column layout
the public mmWave navigation datasets were written with (MATLAB ``writetable`` of ``lineIndex,
rxPos, rxPosInd, los, linkState, Nlos1st, aoaAzResult, aodAzResult, snrResult, peakFracResult``:
matrix columns split into ``_1.._k``, no index column), so code that reads those files with
``pandas.read_csv`` and selects columns by name uses wdtgen data unchanged.
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np

from ..atomic import atomic_path, writable_folder
from ..errors import ConfigError, OutputError
from . import schema
from .read import open_dataset, store_size_bytes, store_status
from .write import link_state_counts

#: wdtgen link_state -> linkState of the public datasets (1 LOS, 2 NLOS1, 3 NLOS2, 0 outage).
NYU_LINK_STATE = np.array([1, 2, 3, 0], dtype=np.int64)

NYU_RESULTS = ("aoaAzResult", "aodAzResult", "snrResult", "peakFracResult")
_RESULT_VARS = ("est_aoa_az_deg", "est_aod_az_deg", "est_snr_db", "est_peak_frac")


def nyu_columns(n_est: int = 5) -> list[str]:
    """The header of a ``*_beam_search.csv`` file."""
    cols = ["lineIndex", "rxPos_1", "rxPos_2", "rxPosInd_1", "rxPosInd_2", "los", "linkState"]
    cols.append("Nlos1st")
    for name in NYU_RESULTS:
        cols += [f"{name}_{i}" for i in range(1, n_est + 1)]
    return cols


def nyu_table(ds, tx: int) -> tuple[list[str], np.ndarray, list[str]]:
    """(columns, (n_rx, n_cols) float64 values, printf formats) of transmitter ``tx``.

    Outage links and invalid estimates are written as 0, as in the original files.
    """
    n_rx = ds.sizes["rx"]
    state = ds.link_state.isel(tx=tx).values.astype(np.int64)
    nyu_state = np.where((state >= 0) & (state <= 3), NYU_LINK_STATE[np.clip(state, 0, 3)], 0)
    pos = ds.rx_position.values
    ind = ds.rx_grid_index.values.astype(np.int64) + 1
    cols = [
        np.arange(1, n_rx + 1),
        pos[:, 0],
        pos[:, 1],
        ind[:, 0],
        ind[:, 1],
        (state == 0).astype(np.int64),
        nyu_state,
        (state == 1).astype(np.int64),
    ]
    fmts = ["%d", "%.6f", "%.6f", "%d", "%d", "%d", "%d", "%d"]
    for var in _RESULT_VARS:
        vals = ds[var].isel(tx=tx).values.astype(np.float64)
        vals = np.where(np.isfinite(vals) & (nyu_state != 0)[:, None], vals, 0.0)
        cols += list(vals.T)
        fmts += ["%.7g"] * vals.shape[1]
    table = np.column_stack([np.asarray(c, np.float64) for c in cols])
    return nyu_columns(ds.sizes["est"]), table, fmts


#: Export formats: name -> what is written.
FORMATS = {
    "nyu-csv": "{map}_Tx_{n}_beam_search.csv per transmitter (public dataset layout) and "
    "{map}_tx_pos.csv",
    "netcdf": "{map}.nc: the whole dataset, netCDF-4 (wdtgen.open_dataset reads it back)",
    "hdf5": "{map}.h5: the same as netcdf with an HDF5 name (h5py, MATLAB h5read)",
    "mat": "{map}.mat: MATLAB v5, structs meta, static and tx_1..tx_T",
    "cir": "{map}_Tx_{n}_cir.npz per transmitter: impulse response (a, tau) and OFDM "
    "frequency response H of every link",
}

#: Variables each format reads (checked with verify_store before anything is written).
_FORMAT_VARS = {
    "nyu-csv": ("link_state", "rx_position", "rx_grid_index", "tx_position", *_RESULT_VARS),
    "cir": ("path_gain_db", "path_phase_deg", "path_delay_s", "rx_position", "tx_position"),
}


def _tx_pos_table(ds) -> tuple[str, str]:
    """``{map}_tx_pos.csv`` as the published ``Bowlus_tx_pos.csv``: header ``,x,y,z``, a 0-based
    index column, positions [m]."""
    pos = ds.tx_position.values
    rows = [",x,y,z"] + [f"{t},{p[0]:.6g},{p[1]:.6g},{p[2]:.6g}" for t, p in enumerate(pos)]
    return f"{ds.attrs['map_name']}_tx_pos.csv", "\n".join(rows) + "\n"


def _prepare_dir(out: Path, targets: list[Path], overwrite: bool) -> None:
    existing = [p for p in targets if p.exists()]
    if existing and not overwrite:
        raise OutputError(
            f"{existing[0]} already exists ({len(existing)} of {len(targets)} files); pass "
            "--overwrite to replace them or choose another -o directory"
        )
    writable_folder(out, "export directory")


def export_store(
    store,
    fmt: str,
    out_dir,
    overwrite: bool = False,
    allow_incomplete: bool = False,
    n_subcarriers: int = 64,
    bandwidth_hz: float | None = None,
) -> list[Path]:
    """Export a store to ``out_dir`` in format ``fmt`` (see :data:`FORMATS`); returns the files.

    The store is checked first (:func:`wdtgen.store.require_intact` on the variables the format
    reads), so a damaged store exports nothing. Every file is written to a temporary name and
    renamed; existing files are kept unless ``overwrite``. ``n_subcarriers`` / ``bandwidth_hz``
    set the OFDM grid of ``cir`` (default: 64 subcarriers over the store's sample rate).
    """
    if fmt not in FORMATS:
        raise ConfigError(f"--format must be one of {', '.join(FORMATS)}, got {fmt!r}")
    from .verify import require_intact

    ds = open_dataset(store, allow_incomplete=allow_incomplete)
    if not Path(store).is_file():
        require_intact(store, _FORMAT_VARS.get(fmt))
    name = ds.attrs["map_name"]
    out = Path(out_dir)
    n_tx = ds.sizes["tx"]
    if fmt == "nyu-csv":
        targets = [out / f"{name}_Tx_{t + 1}_beam_search.csv" for t in range(n_tx)]
        targets.append(out / _tx_pos_table(ds)[0])
    elif fmt == "cir":
        targets = [out / f"{name}_Tx_{t + 1}_cir.npz" for t in range(n_tx)]
    else:
        targets = [out / f"{name}.{ {'netcdf': 'nc', 'hdf5': 'h5', 'mat': 'mat'}[fmt] }"]
    _prepare_dir(out, targets, overwrite)
    if fmt == "nyu-csv":
        for t, target in enumerate(targets[:-1]):
            cols, table, fmts = nyu_table(ds, t)
            with atomic_path(target) as tmp:
                np.savetxt(tmp, table, fmt=fmts, delimiter=",", header=",".join(cols), comments="")
        with atomic_path(targets[-1]) as tmp:
            tmp.write_text(_tx_pos_table(ds)[1])
    elif fmt in ("netcdf", "hdf5"):
        from .formats import to_netcdf

        to_netcdf(ds.load(), targets[0])
    elif fmt == "mat":
        from .formats import to_mat

        to_mat(ds, targets[0])
    else:
        _export_cir(ds, targets, n_subcarriers, bandwidth_hz)
    return targets


def _export_cir(ds, targets: list[Path], n_subcarriers: int, bandwidth_hz) -> None:
    from ..channel.response import cfr, cir, store_sample_rate_hz

    bandwidth_hz = store_sample_rate_hz(ds) if bandwidth_hz is None else bandwidth_hz
    for t, target in enumerate(targets):
        resp = cir(ds, t)
        h, f = cfr(resp, n_subcarriers=n_subcarriers, bandwidth_hz=bandwidth_hz)
        arrays = {
            "a": resp.a[:, 0, 0, :],
            "tau_s": resp.tau_s,
            "valid": resp.valid,
            "h": h[:, 0, 0, :],
            "frequencies_hz": f,
            "rx_position": ds.rx_position.values,
            "tx_position": ds.tx_position.values[t],
        }
        with atomic_path(target) as tmp, open(tmp, "wb") as fh:
            np.savez_compressed(fh, **arrays)


def export_nyu_csv(
    store, out_dir, overwrite: bool = False, allow_incomplete: bool = False
) -> list[Path]:
    """Write ``{map}_Tx_{n}_beam_search.csv`` (n = tx + 1) for every transmitter and
    ``{map}_tx_pos.csv``; returns the files (``export_store(store, "nyu-csv", ...)``)."""
    return export_store(store, "nyu-csv", out_dir, overwrite, allow_incomplete)


# --- inspect ------------------------------------------------------------------------------------


def inspect_store(path) -> dict:
    """A JSON-able summary: completeness, size on disk, counts, attributes, variables."""
    status = store_status(path)
    with warnings.catch_warnings():  # incompleteness is reported in the summary itself
        warnings.simplefilter("ignore", RuntimeWarning)
        ds = open_dataset(path, allow_incomplete=True)
    attrs = dict(ds.attrs)
    counts = attrs.get("link_state_counts")
    if counts is None:  # incomplete: count the links written so far
        ls = ds.link_state.values
        counts = link_state_counts(ls[ls >= 0])
    size, files = store_size_bytes(path)
    from .verify import verify_store

    quick = verify_store(path, quick=True)
    variables = []
    for var in schema.VARIABLES:
        if var.name in ds:
            da = ds[var.name]
            variables.append(
                {
                    "name": var.name,
                    "dims": list(da.dims),
                    "shape": list(da.shape),
                    "dtype": str(da.dtype),
                    "units": da.attrs.get("units", ""),
                    "description": da.attrs.get("description", ""),
                }
            )
    return {
        "path": str(path),
        "complete": status.complete,
        "units_done": status.units_done,
        "units_total": status.units_total,
        "size_bytes": size,
        "files": files,
        "dims": {k: int(v) for k, v in ds.sizes.items()},
        "link_state_counts": counts,
        "attributes": attrs,
        "variables": variables,
        "quick_check": {
            "ok": quick.ok,
            "what": "chunk files present and shard indexes intact (--verify reads every chunk)",
            "damages": [d.format() for d in quick.damages],
        },
    }


def _human(n: float) -> str:
    for unit in ("B", "kB", "MB", "GB"):
        if n < 1000 or unit == "GB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1000
    return f"{n:.1f} GB"  # pragma: no cover


def format_inspect(summary: dict) -> str:
    """The human-readable text of :func:`inspect_store`."""
    a = summary["attributes"]
    state = "complete" if summary["complete"] else "INCOMPLETE"
    check = summary.get("quick_check", {"ok": True, "damages": []})
    if not check["ok"]:
        state += ", DAMAGED"
    lines = [
        f"{summary['path']}: wdtgen store (schema {a.get(schema.SCHEMA_ATTR)}), {state}, "
        f"{summary['units_done']}/{summary['units_total']} units, "
        f"{_human(summary['size_bytes'])} in {summary['files']} files",
        f"map {a.get('map_name')} ({a.get('map_source')}, sha256 {str(a.get('map_sha256'))[:12]}), "
        f"seed {a.get('seed')}, wdtgen {a.get('wdtgen_version')}, created {a.get('created_utc')}",
        "dims: " + ", ".join(f"{k}={v}" for k, v in summary["dims"].items()),
    ]
    counts = summary["link_state_counts"]
    total = max(1, sum(counts.values()))
    lines.append(
        "links by state: "
        + ", ".join(f"{k} {v} ({100 * v / total:.1f}%)" for k, v in counts.items())
    )
    timings = a.get("stage_timings_s") or {}
    if timings:
        lines.append("stage timings: " + ", ".join(f"{k} {v:.2f} s" for k, v in timings.items()))
    lines += ["", "variables:"]
    width = max(len(v["name"]) for v in summary["variables"])
    for v in summary["variables"]:
        dims = "(" + ", ".join(v["dims"]) + ")"
        lines.append(f"  {v['name']:<{width}}  {dims:<24} {v['dtype']:<8} [{v['units']}]")
    skip = {"config", "layout", "link_state_counts", "stage_timings_s"}
    lines += ["", "attributes:"]
    for k, v in a.items():
        if k not in skip:
            lines.append(f"  {k}: {v}")
    lines.append(f"  layout: {json.dumps(a.get('layout'), sort_keys=True)}")
    lines.append(f"  config: {json.dumps(a.get('config'), sort_keys=True)}")
    if not summary["complete"]:
        lines += ["", "incomplete: run the same `wdtgen build` command again to finish it"]
    if not check["ok"]:
        lines += ["", f"DAMAGED ({len(check['damages'])} findings, quick check):"]
        lines += [f"  {d}" for d in check["damages"][:20]]
        lines.append("run `wdtgen inspect --verify` for the full check")
    else:
        lines += ["", "chunks: all present (quick check; `--verify` reads and checks every chunk)"]
    return "\n".join(lines)
