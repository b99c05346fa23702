"""Scene: watertight shells, face materials and normals, materials table, export round trip."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest
import shapely
import trimesh

from wdtgen.errors import ConfigError
from wdtgen.floorplan import procedural_floorplan
from wdtgen.scene import (
    CEILING,
    FLOOR,
    WALL,
    SceneConfig,
    build_scene,
    export_scene,
    material,
    scene_from_region,
    shoebox_scene,
)


@pytest.fixture(scope="module")
def demo_scene():
    return build_scene(procedural_floorplan("demo"))


def test_shoebox_geometry():
    s = shoebox_scene((6.0, 4.0), config=SceneConfig(height_m=3.0))
    m = s.to_trimesh()
    assert m.is_watertight and m.is_winding_consistent
    assert abs(abs(m.volume) - 72.0) < 1e-9
    assert s.n_walls == 4 and s.n_faces == 4 * 2 + 2 * 2


def test_watertight_and_normals_face_the_room(demo_scene):
    s = demo_scene
    m = s.to_trimesh()
    assert m.is_watertight and m.is_winding_consistent
    n = m.face_normals
    floor, ceil, wall = s.face_kind == FLOOR, s.face_kind == CEILING, s.face_kind == WALL
    assert np.allclose(n[floor], [0, 0, 1]) and np.allclose(n[ceil], [0, 0, -1])
    # wall triangles face the free side given by the 2D wall normals
    w = s.face_wall[wall]
    np.testing.assert_allclose(n[wall][:, :2], s.wall_normal[w], atol=1e-9)
    assert np.allclose(n[wall][:, 2], 0)
    # the 2D rings are closed: each wall ends where its successor starts
    np.testing.assert_allclose(s.wall_end, s.wall_start[s.wall_next], atol=1e-12)
    # free space lies on the normal side: points just off each wall midpoint are inside the floor
    mid = 0.5 * (s.wall_start + s.wall_end) + 0.01 * s.wall_normal
    floor_poly = shapely.union_all([shapely.Polygon(t[:, :2]) for t in s.vertices[s.faces[floor]]])
    assert shapely.contains_xy(floor_poly.buffer(1e-9), mid[:, 0], mid[:, 1]).all()
    behind = 0.5 * (s.wall_start + s.wall_end) - 0.01 * s.wall_normal
    assert not shapely.contains_xy(floor_poly, behind[:, 0], behind[:, 1]).any()


def test_face_materials(demo_scene):
    s = demo_scene
    names = [m.name for m in s.materials]
    assert {names[i] for i in s.face_material[s.face_kind == WALL]} == {"layered-drywall"}
    assert {names[i] for i in s.face_material[s.face_kind == FLOOR]} == {"concrete"}
    assert {names[i] for i in s.face_material[s.face_kind == CEILING]} == {"ceiling-board"}
    wall = s.materials[s.wall_material[0]]
    assert wall.relative_permittivity == 2.94 and wall.conductivity_s_per_m == 0.1226
    # floor area equals the floorplan's free region, ceiling the same
    tri = s.vertices[s.faces]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    assert abs(area[s.face_kind == FLOOR].sum() - area[s.face_kind == CEILING].sum()) < 1e-9
    assert abs(area[s.face_kind == FLOOR].sum() - procedural_floorplan("demo").free_area_m2) < 2.0


def test_itu_formulas():
    c = material("concrete", 28e9)
    assert c.relative_permittivity == pytest.approx(5.24)
    assert c.conductivity_s_per_m == pytest.approx(0.0462 * 28**0.7822)
    # eta'' = sigma / (eps0 omega) = 17.98 sigma / f[GHz] (ITU-R P.2040 eq. 9b)
    assert -c.complex_permittivity().imag == pytest.approx(
        17.98 * c.conductivity_s_per_m / 28, rel=1e-3
    )
    with pytest.raises(ConfigError, match="valid from"):
        material("floorboard", 28e9)
    with pytest.raises(ConfigError, match="unknown material"):
        material("cheese", 28e9)


def test_scene_with_hole_has_inner_ring():
    region = shapely.box(0, 0, 5, 5).difference(shapely.box(2, 2, 3, 3))
    s = scene_from_region(region)
    assert s.n_walls == 8
    assert s.to_trimesh().is_watertight
    # the pillar's walls face away from the pillar centre
    inner = np.abs(s.wall_start - 2.5).max(axis=1) <= 0.5 + 1e-9
    mid = 0.5 * (s.wall_start + s.wall_end)
    assert (np.einsum("ij,ij->i", s.wall_normal[inner], mid[inner] - 2.5) > 0).all()


def test_export_round_trip(tmp_path, demo_scene):
    out = tmp_path / "scene"
    written = export_scene(demo_scene, out)
    assert (out / "scene.xml") in written and (out / "top_view.png").stat().st_size > 1000
    total = 0
    for m in demo_scene.materials:
        ply = trimesh.load(out / "meshes" / f"{m.name}.ply", process=False)
        obj = trimesh.load(out / "meshes" / f"{m.name}.obj", process=False, force="mesh")
        n = int((demo_scene.face_material == demo_scene.materials.index(m)).sum())
        assert len(ply.faces) == n and len(obj.faces) == n
        total += n
    assert total == demo_scene.n_faces
    root = ET.parse(out / "scene.xml").getroot()
    bsdfs = {b.get("id"): b for b in root.iter("bsdf")}
    drywall = bsdfs["mat-wdtgen-layered-drywall"]  # Sionna RT's rules: tests/test_scene_sionna.py
    assert drywall.get("type") == "radio-material"
    vals = {f.get("name"): float(f.get("value")) for f in drywall.iter("float")}
    assert vals == {"relative_permittivity": 2.94, "conductivity": 0.1226, "thickness": 0.1}
    for shape in root.iter("shape"):
        assert (out / shape.find("string").get("value")).is_file()
    assert not list(out.glob(".wdtgen-export-*"))  # no temporary folder left behind


def test_scene_config_validation():
    with pytest.raises(ConfigError, match="height"):
        SceneConfig(height_m=0.1)
    with pytest.raises(ConfigError, match="frequency"):
        SceneConfig(frequency_hz=1.0)
    with pytest.raises(ConfigError, match="unknown material"):
        SceneConfig(wall_material="cheese")
