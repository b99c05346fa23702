"""Navigation environment: Gymnasium API, reproducibility, collisions, store contract."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("gymnasium")
pytest.importorskip("skfmm")

from wdtgen.nav import ENV_ID, FORWARD, NavConfig, NavSim, WirelessScene  # noqa: E402
from wdtgen.nav.agents import HierarchicalAgent, run_episodes  # noqa: E402
from wdtgen.nav.policies import VslamPolicy  # noqa: E402
from wdtgen.nav.testfield import geometric_scene  # noqa: E402


@pytest.fixture(scope="module")
def scene() -> WirelessScene:
    return geometric_scene("synth-A", n_tx=4)


def test_check_env_and_registration(scene):
    import gymnasium as gym
    from gymnasium.utils.env_checker import check_env

    env = gym.make(ENV_ID, scenes=scene)
    check_env(env.unwrapped, skip_render_check=True)
    obs, info = env.reset(seed=3)
    assert env.observation_space.contains(obs)
    assert "pose" in obs and "true_pose" not in obs and "link_state" not in info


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


def test_episode_runner_reproducible_and_batch_independent(scene):
    cfg = NavConfig(max_actions=150)
    one = run_episodes(scene, [HierarchicalAgent(VslamPolicy(2))], [1], [2], cfg)[0]
    batch = run_episodes(
        scene, [HierarchicalAgent(VslamPolicy(s)) for s in (1, 2)], [1, 1], [1, 2], cfg
    )
    assert one.n_actions == batch[1].n_actions
    np.testing.assert_array_equal(one.trajectory, batch[1].trajectory)


def _segments_free(scene, a, b, step=0.005):
    """Every point (sampled every 5 mm) of the segments a -> b lies on free floor."""
    n = int(np.ceil(np.hypot(*(b - a).T).max() / step)) + 2
    t = np.linspace(0, 1, n)
    pts = a[:, None, :] + (b - a)[:, None, :] * t[None, :, None]
    return scene.is_free(pts).all(axis=1)


def test_collisions_never_cross_a_wall(scene):
    cfg = NavConfig(forward_sigma_m=0.05)  # noisy, long steps
    B = 32
    sim = NavSim(scene, cfg, batch=B)
    sim.reset(np.zeros(B, int), np.arange(B))
    rng = np.random.default_rng(0)
    clear = scene.clearance_m
    collisions = 0
    for _ in range(400):
        before = sim.true_pose[:, :2].copy()
        sim.step(rng.choice(3, B, p=[0.8, 0.1, 0.1]))
        after = sim.true_pose[:, :2]
        assert _segments_free(scene, before, after).all()
        r, c = scene.world_to_cell(after)
        assert (clear[r, c] >= cfg.robot_radius_m).all()  # the disc never overlaps a wall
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


def test_odometry_drift_and_noise_free_pose(scene):
    sim = NavSim(scene, NavConfig(), batch=1)
    sim.reset([0], [4])
    rng = np.random.default_rng(1)
    for a in rng.choice(3, 100):
        sim.step([a])
    drift = np.hypot(*(sim.est_pose[0, :2] - sim.true_pose[0, :2]))
    assert 0 < drift < 1.0
    quiet = NavSim(scene, NavConfig().noise_free(), batch=1)
    quiet.reset([0], [4])
    for a in rng.choice(3, 100):
        quiet.step([a])
    np.testing.assert_allclose(quiet.est_pose, quiet.true_pose, atol=1e-9)


def test_mapping_marks_walls_where_they_are(scene):
    sim = NavSim(scene, NavConfig().noise_free(), batch=1)
    sim.reset([0], [0])
    for _ in range(36):
        sim.step([1])  # a full turn on the spot
    obst = sim.logodds[0] > 0
    assert obst.any() and sim.explored[0].sum() > 50
    g = sim.geom
    rr, cc = np.nonzero(obst)
    xy = g.centre(rr, cc)
    # every mapped obstacle cell has non-free floorplan within one map cell
    r, c = scene.world_to_cell(xy)
    near = scene.clearance_m[np.clip(r, 0, scene.shape[0] - 1), np.clip(c, 0, scene.shape[1] - 1)]
    assert (near <= g.resolution_m * 1.5).mean() > 0.95
    fr, fc = np.nonzero(sim.explored[0] & (sim.logodds[0] < 0))
    assert scene.is_free(g.centre(fr, fc)).mean() > 0.95


def test_wireless_observation_is_nearest_rx(scene):
    sim = NavSim(scene, NavConfig(), batch=1)
    sim.reset([2], [0])
    w = sim.wireless()[0]
    rx = np.argmin(np.hypot(*(scene.rx_position[:, :2] - scene.start_pose[:2]).T))
    np.testing.assert_array_equal(w[:, 0], scene.est_snr_db[2, rx])
    np.testing.assert_array_equal(w[:, 1], scene.est_aoa_az_deg[2, rx])


def test_from_dataset_uses_the_store_names(scene):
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
        attrs={"map_name": "copy"},
    )
    ds["floor_map"].attrs.update(
        resolution_m=scene.resolution_m, origin_xy_m=list(scene.origin_xy_m)
    )
    s2 = WirelessScene.from_dataset(ds)
    assert s2.name == "copy"
    np.testing.assert_array_equal(s2.start_pose, scene.start_pose)
    assert [s2.category(t) for t in range(4)] == [scene.category(t) for t in range(4)]
    from wdtgen.errors import StoreError

    with pytest.raises(StoreError, match="est_snr_db"):
        WirelessScene.from_dataset(ds.drop_vars("est_snr_db"))


def test_config_validation():
    from wdtgen.errors import ConfigError

    with pytest.raises(ConfigError, match="robot_radius_m"):
        NavConfig(robot_radius_m=-1)
    with pytest.raises(ConfigError, match="too small"):
        NavSim(geometric_scene("synth-A", n_tx=4), NavConfig(robot_radius_m=0.01))


def test_hierarchical_nav_global_steps(scene):
    from wdtgen.nav.env import HierarchicalNav
    from wdtgen.nav.planning import PlannerConfig

    los = [t for t in range(scene.n_tx) if scene.category(t) == 0]
    assert los, "the test scene needs a LOS target"
    t = los[0]
    nav = HierarchicalNav(scene, planner=PlannerConfig(global_interval=10))
    obs = nav.reset(target=t, seed=0)
    total, done = 0, False
    for _ in range(40):
        aoa = np.radians(obs.wireless[0, 1])  # LOS: the strongest path points at the target
        obs, n, done, truncated, info = nav.step(float(aoa), 0)
        assert 1 <= n <= 10
        total += n
        assert info["n_actions"] == total
        if done or truncated:
            break
    assert done and info["success"]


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
    group = create_store(path, layout, {"test": "nav"}, map_attrs(fp, 0), static)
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
    from wdtgen.nav.env import WirelessNavEnv

    env = WirelessNavEnv(str(path))
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
