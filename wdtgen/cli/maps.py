"""``wdtgen maps``: list and look at floorplans."""

from __future__ import annotations

import click

from ..floorplan import extract_walls, list_maps, load_floorplan, read_floorplan_file, rx_grid
from ..floorplan.grids import RxGridConfig
from .options import maps_dir_option, output_option


@click.group("maps")
def maps_group():
    """List and look at floorplans (built-in procedural houses and real maps on disk)."""


@maps_group.command("list")
@maps_dir_option
@click.option(
    "--area/--no-area",
    default=True,
    show_default=True,
    help="Load every map to report its free floor area [m^2] and RX-grid size.",
)
def list_cmd(maps_dir, area):
    """List the built-in maps and the maps found in --maps-dir / $WDTGEN_MAPS_DIR."""
    from pathlib import Path

    entries = list_maps(maps_dir)
    click.echo(f"{'name':<16} {'kind':<9} {'free m^2':>9} {'RX pts':>7}  source")
    for e in entries:
        if area:
            fp = (
                load_floorplan(e.name)
                if e.kind == "built-in"
                else read_floorplan_file(Path(e.path))
            )
            a, n = f"{fp.free_area_m2:9.1f}", f"{len(rx_grid(fp)):7d}"
        else:
            a, n = f"{'-':>9}", f"{'-':>7}"
        click.echo(f"{e.name:<16} {e.kind:<9} {a} {n}  {e.path}")
    if maps_dir is None and not any(e.kind != "built-in" for e in entries):
        click.echo("(no maps directory set: use --maps-dir or $WDTGEN_MAPS_DIR for Gibson maps)")


@maps_group.command("show")
@click.argument("name", metavar="NAME|PATH")
@maps_dir_option
@output_option("file", "PNG to write [default: NAME.png in the current folder].", required=False)
@click.option(
    "--rx-spacing",
    type=float,
    default=0.15,
    show_default=True,
    help="RX lattice pitch drawn on the map [m].",
)
def show_cmd(name, maps_dir, output, rx_spacing):
    """Draw a floorplan with its extracted walls and RX grid into a PNG."""
    from ..floorplan.plot import save_floorplan_png

    fp = load_floorplan(name, maps_dir)
    walls = extract_walls(fp)
    rx = rx_grid(fp, RxGridConfig(spacing_m=rx_spacing))
    output = output or f"{fp.name}.png"
    save_floorplan_png(
        fp,
        output,
        walls,
        rx,
        title=f"{fp.name}: {fp.free_area_m2:.1f} m² free, {len(walls.start)} walls, "
        f"{len(rx)} RX points ({rx_spacing:g} m)",
    )
    click.echo(
        f"wrote {output}  ({fp.free_area_m2:.1f} m^2 free, {len(walls.start)} walls, "
        f"{len(rx)} RX points)"
    )
