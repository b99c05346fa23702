"""PIRL reward terms on hand-made trajectories and the best-SNR-direction rule (numpy only)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("skfmm")  # the scenes use wdtgen.nav (extra `nav`)

from wdtgen.errors import ConfigError
from wdtgen.pirl.features import encode_wireless, strongest_aoa_deg
from wdtgen.pirl.rewards import (
    RewardConfig,
    StepPhysics,
    angle_cost,
    best_snr_direction,
    best_snr_direction_reference,
    link_state_increase,
    step_reward,
    wrap_angle_rad,
)
from wdtgen.testing.navfield import room_scene as open_room_scene


def _step(heading_deg=0.0, d0=5.0, d1=3.0, states=(0, 0), aoa_deg=0.0, nu_deg=90.0, ok=False):
    return StepPhysics(
        np.radians(heading_deg),
        d0,
        d1,
        np.array(states),
        np.radians(aoa_deg),
        np.radians(nu_deg),
        ok,
    )


def test_wrap_angle_and_angle_cost_take_the_short_way_round():
    assert wrap_angle_rad(np.radians(350.0)) == pytest.approx(np.radians(-10.0))
    assert wrap_angle_rad(np.radians(-190.0)) == pytest.approx(np.radians(170.0))
    # 350 deg vs 10 deg are 20 deg apart, not 340
    assert angle_cost(np.radians(350.0), np.radians(10.0)) == pytest.approx(20.0 / 180.0)
    assert angle_cost(np.radians(179.0), np.radians(-179.0)) == pytest.approx(2.0 / 180.0)
    assert angle_cost(0.0, np.pi) == pytest.approx(1.0)
    assert angle_cost(1.0, np.nan) == 0.0


def test_aoa_term_is_zero_when_heading_equals_aoa():
    cfg = RewardConfig()
    r_aligned, c = step_reward(cfg, _step(heading_deg=30.0, aoa_deg=30.0))
    assert c["aoa"] == 0.0 and c["snr"] == 0.0
    assert r_aligned == pytest.approx(-(3.0 - 5.0))  # pure progress
    r_wrapped, c = step_reward(cfg, _step(heading_deg=-170.0, aoa_deg=190.0))  # same direction
    assert c["aoa"] == pytest.approx(0.0, abs=1e-12)
    r_off, c = step_reward(cfg, _step(heading_deg=120.0, aoa_deg=30.0))
    assert c["aoa"] == pytest.approx(0.5)
    assert r_off == pytest.approx(r_aligned - 0.5 * 0.5)


def test_link_state_increase_along_the_path_is_penalised_decrease_is_not():
    assert link_state_increase([0, 0, 1, 1, 2]) == 2
    assert link_state_increase([2, 1, 0]) == 0
    assert link_state_increase([0, 1, 0, 1, 0]) == 2  # each excursion counts
    cfg = RewardConfig()
    base, _ = step_reward(cfg, _step(states=(0, 0, 0)))
    worse, c = step_reward(cfg, _step(states=(0, 1, 1)))
    assert c["ls"] == 1.0 and worse == pytest.approx(base - 1.0)
    better, c = step_reward(cfg, _step(states=(1, 0, 0)))
    assert c["ls"] == 0.0
    # the printed form only compares the end points: an excursion and back is free there
    exc = _step(states=(0, 1, 2, 0))
    assert step_reward(cfg, exc)[1]["ls"] == 2.0
    printed = RewardConfig(kind="pirl-printed")
    assert step_reward(printed, exc)[0] == pytest.approx(step_reward(printed, _step())[0])
    jump = _step(states=(0, 2))
    assert step_reward(cfg, jump)[0] == pytest.approx(step_reward(cfg, _step())[0] - 2.0)


def test_printed_reward_shapes_the_remaining_distance_and_multiplies_the_link_state_term():
    printed = RewardConfig(kind="pirl-printed")
    z1, z2 = printed.zeta_1, printed.zeta_2
    # LOS: zeta_1 exp(-zeta_2 c_t), c_t the remaining distance (3 m), minus the AoA term
    r, _ = step_reward(printed, _step(heading_deg=90.0, aoa_deg=0.0))
    assert r == pytest.approx(z1 * np.exp(-z2 * 3.0) - 0.5 * 0.5)
    nearer, _ = step_reward(printed, _step(d1=1.0))
    assert nearer > step_reward(printed, _step(d1=3.0))[0]  # closer is better
    # a link-state increase multiplies the shaping by (1 - lambda_LS) = 0
    assert step_reward(printed, _step(states=(0, 2)))[0] == pytest.approx(0.0)
    # higher-order NLOS: the remaining distance (scaled by 1 + lambda_LS on an increase)
    r, _ = step_reward(printed, _step(heading_deg=90.0, nu_deg=90.0, states=(2, 3)))
    assert r == pytest.approx(-3.0 * 2.0)


def test_higher_order_nlos_switches_from_aoa_to_snr_direction():
    cfg = RewardConfig()
    # in NLOS2 the AoA is ignored and the heading is compared with nu
    r, c = step_reward(cfg, _step(heading_deg=90.0, aoa_deg=-90.0, nu_deg=90.0, states=(2, 2)))
    assert c["aoa"] == 0.0 and c["snr"] == 0.0
    r2, c2 = step_reward(cfg, _step(heading_deg=-90.0, aoa_deg=-90.0, nu_deg=90.0, states=(2, 2)))
    assert c2["snr"] == pytest.approx(1.0) and r2 == pytest.approx(r - 0.3)


def test_reward_kinds_drop_their_terms():
    p = _step(heading_deg=90.0, aoa_deg=0.0, states=(0, 1))
    q = _step(heading_deg=90.0, nu_deg=0.0, states=(2, 3))
    progress = 2.0
    assert step_reward(RewardConfig(kind="nprl"), p)[0] == pytest.approx(progress)
    assert step_reward(RewardConfig(kind="pirl"), p)[0] == pytest.approx(progress - 1.0 - 0.25)
    # no-ls: C_LS replaced by a constant (1 per global step), with or without an increase
    flat = _step(heading_deg=90.0, aoa_deg=0.0, states=(0, 0))
    assert step_reward(RewardConfig(kind="no-ls"), p)[0] == pytest.approx(progress - 1.0 - 0.25)
    assert step_reward(RewardConfig(kind="no-ls"), flat)[0] == pytest.approx(progress - 1.0 - 0.25)
    assert step_reward(RewardConfig(kind="pirl"), flat)[0] == pytest.approx(progress - 0.25)
    # no-snr: C_SNR replaced by the relative-distance cost (3 - 5) / 5 in higher-order NLOS
    assert step_reward(RewardConfig(kind="no-snr"), q)[0] == pytest.approx(
        progress - 1.0 + 0.3 * 0.4
    )
    assert step_reward(RewardConfig(kind="pirl"), q)[0] == pytest.approx(progress - 1.0 - 0.15)
    assert step_reward(RewardConfig(success_bonus=3.0), _step(ok=True))[0] == pytest.approx(5.0)
    with pytest.raises(ConfigError, match="unknown reward"):
        RewardConfig(kind="pirl2")


def test_features_mask_missing_paths_and_encode_angles():
    w = np.full((5, 3), np.nan, np.float32)
    w[0] = (30.0, 90.0, -90.0)
    w[1] = (10.0, 180.0, 0.0)
    f = encode_wireless(w).reshape(5, 6)
    assert f[0] == pytest.approx([1.0, 1.0, 0.0, -1.0, 0.0, 1.0], abs=1e-6)
    assert f[1] == pytest.approx([0.0, 0.0, -1.0, 0.0, 1.0, 1.0], abs=1e-6)
    assert not f[2:].any()
    assert strongest_aoa_deg(w) == pytest.approx(90.0)
    assert np.isnan(strongest_aoa_deg(np.full((5, 3), np.nan)))


def test_best_snr_direction_follows_a_synthetic_field():
    # SNR rises towards the upper right corner: the best average lies along ~45 deg
    ramp = open_room_scene(snr_fn=lambda t, xy: 2.0 * xy[:, 0] + 2.0 * xy[:, 1])
    nu, mean = best_snr_direction(ramp, 0, [[1.0, 1.0]], range_m=3.0)
    assert np.degrees(nu[0]) == pytest.approx(40.0, abs=10.0)
    assert mean.shape == (1, 36)

    # a hot spot behind an interior wall is not seen through the wall
    def spot(t, xy):
        return 30.0 - 10.0 * np.hypot(xy[:, 0] - 5.0, xy[:, 1] - 5.0)

    open_ = open_room_scene(snr_fn=spot)
    walled = open_room_scene(snr_fn=spot, wall=((3.0, 2.0), (3.0, 5.9)))
    p = [[2.0, 3.5]]
    direct = np.degrees(np.arctan2(5.0 - 3.5, 5.0 - 2.0))
    assert np.degrees(best_snr_direction(open_, 0, p)[0][0]) == pytest.approx(direct, abs=10.0)
    # ... and along a direction blocked by the wall only the samples before it count
    m_open = best_snr_direction(open_, 0, p)[1][0, 0]  # east, 0 deg
    m_wall = best_snr_direction(walled, 0, p)[1][0, 0]
    xs = np.arange(2.15, 2.95, 0.15)
    before = spot(0, np.stack([xs, np.full_like(xs, 3.5)], axis=1)).mean()
    assert m_wall == pytest.approx(before, abs=1.0)
    assert m_open > m_wall + 3.0
    assert np.degrees(best_snr_direction(walled, 0, p)[0][0]) != pytest.approx(direct, abs=5.0)
    # vectorised == slow reference
    pts = np.array([[1.0, 1.0], [2.0, 3.5], [4.5, 1.2], [5.5, 5.5]])
    for sc in (ramp, walled):
        assert np.allclose(
            best_snr_direction(sc, 0, pts)[0], best_snr_direction_reference(sc, 0, pts)
        )
