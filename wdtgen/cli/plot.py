"""``wdtgen plot``: pictures of a store."""

from __future__ import annotations

import click

from .io import atomic_output


@click.command("plot")
@click.argument("store", type=click.Path(exists=True, file_okay=False))
@click.option("--tx", type=int, default=0, show_default=True, help="Transmitter index.")
@click.option(
    "--what",
    type=click.Choice(["link-state", "snr", "aoa", "paths"]),
    default="link-state",
    show_default=True,
    help="link-state map, strongest-path SNR heat map, AoA arrows, or "
    "the traced paths to one RX (--rx).",
)
@click.option("--rx", type=int, default=None, help="Receiver index for --what paths.")
@click.option(
    "--maps-dir",
    default=None,
    envvar="WDTGEN_MAPS_DIR",
    help="Where the store's map lives (to re-trace --what paths).",
)
@click.option(
    "-o", "--output", type=click.Path(dir_okay=False), required=True, help="PNG to write."
)
def plot_cmd(store, tx, what, rx, maps_dir, output):
    """Draw a store on its floorplan: link states, SNR, angles of arrival, or traced paths.

    Example: wdtgen plot stores/demo.zarr --tx 0 --what aoa -o demo-aoa.png
    """
    from ..store import open_dataset
    from ..store.plot import plot_store

    ds = open_dataset(store)
    trace_one = None
    if what == "paths":
        if rx is None or not 0 <= rx < ds.sizes["rx"]:
            from ..errors import ConfigError

            raise ConfigError(f"--what paths needs --rx in 0..{ds.sizes['rx'] - 1}")

        def trace_one():
            from ..pipeline.build import retrace_link

            return retrace_link(store, tx, rx, maps_dir)

    with atomic_output(output) as tmp:
        plot_store(ds, tx, what, tmp, rx=rx, scene=trace_one)
    click.echo(f"wrote {output}")
