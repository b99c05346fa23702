"""Floorplan readers: round trips, the Habitat coordinate convention, malformed input."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from wdtgen.errors import EmptyGridError, MalformedFileError, MapNotFoundError
from wdtgen.floorplan import (
    Floorplan,
    load_floorplan,
    read_floorplan_file,
    read_mesh,
    read_topdown,
    write_topdown,
)
from wdtgen.floorplan.model import with_border


def small_grid() -> np.ndarray:
    free = np.zeros((30, 40), bool)
    free[3:25, 4:36] = True
    free[10:14, 15:20] = False  # a pillar
    return with_border(free)


@pytest.mark.parametrize("suffix", [".glb_topdownmap.out", ".npy", ".png"])
def test_grid_round_trip(tmp_path, suffix):
    fp = Floorplan(small_grid(), name="room")
    path = write_topdown(fp, tmp_path / f"room{suffix}")
    back = read_floorplan_file(path)
    np.testing.assert_array_equal(back.grid, fp.grid)
    assert back.name == "room" and back.resolution_m == 0.05 and back.origin_xy_m == (0.0, 0.0)
    assert len(back.sha256) == 64


def test_world_convention():
    fp = Floorplan(small_grid())
    xy = fp.cell_to_world(np.array([3, 24]), np.array([4, 35]))
    np.testing.assert_allclose(xy, [[0.2, -0.15], [1.75, -1.2]])
    r, c = fp.world_to_cell(xy)
    np.testing.assert_array_equal(r, [3, 24])
    np.testing.assert_array_equal(c, [4, 35])


def test_bowlus_transmitters_on_free_cells(bowlus, shared_data):
    assert bowlus.shape == (480, 480)
    tx = np.loadtxt(shared_data / "Bowlus_tx_pos.csv", delimiter=",", skiprows=1)[:, 1:3]
    assert bowlus.is_free(tx).all()
    # the same points shifted by 40 cm land off the documented convention at least somewhere
    assert not bowlus.is_free(tx * np.array([1.0, -1.0])).any()


def test_all_shared_maps_parse(shared_data):
    paths = sorted((shared_data / "gibson-topdown").glob("*.glb_topdownmap.out"))
    assert len(paths) >= 20
    for p in paths[:12]:
        fp = read_topdown(p)
        assert fp.free_area_m2 > 5


@pytest.mark.parametrize(
    "content, fragment",
    [
        (b"", "empty"),
        (b"0,1,2\n0,1\n", "different lengths"),
        (b"0,1,7\n0,1,1\n", "holds 7"),
        (b"0,a,1\n", "not a top-down map"),
        (b"0,0\n0,0\n", "no free cell"),
    ],
)
def test_malformed_text(tmp_path, content, fragment):
    p = tmp_path / "bad.glb_topdownmap.out"
    p.write_bytes(content)
    with pytest.raises((MalformedFileError, EmptyGridError), match=fragment):
        read_topdown(p)


def test_malformed_binary(tmp_path):
    p = tmp_path / "bad.npy"
    p.write_bytes(b"not numpy")
    with pytest.raises(MalformedFileError, match="npy"):
        read_topdown(p)
    q = tmp_path / "bad.png"
    q.write_bytes(b"\x89PNG garbage")
    with pytest.raises(MalformedFileError, match="PNG"):
        read_topdown(q)


def test_unknown_map_message(tmp_path):
    with pytest.raises(MapNotFoundError) as info:
        load_floorplan("NoSuchMap", maps_dir=tmp_path)
    msg = str(info.value)
    assert str(tmp_path) in msg and "not bundled" in msg and "wdtgen maps list" in msg


def test_name_resolution_order(tmp_path):
    fp = Floorplan(small_grid(), name="Flat")
    write_topdown(fp, tmp_path / "Flat.npy")
    assert load_floorplan("Flat", maps_dir=tmp_path).source.endswith("Flat.npy")
    write_topdown(fp, tmp_path / "Flat.glb_topdownmap.out")
    assert load_floorplan("Flat", maps_dir=tmp_path).source.endswith(".glb_topdownmap.out")
    assert load_floorplan("demo", maps_dir=tmp_path).source == "procedural:demo"


def _room_mesh() -> trimesh.Trimesh:
    import shapely

    from wdtgen.scene import SceneConfig, scene_from_region

    room = shapely.box(0, 0, 6, 4).difference(shapely.box(2.5, 1.5, 3.5, 2.5))  # pillar
    mesh = scene_from_region(room, SceneConfig(height_m=2.5)).to_trimesh()
    table = trimesh.creation.box(extents=[1.0, 0.6, 0.05])
    table.apply_translation([1.0, 1.0, 0.75])
    return trimesh.util.concatenate([mesh, table])


@pytest.mark.parametrize("suffix", [".obj", ".ply", ".glb"])
def test_mesh_round_trip(tmp_path, suffix):
    mesh = _room_mesh()
    if suffix == ".glb":  # glTF is y-up by specification
        mesh.apply_transform(trimesh.transformations.rotation_matrix(-np.pi / 2, [1, 0, 0]))
    path = tmp_path / f"room{suffix}"
    mesh.export(path)
    fp = read_mesh(path)
    assert abs(fp.metadata["floor_z"]) < 1e-6
    # 24 m^2 room minus a 1 m^2 pillar minus a 0.6 m^2 table, minus cells touched by the walls
    assert 20.5 < fp.free_area_m2 < 22.4
    assert fp.is_free(np.array([[4.5, 3.0]]))[0]
    assert not fp.is_free(np.array([[3.0, 2.0], [1.0, 1.0]])).any()  # pillar, table


def test_mesh_storey_choice(tmp_path):
    lower = _room_mesh()
    upper = _room_mesh()
    upper.apply_translation([0, 0, 3.0])
    big = trimesh.creation.box(extents=[8, 6, 0.02])
    big.apply_translation([3, 2, 2.99])  # a larger slab on the upper storey
    mesh = trimesh.util.concatenate([lower, upper, big])
    path = tmp_path / "two.obj"
    mesh.export(path)
    from wdtgen.floorplan import MeshSliceConfig

    assert abs(read_mesh(path).metadata["floor_z"] - 3.0) < 0.05
    assert abs(read_mesh(path, MeshSliceConfig(floor_z=0.0)).metadata["floor_z"]) < 1e-9
