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


def test_blocked_move_hands_back_to_the_policy(room):
    env = StandinGlobalEnv(room, local_steps=50)
    env.reset(0, 0)
    # head straight into the west wall (the start is 1 m from it): the robot moves until no
    # slide within +-60 deg is free, then the global step ends long before its 50 actions
    res = env.step(np.pi, 0)
    assert res.n_actions < 50 and not res.done
    x_min = res.path_xy[:, 0].min()
    assert x_min >= env.radius - 1e-9 and x_min < 0.5
    again = env.step(np.pi, 0)
    assert again.n_actions == 1 and len(again.path_xy) == 1  # still blocked: one action spent
    towards = env.step(0.0, 0)  # the policy turns around: progress resumes
    assert towards.path_xy[-1, 0] > towards.path_xy[0, 0] + 2.0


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
