"""``wdtgen build`` and ``wdtgen config show``."""

from __future__ import annotations

from pathlib import Path

import click

from ..errors import ConfigError, InputError
from .options import (
    Point,
    map_names,
    map_option,
    maps_dir_option,
    maps_option,
    output_option,
    set_option,
)


def _config_option(help: str):
    """``--config FILE|STORE`` -> parameter ``config_file`` (read by ``load_config_file``)."""
    return click.option(
        "--config", "config_file", type=click.Path(), metavar="FILE|STORE", help=help
    )


def resolve_config(
    config_file, sets, seed, max_reflections, diffraction, tx, tx_file, start, walls=None
):
    """BuildConfig from --config, then --set overrides, then the dedicated flags."""
    from ..configuration import parse_value
    from ..pipeline.config import BuildConfig, load_config_file
    from ..pipeline.targets import read_tx_csv

    extra = {}
    config = BuildConfig()
    if config_file:
        config, extra = load_config_file(config_file)
    overrides = {}
    for item in sets:
        if "=" not in item:
            raise ConfigError(
                f"--set expects KEY=VALUE (e.g. trace.max_reflections=4), got {item!r}"
            )
        key, value = item.split("=", 1)
        overrides[key.strip()] = parse_value(value.strip())
    if seed is not None:
        overrides["seed"] = seed
    if max_reflections is not None:
        overrides["trace.max_reflections"] = max_reflections
    if diffraction is not None:
        overrides["trace.diffraction"] = diffraction
    if walls is not None:
        from ..floorplan.walls import WALL_PRESETS

        for key, value in WALL_PRESETS[walls].to_dict().items():
            overrides[f"scene.walls.{key}"] = value
    positions = list(tx)
    if tx_file:
        positions += [tuple(p) for p in read_tx_csv(tx_file)]
    if positions:
        overrides["targets.mode"] = "explicit"
        overrides["targets.positions"] = [list(p) for p in positions]
    if start:
        overrides["targets.start_xy_m"] = list(start)
    if overrides:
        config = config.replace(overrides)
    return config, extra


@click.command("build")
@map_option("Map to build (repeatable).", multiple=True)
@maps_option(help="Several maps at once.")
@maps_dir_option
@output_option(
    "dir", "Folder for the stores (<map>.zarr each).", default="stores", aliases=("--out",)
)
@click.option(
    "--tx",
    type=Point(3),
    multiple=True,
    help="Transmitter position [m] (repeatable); replaces the auto targets.",
)
@click.option(
    "--tx-file",
    type=click.Path(dir_okay=False),
    default=None,
    help="CSV of transmitter positions with columns x, y, z [m] (optional index column).",
)
@click.option(
    "--targets",
    type=click.Choice(["auto"]),
    default="auto",
    show_default=True,
    help="Without --tx: 10 targets chosen from the start point (3 LOS, 3 first-order "
    "NLOS, 4 higher-order NLOS).",
)
@click.option(
    "--start", type=Point(2), help="Agent start [m] of auto targets [default: most open RX point]."
)
@_config_option("A TOML file (see `wdtgen config show`) or an existing store to rebuild.")
@set_option("Override one setting, e.g. --set trace.max_reflections=4 (repeatable).")
@click.option("--seed", type=click.IntRange(min=0), default=None, help="Run seed [default 0].")
@click.option(
    "--max-reflections",
    type=click.IntRange(0, 6),
    default=None,
    help="Specular reflections per path [default 3].",
)
@click.option(
    "--diffraction/--no-diffraction",
    default=None,
    help="First-order UTD edge diffraction [default on].",
)
@click.option(
    "--walls",
    type=click.Choice(["simplified", "raster"]),
    default=None,
    help="Wall geometry preset: 'simplified' (default; Douglas-Peucker 5 cm, follows the "
    "building) or 'raster' (the pixel-exact 5 cm outline of the map, as commercial reference "
    "datasets trace it; a compatibility mode, see docs/physics.md).",
)
@click.option(
    "--workers",
    type=click.IntRange(min=1),
    default=None,
    help="Local worker processes [default: all cores].",
)
@click.option(
    "--scheduler",
    default=None,
    metavar="ADDRESS",
    help="dask.distributed scheduler (e.g. tcp://host:8786) to run the units on.",
)
@click.option("--overwrite", is_flag=True, help="Replace an existing complete store.")
@click.option("--progress/--no-progress", default=True, show_default=True, help="Progress bars.")
def build_cmd(
    map_name,
    maps_spec,
    maps_dir,
    output,
    tx,
    tx_file,
    targets,
    start,
    config_file,
    sets,
    seed,
    max_reflections,
    diffraction,
    walls,
    workers,
    scheduler,
    overwrite,
    progress,
):
    """Build one Zarr store per map: scene, RX grid, ray tracing, antenna measurements and the
    top-5 path estimates of every (TX, RX) link.

    A killed build resumes when the same command runs again; stores are bitwise identical for
    any --workers and with --scheduler.

    \b
    Examples:
      wdtgen build --map demo
      wdtgen build --map Bowlus --tx-file Bowlus_tx_pos.csv --maps-dir data/gibson-topdown
      wdtgen build --maps synth-A..synth-U -o stores/
      wdtgen build --config stores/demo.zarr --overwrite     (rebuild a store exactly)
    """
    from ..floorplan import load_floorplan
    from ..pipeline.build import build_store

    config, extra = resolve_config(
        config_file, sets, seed, max_reflections, diffraction, tx, tx_file, start, walls
    )
    names = list(map_name) + map_names(maps_spec, maps_dir)
    if not names:
        names = list(extra.get("map", [])) + [
            m for spec in extra.get("maps", []) for m in map_names(spec, maps_dir)
        ]
    if not names:
        raise InputError(
            "no map given: use --map NAME (e.g. --map demo) or --maps synth-A..synth-U"
        )
    from ..pipeline.build import default_workers

    workers = workers or default_workers()
    out = Path(output)
    floorplans = [load_floorplan(name, maps_dir) for name in names]  # every map checked first
    for floorplan in floorplans:
        summary = build_store(
            floorplan,
            out / f"{floorplan.name}.zarr",
            config,
            maps_dir=maps_dir,
            workers=workers,
            scheduler=scheduler,
            overwrite=overwrite,
            progress=progress,
        )
        click.echo(summary.format())
        for note in summary.extra.get("target_notes", []):
            click.echo(f"warning: {floorplan.name} auto targets: {note}", err=True)


@click.group("config")
def config_group():
    """Show build configurations."""


@config_group.command("show")
@_config_option("Show this TOML file or store's configuration instead of the defaults.")
def show_cmd(config_file):
    """Print every build setting with its unit and default, as TOML usable with --config."""
    from ..pipeline.config import BuildConfig, load_config_file, to_toml

    config = load_config_file(config_file)[0] if config_file else BuildConfig()
    click.echo(to_toml(config), nl=False)
