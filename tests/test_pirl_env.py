"""The PIRL stand-in environment: seeded random starts, blocked moves, the target-in-view rule."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("skfmm")

from wdtgen.errors import ConfigError  # noqa: E402
from wdtgen.pirl.env import StandinGlobalEnv, TaskGeometry  # noqa: E402
from wdtgen.pirl.testing import open_room_scene  # noqa: E402


@pytest.fixture(scope="module")
def room():
    return open_room_scene(size_m=(6.0, 4.0), targets_xy=((5.0, 2.0),), start_xy=(1.0, 2.0))


def test_random_start_is_seeded_free_and_reaches_the_target(room):
    env = StandinGlobalEnv(room, random_start=True, geometry=TaskGeometry(room))
    starts = []
    for seed in range(20):
        env.reset(0, seed)
        xy = env.true_xy
        r, c = room.world_to_cell(xy)
        assert room.free[r, c] and room.clearance_m[r, c] >= env.radius
        assert np.hypot(*(xy - room.tx_position[0, :2])) > 0.9  # beyond 1 m geodesic
        starts.append(xy)
    env.reset(0, 7)
    assert np.array_equal(env.true_xy, starts[7])  # same seed, same start
    assert len({tuple(s) for s in starts}) >= 15  # seeds spread the starts
    fixed = StandinGlobalEnv(room)
    fixed.reset(0, 3)
    assert np.allclose(fixed.true_xy, room.start_pose[:2])


def test_random_start_needs_the_geometry(room):
    with pytest.raises(ConfigError, match="TaskGeometry"):
        StandinGlobalEnv(room, random_start=True)


def test_blocked_move_ends_the_step_and_forfeits_its_budget(room):
    env = StandinGlobalEnv(room, local_steps=50)
    env.reset(0, 0)
    # head into the south-west corner: the controller slides along the walls (+-90 deg) into
    # the corner, where no slide is free; the step ends there with its whole budget spent
    res = env.step(np.radians(225.0), 2)  # 7.5 m goal
    assert res.n_actions == 50 and not res.done
    end = res.path_xy[-1]
    assert np.all(end >= env.radius - room.resolution_m) and np.all(end < env.radius + 0.25)
    assert len(res.path_xy) - 1 < 25  # far fewer moves than the budget
    again = env.step(np.radians(225.0), 0)
    assert again.n_actions == 50 and len(again.path_xy) == 1  # still blocked: budget forfeited
    assert env.n_actions == 100
    towards = env.step(0.0, 0)  # the policy turns around: progress resumes
    assert towards.path_xy[-1, 0] > towards.path_xy[0, 0] + 2.0


def test_heading_into_a_flat_wall_slides_along_it(room):
    env = StandinGlobalEnv(room, local_steps=50)
    env.reset(0, 0)
    res = env.step(np.radians(170.0), 2)  # almost straight at the west wall, a little north
    assert res.path_xy[:, 0].min() >= env.radius - room.resolution_m  # cell-quantised clearance
    assert res.path_xy[-1, 1] > res.path_xy[0, 1] + 1.0  # slid north along the wall
    assert res.path_xy[-1, 1] > 4.0 - env.radius - 0.25  # ... up to the north-west corner


def test_pirl_policy_heads_for_a_visible_target():
    torch = pytest.importorskip("torch")
    from wdtgen.nav.agents import GlobalObservation
    from wdtgen.pirl.model import PolicyNet
    from wdtgen.pirl.policy import PIRLPolicy

    torch.manual_seed(0)
    pol = PIRLPolicy(PolicyNet())
    w = np.full((5, 3), np.nan, np.float32)
    w[0] = (20.0, 90.0, -90.0)

    def obs(seen: bool) -> GlobalObservation:
        polar = np.array([2.0, 0.3]) if seen else np.zeros(2)
        return GlobalObservation(w, np.array([1.0, 2.0, 0.5]), np.zeros((2, 4, 4), np.float32),
                                 0.05, (0.0, 0.0), np.zeros(8), np.zeros(8), seen, polar, 0,
                                 False)  # fmt: skip

    heading, link = pol.act(obs(True))
    assert heading == pytest.approx(0.8) and link == 0  # pose heading + target bearing, LOS
    h_before = pol._h.clone()
    pol.act(obs(False))
    assert not torch.equal(pol._h, h_before)  # the GRU kept integrating observations


def test_nav_env_random_start_uses_the_same_draw(room):
    from wdtgen.pirl.env import NavGlobalEnv

    geom = TaskGeometry(room)
    env = NavGlobalEnv(room, max_actions=100, random_start=True, geometry=geom)
    for seed in (3, 11):
        obs = env.reset(0, seed)
        want = geom.random_start(0, seed, env.nav.config.robot_radius_m + 0.05)
        assert np.allclose(env.nav.sim.true_pose[0], want)
        assert np.allclose(obs.pose, want)  # odometry starts at the true pose
    fixed = NavGlobalEnv(room, max_actions=100)
    fixed.reset(0, 3)
    assert np.allclose(fixed.nav.sim.true_pose[0], room.start_pose)
