"""``wdtgen export STORE --format nyu-csv|netcdf|hdf5|mat|cir -o DIR``."""

from __future__ import annotations

import click

from ..store.export import FORMATS
from .options import output_option


@click.command("export")
@click.argument("store", type=click.Path(path_type=str))
@click.option(
    "--format",
    "fmt",
    type=click.Choice(list(FORMATS)),
    default="nyu-csv",
    show_default=True,
    help="; ".join(f"{k}: {v}" for k, v in FORMATS.items()) + ".",
)
@output_option("dir", "Output directory (created if missing).")
@click.option(
    "--subcarriers",
    type=click.IntRange(1, 65536),
    default=64,
    show_default=True,
    help="cir: OFDM subcarriers of the frequency response H.",
)
@click.option(
    "--bandwidth",
    "bandwidth_mhz",
    type=click.FloatRange(min=0, min_open=True),
    default=None,
    help="cir: bandwidth spanned by the subcarriers [MHz] [default: the store's sample rate].",
)
@click.option("--overwrite", is_flag=True, help="Replace existing files.")
@click.option("--allow-incomplete", is_flag=True, help="Export an unfinished store anyway.")
def export_command(
    store: str,
    fmt: str,
    output: str,
    subcarriers: int,
    bandwidth_mhz: float | None,
    overwrite: bool,
    allow_incomplete: bool,
) -> None:
    """Export a wdtgen store to files other tools read.

    The store is checked first: a store with missing or corrupt chunks exits 2 and writes
    nothing (see `wdtgen inspect --verify`).

    \b
    Examples:
      wdtgen export out/Bowlus.zarr --format nyu-csv -o out/csv
      wdtgen export out/Bowlus.zarr --format mat -o out/matlab     (scipy.io.loadmat, MATLAB load)
      wdtgen export out/Bowlus.zarr --format netcdf -o out/nc      (xarray.open_dataset)
      wdtgen export out/Bowlus.zarr --format cir --subcarriers 256 --bandwidth 400 -o out/cir
    """
    from ..store.export import export_store

    files = export_store(
        store,
        fmt,
        output,
        overwrite=overwrite,
        allow_incomplete=allow_incomplete,
        n_subcarriers=subcarriers,
        bandwidth_hz=None if bandwidth_mhz is None else bandwidth_mhz * 1e6,
    )
    click.echo(f"wrote {len(files)} {fmt} files to {output}")
