"""The ``wdtgen`` command group; each subcommand lives in its own module."""

from __future__ import annotations

import click

from .. import __version__
from .antennas import antennas_group
from .build import build_cmd, config_group
from .errors import ErrorMappingGroup
from .evaluate import evaluate_cmd
from .export import export_command
from .inspect import inspect_command
from .maps import maps_group
from .pirl import pirl_results_cmd, train_pirl_cmd
from .plot import plot_cmd
from .scene import scene_group


@click.group(
    cls=ErrorMappingGroup,
    context_settings={"help_option_names": ["-h", "--help"], "max_content_width": 100},
)
@click.version_option(__version__, prog_name="wdtgen")
def cli():
    """wdtgen: a wireless digital-twin generator for 28 GHz indoor navigation research.

    Floorplans (Habitat top-down maps, meshes, built-in procedural houses) become 3D scenes,
    a 15 cm receiver grid, ray-traced paths, antenna measurements and top-5 path estimates,
    stored as Zarr datasets for navigation and physics-informed RL.

    \b
    Start here:
      wdtgen maps list                 built-in maps and those in $WDTGEN_MAPS_DIR
      wdtgen maps show demo -o demo.png
      wdtgen scene export --map demo -o out/demo
    Exit codes: 0 ok, 2 bad input (also a damaged store), 1 internal error, 141 closed pipe.
    """


for command in (
    maps_group,
    scene_group,
    antennas_group,
    build_cmd,
    inspect_command,
    export_command,
    plot_cmd,
    evaluate_cmd,
    train_pirl_cmd,
    pirl_results_cmd,
    config_group,
):
    cli.add_command(command)
