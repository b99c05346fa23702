"""Navigation environment: Gymnasium API, reproducibility, collisions, sensors, pose estimation,
the store-to-navigation contract."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("gymnasium")
pytest.importorskip("skfmm")

from wdtgen.errors import ConfigError, StoreError  # noqa: E402
from wdtgen.nav import ENV_ID, FORWARD, NavConfig, NavSim, WirelessScene  # noqa: E402
from wdtgen.nav.hierarchy import run_policy_episodes  # noqa: E402
from wdtgen.nav.policies import VslamPolicy  # noqa: E402
from wdtgen.testing.navfield import (
    geometric_scene,  # noqa: E402
    room_scene,  # noqa: E402
)


@pytest.fixture(scope="module")
def scene() -> WirelessScene:
    return geometric_scene("synth-A", n_tx=4)


def test_check_env_registration_and_render(scene):
    import gymnasium as gym
    from gymnasium.utils.env_checker import check_env

    assert gym.spec(ENV_ID).max_episode_steps == NavConfig().max_actions
    env = gym.make(ENV_ID, scenes=scene, render_mode="rgb_array")
    check_env(env.unwrapped)
    obs, info = env.reset(seed=3)
    assert env.observation_space.contains(obs)
    assert "pose" in obs and "true_pose" not in obs and "link_state" not in info
    assert "detection" not in obs  # no privileged "target in view" without the detector
    img = env.render()
    assert img.shape == (*scene.shape, 3) and img.dtype == np.uint8


def _rollout(scene, seed, n=120):
    from wdtgen.nav.env import WirelessNavEnv

    env = WirelessNavEnv(scene)
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    out = [obs]
    for a in rng.choice(3, n, p=[0.6, 0.2, 0.2]):
        obs, r, term, trunc, info = env.step(int(a))
        out.append(obs)
        if term or trunc:
            break
    return out, env.sim.true_pose.copy()


def test_seeded_rollouts_reproducible(scene):
    a, pa = _rollout(scene, 5)
    b, pb = _rollout(scene, 5)
    c, pc = _rollout(scene, 6)
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        for k in x:
            np.testing.assert_array_equal(x[k], y[k])
    np.testing.assert_array_equal(pa, pb)
    assert not np.array_equal(pa, pc)


def test_episodes_reproducible_and_batch_independent(scene):
    cfg = NavConfig(max_actions=150, target_detector=True)
    one = run_policy_episodes(scene, [VslamPolicy(2)], [1], [2], cfg)[0]
    batch = run_policy_episodes(scene, [VslamPolicy(s) for s in (1, 2)], [1, 1], [1, 2], cfg)
    assert one.n_actions == batch[1].n_actions
    np.testing.assert_array_equal(one.trajectory, batch[1].trajectory)


def _segments_free(scene, a, b, step=0.005):
    """Every point (sampled every 5 mm) of the segments a -> b lies on free floor."""
    n = int(np.ceil(np.hypot(*(b - a).T).max() / step)) + 2
    t = np.linspace(0, 1, n)
    pts = a[:, None, :] + (b - a)[:, None, :] * t[None, :, None]
    return scene.is_free(pts).all(axis=1)


@pytest.mark.parametrize("margin", [0.0, 0.1])
def test_collisions_never_cross_a_wall(scene, margin):
    """The 0.10 m disc never overlaps a wall, on the true floor (margin 0) and on a navigable map
    already eroded by 0.1 m for the agent (as Habitat's): there only the centre is checked."""
    import dataclasses

    from scipy.ndimage import binary_erosion

    world = scene
    if margin:
        from wdtgen.nav.inflation import disk_offsets

        k = margin / scene.resolution_m
        dr, dc = disk_offsets(k)
        st = np.zeros((2 * int(k) + 1,) * 2, bool)
        st[dr + int(k), dc + int(k)] = True
        scene = dataclasses.replace(
            scene, free=binary_erosion(scene.free, st), navigable_margin_m=margin, category=None
        )
    cfg = NavConfig(forward_sigma_m=0.05)
    B = 32
    sim = NavSim(scene, cfg, batch=B)
    sim.reset(np.zeros(B, int), np.arange(B))
    rng = np.random.default_rng(0)
    collisions = 0
    for _ in range(300):
        before = sim.true_pose[:, :2].copy()
        sim.step(rng.choice(3, B, p=[0.8, 0.1, 0.1]))
        after = sim.true_pose[:, :2]
        assert _segments_free(world, before, after).all()
        r, c = world.world_to_cell(after)
        # the disc (radius minus a cell for the staircase of the grid) stays on the true floor
        assert (world.clearance_m[r, c] >= cfg.robot_radius_m - world.resolution_m).all()
        collisions += int(sim.collided.sum())
    assert collisions > 50  # the walk really pushed against walls


def test_pushing_into_a_wall_stops_at_it(scene):
    cfg = NavConfig().noise_free()
    sim = NavSim(scene, cfg, batch=1)
    sim.reset([0], [0])
    for _ in range(200):
        sim.step([FORWARD])
    assert sim.collided[0]
    x0 = sim.true_pose[0, :2].copy()
    sim.step([FORWARD])
    np.testing.assert_allclose(sim.true_pose[0, :2], x0)
    assert sim.path_length_m[0] < 200 * cfg.forward_m


def _pose_errors(scan_matching: bool, noise: bool = True):
    errs = []
    for name in ("synth-A", "synth-B", "synth-C"):
        sc = geometric_scene(name, n_tx=2)
        cfg = NavConfig(scan_matching=scan_matching)
        cfg = cfg if noise else cfg.noise_free()
        for seed in range(4):
            sim = NavSim(sc, cfg, batch=1)
            sim.reset([0], [seed])
            for a in np.random.default_rng(seed).choice(3, 250, p=[0.7, 0.15, 0.15]):
                sim.step([a])
            errs.append(sim.pose_error()[0])
    return np.array(errs)


def test_scan_matching_bounds_the_drift():
    """Matching each scan against the map at least halves the end-of-walk position error of
    pure odometry (250 actions, 12 walks), and keeps a noise-free estimate within two map cells."""
    raw = _pose_errors(False)
    matched = _pose_errors(True)
    assert 0 < np.median(matched) < 0.6 * np.median(raw)
    assert np.median(_pose_errors(True, noise=False)) < 0.1  # the 5 cm map quantises it


def test_mapping_marks_walls_where_they_are_without_gaps(scene):
    sim = NavSim(scene, NavConfig().noise_free(), batch=1)
    sim.reset([0], [0])
    for _ in range(36):
        sim.step([1])  # a full turn on the spot
    obst = sim.logodds[0] > 0
    assert obst.any() and sim.explored[0].sum() > 50
    g = sim.lattice
    rr, cc = np.nonzero(obst)
    xy = g.centre(rr, cc)
    # every mapped obstacle cell has non-free floorplan within one map cell
    r, c = scene.world_to_cell(xy)
    near = scene.clearance_m[np.clip(r, 0, scene.shape[0] - 1), np.clip(c, 0, scene.shape[1] - 1)]
    assert (near <= g.resolution_m * 1.5).mean() > 0.95
    fr, fc = np.nonzero(sim.explored[0] & (sim.logodds[0] < 0))
    assert scene.is_free(g.centre(fr, fc)).mean() > 0.95
    # one scan maps the wall surface in view as a continuous line (no gaps between its rays,
    # 2.5 deg apart: 17 cm at 4 m): free cells next to a wall inside the field of view and in
    # sight have a mapped obstacle within 1.5 cells
    from scipy.ndimage import distance_transform_edt

    from wdtgen.nav.grid import line_of_sight

    for cfg, want in (
        (NavConfig().noise_free(), True),
        (NavConfig(surface_gap_m=0.0).noise_free(), False),
    ):
        one = NavSim(scene, cfg, batch=1)
        one.reset([0], [0], start_poses=np.array([[*scene.start_pose[:2], 0.0]]))
        x0 = one.true_pose[0, :2]
        wr, wc = np.nonzero((scene.clearance_m <= scene.resolution_m + 1e-9) & scene.free)
        wxy = scene.cell_to_world(wr, wc)
        rel = wxy - x0
        view = (np.hypot(*rel.T) < 3.8) & (
            np.abs(np.arctan2(rel[:, 1], rel[:, 0])) < np.radians(40)
        )
        view &= line_of_sight(scene.free, scene.resolution_m, scene.origin_xy_m, x0, wxy)
        assert view.sum() > 20
        d = distance_transform_edt(~(one.logodds[0] > 0)) * g.resolution_m
        mr, mc = g.clipped_cell(wxy[view])
        covered = (d[mr, mc] <= 1.5 * g.resolution_m).mean()
        assert (covered > 0.95) == want, covered


def test_wireless_observation_is_nearest_rx(scene):
    sim = NavSim(scene, NavConfig(), batch=1)
    sim.reset([2], [0])
    w = sim.wireless()[0]
    rx = np.argmin(np.hypot(*(scene.rx_position[:, :2] - scene.start_pose[:2]).T))
    np.testing.assert_array_equal(w[:, 0], scene.est_snr_db[2, rx])
    np.testing.assert_array_equal(w[:, 1], scene.est_aoa_az_deg[2, rx])


def test_target_detector_sees_only_what_a_camera_would():
    """90 deg field of view, a range limit and occlusion by walls; off unless configured."""
    sc = room_scene(
        targets_xy=((4.0, 3.0), (1.0, 5.5), (5.5, 3.0)),
        start_xy=(1.0, 3.0),
        wall=((3.0, 2.0), (3.0, 4.0)),
    )
    off = NavSim(sc, NavConfig(), batch=3)
    off.reset([0, 1, 2], [0, 0, 0])
    assert not off.detected.any()
    sim = NavSim(sc, NavConfig(target_detector=True, detector_range_m=5.0), batch=3)
    sim.reset(
        [0, 1, 2],
        [0, 0, 0],
        start_poses=np.array([[1.0, 3.0, 0.0], [1.0, 3.0, 0.0], [1.0, 5.0, 0.0]]),
    )
    # 0: straight ahead but behind the interior wall; 1: 90 deg to the left (outside the FoV);
    # 2: ahead, in view above the wall's end, 4.9 m away
    assert sim.detected.tolist() == [False, False, True]
    np.testing.assert_allclose(sim.detection[2, 0], np.hypot(4.5, 2.0), atol=1e-9)


def _dataset(scene, **attrs):
    xr = pytest.importorskip("xarray")
    ds = xr.Dataset(
        {
            "tx_position": (("tx", "xyz"), scene.tx_position),
            "rx_position": (("rx", "xyz"), scene.rx_position),
            "rx_grid_index": (("rx", "grid_axis"), scene.rx_grid_index),
            "link_state": (("tx", "rx"), scene.link_state),
            "est_snr_db": (("tx", "rx", "est"), scene.est_snr_db),
            "est_aoa_az_deg": (("tx", "rx", "est"), scene.est_aoa_az_deg),
            "est_aod_az_deg": (("tx", "rx", "est"), scene.est_aod_az_deg),
            "floor_map": (("floor_row", "floor_col"), scene.free.astype(np.uint8)),
        },
        attrs={"map_name": "copy", **attrs},
    )
    ds["floor_map"].attrs.update(
        resolution_m=scene.resolution_m, origin_xy_m=list(scene.origin_xy_m)
    )
    return ds


def test_store_contract_start_and_categories_come_from_the_targets_attribute(scene):
    start = scene.rx_position[7, :2]
    cats = [3, 0, 1, -1]  # outage, LOS, NLOS1, explicit (from the field at the start)
    ds = _dataset(scene, targets={"start_xy_m": list(start), "category": cats})
    s2 = WirelessScene.from_dataset(ds)
    assert s2.name == "copy"
    np.testing.assert_array_equal(s2.start_pose, [*start, 0.0])
    at_start = scene.link_state[3, scene.nearest_rx(start)]
    assert s2.category.tolist() == [2, 0, 1, min(int(at_start), 2)]  # outage counts as NLOS2
    with pytest.raises(StoreError, match="est_snr_db"):
        WirelessScene.from_dataset(ds.drop_vars("est_snr_db"))


def test_store_contract_rejects_missing_targets_and_a_start_off_the_floor(scene):
    with pytest.raises(StoreError, match="targets"):
        WirelessScene.from_dataset(_dataset(scene))
    off = np.argwhere(~scene.free)[0]
    xy = scene.cell_to_world(*off)
    ds = _dataset(scene, targets={"start_xy_m": list(xy), "category": [0] * scene.n_tx})
    with pytest.raises(StoreError, match="not on free floor"):
        WirelessScene.from_dataset(ds)


def test_habitat_maps_are_not_eroded_twice():
    from wdtgen.nav.scene import navigable_margin_of

    assert navigable_margin_of("/data/Bowlus.glb_topdownmap.out") == pytest.approx(0.1)
    assert navigable_margin_of("procedural:synth-A") == 0.0
    sc = room_scene()
    narrow = NavSim(sc, NavConfig(navigable_margin_m=0.0), batch=1)
    habitat = NavSim(sc, NavConfig(navigable_margin_m=0.1), batch=1)
    # next to the room's wall: allowed on an eroded Habitat map, not for the 0.10 m disc
    xy = np.array([0.1, 3.0])
    assert habitat.allowed_at(xy) and not narrow.allowed_at(xy)


def test_config_validation():
    with pytest.raises(ConfigError, match="robot_radius_m"):
        NavConfig(robot_radius_m=-1)
    with pytest.raises(ConfigError, match="map_resolution_m"):
        NavConfig(map_resolution_m=0.25)


def test_scene_from_a_real_store(tmp_path, scene):
    """A wdtgen Zarr store holding the test field opens as the same WirelessScene."""
    pytest.importorskip("zarr")
    from wdtgen.floorplan import load_floorplan, nav_grid, rx_grid
    from wdtgen.store import (
        StaticData,
        StoreLayout,
        create_store,
        map_attrs,
        mark_complete,
        open_dataset,
        write_unit,
    )
    from wdtgen.store.schema import UNIT_VARIABLES, VARIABLES_BY_NAME

    fp = load_floorplan("synth-A")
    rx, ng = rx_grid(fp), nav_grid(fp)
    T, R = scene.n_tx, len(rx)
    layout = StoreLayout(
        n_tx=T,
        n_rx=R,
        floor_shape=fp.shape,
        nav_shape=ng.free.shape,
        n_path=2,
        n_hop=2,
        rx_per_unit=R,
    )
    static = StaticData.from_stages(fp, rx, ng, scene.tx_position)
    path = tmp_path / "synth-A.zarr"
    attrs = {
        **map_attrs(fp, 0),
        "targets": {"start_xy_m": list(scene.start_pose[:2]), "category": scene.category.tolist()},
    }
    group = create_store(path, layout, {"test": "nav"}, attrs, static)
    for t in range(T):
        arrays = {}
        for name in UNIT_VARIABLES:
            var = VARIABLES_BY_NAME[name]
            shape = (R, *layout.shape(var)[2:])
            arrays[name] = np.full(shape, var.fill, var.np_dtype)
        arrays["link_state"] = scene.link_state[t]
        for name in ("est_snr_db", "est_aoa_az_deg", "est_aod_az_deg"):
            arrays[name] = getattr(scene, name)[t]
        write_unit(group, t, slice(0, R), arrays)
    mark_complete(group)
    s2 = WirelessScene.from_dataset(open_dataset(path))
    assert s2.name == "synth-A"
    np.testing.assert_array_equal(s2.free, scene.free)
    np.testing.assert_array_equal(s2.est_aoa_az_deg, scene.est_aoa_az_deg)
    np.testing.assert_array_equal(s2.start_pose, scene.start_pose)
    np.testing.assert_array_equal(s2.category, scene.category)
    from wdtgen.nav.env import WirelessNavEnv

    env = WirelessNavEnv(str(path))
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
