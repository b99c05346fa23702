"""Oracle, heading-oracle (the stack's diagnostic), global steps, link-state classifier, WAN vs
random, V-SLAM with its detector."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("skfmm")

from wdtgen.nav import HierarchicalNav, NavConfig, PlannerConfig  # noqa: E402
from wdtgen.nav.agents import oracle_actions, run_oracle  # noqa: E402
from wdtgen.nav.classifier import LinkStateMLP, confusion_matrix, encode, train_classifier  # noqa: E402
from wdtgen.nav.hierarchy import run_policy_episodes  # noqa: E402
from wdtgen.nav.observation import GlobalObservation, GlobalPolicy  # noqa: E402
from wdtgen.nav.policies import (  # noqa: E402
    HeadingOraclePolicy,
    RandomPolicy,
    VslamPolicy,
    WanPolicy,
    frontier_heading,
    outage_heading,
)
from wdtgen.testing.navfield import geometric_scene, geometry_only_scene  # noqa: E402


@pytest.mark.parametrize("name", ["synth-A", "synth-P", "demo"])
def test_oracle_reaches_every_target_and_drives_near_the_geodesic(name):
    scene = geometric_scene(name, n_tx=6)
    recs = oracle_actions(scene)
    assert all(r.success for r in recs)
    again = run_oracle(
        scene, [r.target for r in recs], np.zeros(len(recs), int), NavConfig().noise_free()
    )
    for a, b in zip(recs, again, strict=True):
        assert a.n_actions == b.n_actions
        # the geodesic is a lower bound of the driven length, which stays close to it
        assert a.shortest_m - 1e-6 <= a.path_length_m <= 1.25 * a.shortest_m + 0.5
        assert a.n_actions * 0.25 >= a.shortest_m - 1e-6


def _heading_oracle_reaches_all(scene, cfg=NavConfig()):
    """(failures, skipped): targets heading-oracle misses; targets skipped because the noise-free
    oracle cannot reach them at all, or only through a squeeze (a passage where the robot centre
    has less than 0.10 m clearance, no room for any pose error)."""
    from wdtgen.nav.grid import geodesic_distance

    sim = HierarchicalNav(scene, cfg).sim
    roomy = scene.clearance_m >= max(sim.required_clearance_m, 0.1) - 1e-9
    xy = scene.cell_to_world(*np.indices(scene.shape))
    r0, c0 = scene.world_to_cell(scene.start_pose[:2])
    targets, skipped = [], []
    for t, r in enumerate(oracle_actions(scene, cfg)):
        near = np.hypot(*(xy - scene.tx_position[t, :2]).transpose(2, 0, 1)) <= 0.45
        squeeze = not np.isfinite(geodesic_distance(roomy, near, scene.resolution_m)[r0, c0])
        (skipped if (not r.success or squeeze) else targets).append(t)
    recs = run_policy_episodes(
        scene,
        [HeadingOraclePolicy(0) for _ in targets],
        targets,
        np.zeros(len(targets), int),
        cfg,
        record_trajectory=False,
    )
    return [r.target for r in recs if not r.success], skipped


def test_heading_oracle_reaches_every_target_of_every_procedural_map():
    from wdtgen.floorplan.catalogue import CATALOGUE

    missed = {}
    for name in CATALOGUE:
        fails, skipped = _heading_oracle_reaches_all(geometry_only_scene(name, n_tx=10))
        assert not skipped, (name, skipped)  # procedural doors are at least 0.8 m wide
        if fails:
            missed[name] = fails
    assert not missed


_MAPS = os.environ.get("WDTGEN_MAPS_DIR")


@pytest.mark.skipif(
    not _MAPS,
    reason="WDTGEN_MAPS_DIR is not set: the shared Gibson maps are absent on this machine",
)
def test_heading_oracle_reaches_every_target_of_the_shared_gibson_maps():
    names = sorted(p.name.split(".")[0] for p in Path(_MAPS).glob("*.glb_topdownmap.out"))
    assert len(names) >= 21
    missed, n_skipped, n = {}, 0, 0
    for name in names:
        fails, skipped = _heading_oracle_reaches_all(geometry_only_scene(name, n_tx=3))
        n_skipped += len(skipped)
        n += 3
        if fails:
            missed[name] = fails
    assert not missed
    assert n_skipped < 0.15 * n


class _Recorder:
    def __init__(self):
        self.calls: list[int] = []

    def reset(self):
        self.calls.clear()

    def act(self, obs):
        self.calls.append(obs.n_actions)
        assert obs.truth is None and not hasattr(obs, "true_pose")
        return float(obs.pose[2] + 1.0), 2


def test_global_steps_last_h_l_actions_unless_their_goal_is_reached():
    scene = geometric_scene("synth-A", n_tx=4)
    rec = _Recorder()
    assert isinstance(rec, GlobalPolicy)
    planner = PlannerConfig(global_interval=20)
    nav = HierarchicalNav(scene, NavConfig(max_actions=300), planner, batch=1)
    pending = {0: nav.reset([0], [0])[0]}
    records = []
    while not nav.done.all():
        decisions = {b: rec.act(o) for b, o in pending.items()}
        out = nav.step(decisions)
        records += out
        pending = {r.robot: r.observation for r in out if not r.done}
    assert rec.calls[0] == 0
    for r in records:
        assert 1 <= r.n_actions <= 20
        assert r.reason in ("interval", "goal", "rescan", "success", "cap")
        if r.reason == "interval":
            assert r.n_actions == 20
        # the observation after a step differs from the one before it: never re-called blind
        assert r.path_xy.shape == (r.n_actions + 1, 2)
    assert sum(r.n_actions for r in records) == 300 or records[-1].success


def test_classifier_learns_link_states_and_round_trips(tmp_path):
    train = geometric_scene("synth-B", n_tx=4)
    test = geometric_scene("synth-A", n_tx=4)
    model, cm, acc = train_classifier([train], epochs=15)
    assert cm.shape == (4, 4) and cm.sum() > 100 and acc > 0.8
    w = np.stack([test.est_snr_db, test.est_aoa_az_deg, test.est_aod_az_deg], -1).reshape(-1, 5, 3)
    pred = model.predict(w)
    cm_test = confusion_matrix(test.link_state.ravel(), pred)
    assert np.trace(cm_test) / cm_test.sum() > 0.75  # generalises to an unseen map
    path = model.save(tmp_path / "cls.npz")
    np.testing.assert_array_equal(LinkStateMLP.load(path).predict(w[:500]), pred[:500])
    assert encode(w[:3]).shape == (3, 35) and np.isfinite(encode(w)).all()


def test_wan_beats_random_on_a_small_map():
    scene = geometric_scene("synth-A", n_tx=4)
    model, _, _ = train_classifier([geometric_scene("synth-B", n_tx=4)], epochs=10)
    cfg = NavConfig(max_actions=600)
    seeds = np.arange(3)
    out = {}
    for name, make in (("wan", lambda s: WanPolicy(model, s)), ("random", RandomPolicy)):
        recs = []
        for t in range(scene.n_tx):
            recs += run_policy_episodes(
                scene,
                [make(int(s)) for s in seeds],
                np.full(3, t),
                seeds,
                cfg,
                record_trajectory=False,
            )
        out[name] = (np.mean([r.success for r in recs]), np.mean([r.n_actions for r in recs]))
    assert out["wan"][0] >= 0.9
    assert out["wan"][0] > out["random"][0]
    assert out["wan"][1] < 0.5 * out["random"][1]


class _Always:
    """A stand-in link-state classifier that always predicts ``state``."""

    def __init__(self, state: int):
        self.state = state

    def predict(self, w):
        return np.full(np.asarray(w).shape[:-2], self.state)


def test_wan_explores_in_higher_order_nlos_and_wan_aoa_follows_the_aoa():
    from dataclasses import replace

    scene = geometric_scene("synth-A", n_tx=2)
    obs = HierarchicalNav(scene, NavConfig()).reset([0], [0])[0]
    w = np.full((5, 3), np.nan, np.float32)
    w[0] = (25.0, 200.0 - 360.0, 30.0)  # one path from -160 deg
    seen = replace(obs, wireless=w)
    for state in (0, 1):  # LOS and first-order NLOS: both follow the AoA, near goal
        for aoa_rule in (False, True):
            h, ls = WanPolicy(_Always(state), 0, aoa_in_nlos2=aoa_rule).act(seen)
            assert np.isclose(h, np.radians(-160.0)) and ls == state
    h, ls = WanPolicy(_Always(2), 0, aoa_in_nlos2=True).act(seen)
    assert np.isclose(h, np.radians(-160.0)) and ls == 2  # far goal along the AoA
    # the study's rule explores: a frontier heading biased toward the AoA, not the AoA itself
    wan = WanPolicy(_Always(2), 0, prefer_weight_m=0.0)
    h0, ls = wan.act(seen)
    assert ls == 2 and not np.isclose(h0, np.radians(-160.0))
    # without an estimated path both explore the same frontier, the outage rule's
    empty = replace(obs, wireless=np.full((5, 3), np.nan, np.float32))
    a = WanPolicy(_Always(2), 0).act(empty)
    b = WanPolicy(_Always(2), 0, aoa_in_nlos2=True).act(empty)
    assert a == b and a[1] == 2
    assert np.isclose(a[0], outage_heading(empty, np.random.default_rng(0)))


def _corridor_observation() -> GlobalObservation:
    """A mapped corridor along +x (y in [-5.4, -4.6] m, walls on both sides), the robot at
    (5, -5) facing +x: a gap in the north wall at x 6.0-6.4 m (a frontier about 1.2 m away) and
    the open far end at x = 9 m (a frontier 4 m away); everything else unexplored."""
    res, n = 0.05, 200
    x = np.arange(n) * res  # column -> x, row -> y = -row res
    X, Y = np.meshgrid(x, -x)
    inside = (X >= 4.6) & (X <= 9.0)
    free = inside & (Y > -5.4) & (Y < -4.6)
    wall = inside & ((np.abs(Y + 5.45) < 0.05) | (np.abs(Y + 4.55) < 0.05))
    wall |= (np.abs(X - 4.55) < 0.05) & (Y > -5.5) & (Y < -4.5)
    gap = (X >= 6.0) & (X <= 6.4) & (np.abs(Y + 4.55) < 0.05)
    wall &= ~gap
    free |= gap
    explored = free | wall
    logodds = np.where(wall, 4.0, np.where(free, -4.0, 0.0)).astype(np.float32)
    return GlobalObservation(
        wireless=np.full((5, 3), np.nan, np.float32),
        pose=np.array([5.0, -5.0, 0.0]),
        logodds=logodds,
        explored=explored,
        map_resolution_m=res,
        map_origin_xy_m=(0.0, 0.0),
        ranges=np.zeros(1),
        ray_angles=np.zeros(1),
        detected=False,
        detection=np.zeros(2),
        n_actions=0,
        collided=False,
    )


def test_outage_exploration_skips_the_near_frontiers():
    obs = _corridor_observation()
    near = frontier_heading(obs)  # the study's nearest frontier: the gap, up and to the left
    assert 10.0 < np.degrees(near) < 30.0  # the gap is at atan2(0.45, 1.2) = 21 deg
    far = outage_heading(obs, np.random.default_rng(0))  # at least 3 m: the corridor's end
    assert abs(np.degrees(far)) < 5.0
    # WAN and PIRL without a detected path take that heading, with the far goal
    assert WanPolicy(_Always(0), 0).act(obs) == (far, 2)


def test_vslam_finds_a_target_with_its_detector_only():
    scene = geometric_scene("synth-A", n_tx=4)
    cfg = NavConfig(target_detector=True)
    recs = run_policy_episodes(scene, [VslamPolicy(0)], [1], [0], cfg)
    assert recs[0].success


def test_a_step_decided_without_signal_ends_where_a_path_is_first_estimated():
    """``planner.end_on_signal``: with W(p) empty at the decision, the step ends (reason
    ``signal``) at the first action whose position has an estimated path; off, it runs on."""
    import dataclasses

    scene = geometric_scene("synth-A", n_tx=2)
    start = scene.start_pose[:2]
    far = np.hypot(*(scene.rx_position[:, :2] - start).T) > 1.0
    snr = scene.est_snr_db.copy()
    snr[:, ~far] = np.nan  # no path within 1 m of the start
    scene = dataclasses.replace(scene, est_snr_db=snr)
    heading = float(np.arctan2(*(scene.tx_position[0, :2] - start)[::-1]))
    for on in (True, False):
        nav = HierarchicalNav(
            scene, NavConfig().noise_free(), PlannerConfig(end_on_signal=on, global_interval=40)
        )
        obs = nav.reset([0], [0])[0]
        assert not np.isfinite(obs.wireless[:, 0]).any()
        (rec,) = nav.step({0: (heading, 2)})
        has = np.isfinite(scene.wireless(np.zeros(len(rec.path_xy), int), rec.path_xy)[:, :, 0])
        has = has.any(-1)
        if on:
            assert rec.reason == "signal" and has[-1] and not has[:-1].any()
        else:
            assert rec.reason != "signal" and has.any()


def test_a_wireless_sighting_ends_the_step_where_the_strongest_path_first_looks_direct():
    """``planner.end_on_los``: a step decided where the strongest path does not look direct
    (AoA and AoD not opposite) ends (reason ``los``) at the first position beyond
    ``los_min_move_m`` whose strongest path looks direct; off, or for a robot with the camera
    detector, it runs on."""
    import dataclasses

    from wdtgen.nav.observation import looks_direct

    scene = geometric_scene("synth-A", n_tx=2)
    start = scene.start_pose[:2]
    near = np.hypot(*(scene.rx_position[:, :2] - start).T) < 1.5
    aod = scene.est_aoa_az_deg + 180.0  # every strongest path direct ...
    aod[:, near] += 90.0  # ... except within 1.5 m of the start
    scene = dataclasses.replace(scene, est_aod_az_deg=aod.astype(np.float32))
    heading = float(np.arctan2(*(scene.tx_position[0, :2] - start)[::-1]))
    for on, camera in ((True, False), (False, False), (True, True)):
        nav = HierarchicalNav(
            scene,
            NavConfig(target_detector=camera).noise_free(),
            PlannerConfig(end_on_los=on, global_interval=40),
        )
        obs = nav.reset([0], [0])[0]
        assert np.isfinite(obs.wireless[0, 0]) and not looks_direct(obs.wireless, 5.0)
        (rec,) = nav.step({0: (heading, 2)})
        w = scene.wireless(np.zeros(len(rec.path_xy), int), rec.path_xy)
        direct = np.array([looks_direct(x, 5.0) for x in w])
        moved = np.hypot(*(rec.path_xy - start).T) > 0.6
        if on and not camera:
            assert rec.reason == "los" and direct[-1] and moved[-1]
            assert not (direct & moved)[:-1].any()
        else:
            assert rec.reason != "los" and (direct & moved).any()
