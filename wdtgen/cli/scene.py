"""``wdtgen scene``: build and export 3D scenes."""

from __future__ import annotations

import click

from ..floorplan import WallConfig, load_floorplan
from ..scene import SceneConfig, build_scene, export_scene, material_names
from .options import map_option, maps_dir_option, output_option


def _material_option(surface: str):
    """``--<surface>-material``, its default that of :class:`~wdtgen.scene.SceneConfig`."""
    return click.option(
        f"--{surface}-material",
        default=getattr(SceneConfig, f"{surface}_material"),
        show_default=True,
        type=click.Choice(material_names()),
        help=f"ITU-R P.2040 {surface} material.",
    )


@click.group("scene")
def scene_group():
    """Build 3D scenes from floorplans and export them for other tools (Sionna RT, Blender)."""


@scene_group.command("export")
@map_option("The floorplan to turn into a scene.", required=True)
@maps_dir_option
@output_option(
    "dir", "Folder to write meshes/*.ply|obj, scene.xml (Mitsuba 3 / Sionna RT) and top_view.png."
)
@click.option(
    "--height",
    "height_m",
    type=float,
    default=SceneConfig.height_m,
    show_default=True,
    help="Wall height [m].",
)
@click.option(
    "--frequency",
    "frequency_ghz",
    type=float,
    default=SceneConfig.frequency_hz / 1e9,
    show_default=True,
    help="Carrier frequency at which materials are evaluated [GHz].",
)
@_material_option("wall")
@_material_option("floor")
@_material_option("ceiling")
@click.option(
    "--wall-tolerance",
    type=float,
    default=WallConfig.simplify_tolerance_m,
    show_default=True,
    help="Wall polyline simplification tolerance [m].",
)
def export_cmd(
    map_name,
    maps_dir,
    output,
    height_m,
    frequency_ghz,
    wall_material,
    floor_material,
    ceiling_material,
    wall_tolerance,
):
    """Turn a floorplan into a 3D scene and write it for other tools.

    Example: wdtgen scene export --map demo -o out/demo-scene
    """
    config = SceneConfig(
        height_m=height_m,
        frequency_hz=frequency_ghz * 1e9,
        wall_material=wall_material,
        floor_material=floor_material,
        ceiling_material=ceiling_material,
        walls=WallConfig(simplify_tolerance_m=wall_tolerance),
    )
    fp = load_floorplan(map_name, maps_dir)
    scene = build_scene(fp, config)
    written = export_scene(scene, output)
    click.echo(f"{scene.name}: {scene.n_walls} walls, {scene.n_faces} triangles -> {output}")
    for p in written:
        click.echo(f"  {p}")
