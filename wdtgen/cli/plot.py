"""``wdtgen plot``: pictures of a store."""

from __future__ import annotations

import click

from ..store.plot import VIEWS
from .options import maps_dir_option, output_option


@click.command("plot")
@click.argument("store", type=click.Path(exists=True, file_okay=False))
@click.option("--tx", type=int, default=0, show_default=True, help="Transmitter index.")
@click.option(
    "--what",
    type=click.Choice(list(VIEWS)),
    default="link-state",
    show_default=True,
    help="; ".join(f"{k}: {v}" for k, v in VIEWS.items()) + ".",
)
@click.option("--rx", type=int, default=None, help="Receiver index for --what paths.")
@maps_dir_option
@output_option("file", "PNG to write.")
def plot_cmd(store, tx, what, rx, maps_dir, output):
    """Draw a store on its floorplan: link states, SNR, angles of arrival, radio maps (path
    gain, RSS, delay spread, angular spread) or the stored paths of one link.

    --what paths of a store without path vertices re-traces the link: the store's map must
    then be a built-in one or be found in --maps-dir.

    The variables a view reads are checked first: a damaged store exits 2 (see `wdtgen
    inspect --verify`) instead of drawing wrong numbers.

    \b
    Examples:
      wdtgen plot stores/demo.zarr --tx 0 --what aoa -o demo-aoa.png
      wdtgen plot stores/demo.zarr --tx 0 --what rss -o demo-rss.png
      wdtgen plot stores/demo.zarr --tx 0 --what paths --rx 120 -o demo-paths.png
    """
    from ..errors import ConfigError
    from ..store import open_dataset, require_intact
    from ..store.plot import plot_store, view_variables

    ds = open_dataset(store)
    if not 0 <= tx < ds.sizes["tx"]:
        raise ConfigError(f"--tx must be in 0..{ds.sizes['tx'] - 1} for this store, got {tx}")
    require_intact(store, view_variables(what), tx=tx)
    trace_one = None
    if what == "paths":
        if rx is None or not 0 <= rx < ds.sizes["rx"]:
            raise ConfigError(f"--what paths needs --rx in 0..{ds.sizes['rx'] - 1}")

        def trace_one():
            from ..pipeline.build import retrace_link

            return retrace_link(store, tx, rx, maps_dir)

    plot_store(ds, tx, what, output, rx=rx, scene=trace_one)
    click.echo(f"wrote {output}")
