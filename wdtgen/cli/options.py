"""Options shared by several commands."""

from __future__ import annotations

import click

from ..floorplan.catalogue import MAPS_DIR_ENV

maps_dir_option = click.option(
    "--maps-dir",
    type=click.Path(file_okay=False),
    default=None,
    envvar=MAPS_DIR_ENV,
    show_envvar=True,
    help="Folder of real floorplans (NAME.glb_topdownmap.out, NAME.npy, NAME.png, NAME.glb, "
    "NAME.obj, NAME/mesh_z_up.obj). Gibson/Habitat data is not bundled.",
)


def map_option(required: bool = True, multiple: bool = False):
    return click.option(
        "--map",
        "map_spec",
        required=required,
        multiple=multiple,
        metavar="NAME|PATH",
        help="A built-in map (synth-A..synth-U, demo), a map name found in --maps-dir, or a "
        "file path.",
    )
