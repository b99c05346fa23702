"""``wdtgen scene``: build and export 3D scenes."""

from __future__ import annotations

import click

from ..floorplan import WallConfig, load_floorplan
from ..scene import SceneConfig, build_scene, export_scene, material_names
from .options import maps_dir_option


@click.group("scene")
def scene_group():
    """Build 3D scenes from floorplans and export them for other tools (Sionna RT, Blender)."""


@scene_group.command("export")
@click.option(
    "--map",
    "map_spec",
    required=True,
    metavar="NAME|PATH",
    help="A built-in map (synth-A..synth-U, demo), a map in --maps-dir, or a file path.",
)
@maps_dir_option
@click.option(
    "-o",
    "--output",
    "out_dir",
    required=True,
    type=click.Path(file_okay=False),
    help="Folder to write meshes/*.ply|obj, scene.xml (Mitsuba 3 / Sionna RT) and top_view.png.",
)
@click.option(
    "--height", "height_m", type=float, default=3.0, show_default=True, help="Wall height [m]."
)
@click.option(
    "--frequency",
    "frequency_ghz",
    type=float,
    default=28.0,
    show_default=True,
    help="Carrier frequency at which materials are evaluated [GHz].",
)
@click.option(
    "--wall-material",
    default="layered-drywall",
    show_default=True,
    type=click.Choice(material_names()),
    help="ITU-R P.2040 wall material.",
)
@click.option(
    "--floor-material",
    default="concrete",
    show_default=True,
    type=click.Choice(material_names()),
    help="ITU-R P.2040 floor material.",
)
@click.option(
    "--ceiling-material",
    default="ceiling-board",
    show_default=True,
    type=click.Choice(material_names()),
    help="ITU-R P.2040 ceiling material.",
)
@click.option(
    "--wall-tolerance",
    type=float,
    default=0.05,
    show_default=True,
    help="Wall polyline simplification tolerance [m].",
)
def export_cmd(
    map_spec,
    maps_dir,
    out_dir,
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
    fp = load_floorplan(map_spec, maps_dir)
    scene = build_scene(fp, config)
    written = export_scene(scene, out_dir)
    click.echo(f"{scene.name}: {scene.n_walls} walls, {scene.n_faces} triangles -> {out_dir}")
    for p in written:
        click.echo(f"  {p}")
