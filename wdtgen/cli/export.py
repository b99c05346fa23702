"""``wdtgen export STORE --format nyu-csv -o DIR``."""

from __future__ import annotations

import click

FORMATS = ("nyu-csv",)


@click.command("export")
@click.argument("store", type=click.Path(path_type=str))
@click.option(
    "--format",
    "fmt",
    type=click.Choice(FORMATS),
    default="nyu-csv",
    show_default=True,
    help="nyu-csv: one {map}_Tx_{n}_beam_search.csv per transmitter (public dataset layout).",
)
@click.option("-o", "--output", "out_dir", required=True, type=click.Path(path_type=str),
              help="Output directory (created if missing).")  # fmt: skip
@click.option("--overwrite", is_flag=True, help="Replace existing files.")
@click.option("--allow-incomplete", is_flag=True, help="Export an unfinished store anyway.")
def export_command(
    store: str, fmt: str, out_dir: str, overwrite: bool, allow_incomplete: bool
) -> None:
    """Export a wdtgen store to files other tools read.

    \b
    Example:
      wdtgen export out/Bowlus.zarr --format nyu-csv -o out/csv
    """
    from ..store.export import export_nyu_csv

    files = export_nyu_csv(store, out_dir, overwrite=overwrite, allow_incomplete=allow_incomplete)
    click.echo(f"wrote {len(files)} {fmt} files to {out_dir}")
