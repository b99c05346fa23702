"""PIRL network symmetry: rotating the wireless measurement W(p) (every AoA and AoD) by k
direction bins rotates the direction distribution by exactly k bins and leaves the link-state
estimate and the value unchanged; a world-frame network (``equivariant=False``) has no such
guarantee, and old files load as world-frame networks."""

from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from wdtgen.pirl.features import encode_wireless  # noqa: E402
from wdtgen.pirl.model import NetConfig, PolicyNet  # noqa: E402
from wdtgen.pirl.policy import _net_config  # noqa: E402


def _w(rng, n_valid=3):
    w = np.full((5, 3), np.nan, np.float32)
    w[:n_valid, 0] = np.sort(rng.uniform(0, 40, n_valid))[::-1]
    w[:n_valid, 1:] = rng.uniform(-180, 180, (n_valid, 2))
    return w


def _rotate(w, deg):
    r = w.copy()
    r[:, 1:] = (r[:, 1:] + deg + 180.0) % 360.0 - 180.0
    return r


def _trained_like(equivariant: bool) -> PolicyNet:
    torch.manual_seed(0)
    net = PolicyNet(NetConfig(equivariant=equivariant))
    with torch.no_grad():  # a far-from-uniform head, as after training
        net.direction.weight.normal_(0.0, 0.5)
    return net.eval()


def _run(net, ws):
    x = torch.from_numpy(np.stack([encode_wireless(w) for w in ws]))[:, None]
    with torch.no_grad():
        logits, ls, value, _ = net(x, net.initial_state(len(ws)))
    return torch.softmax(logits[:, 0], -1).numpy(), ls[:, 0].numpy(), value[:, 0].numpy()


@pytest.mark.parametrize("k", [1, 5, 18, -7])
def test_rotating_w_rotates_the_direction_distribution_by_whole_bins(k):
    rng = np.random.default_rng(k + 100)
    net = _trained_like(True)
    ws = [_w(rng, n) for n in (1, 2, 3, 5)]
    p0, ls0, v0 = _run(net, ws)
    p1, ls1, v1 = _run(net, [_rotate(w, 10.0 * k) for w in ws])
    np.testing.assert_allclose(p1, np.roll(p0, k, axis=1), atol=2e-6)
    np.testing.assert_allclose(ls1, ls0, atol=2e-5)
    np.testing.assert_allclose(v1, v0, atol=2e-5)
    # the distribution is not trivially uniform (the check has teeth)
    assert p0.max() > 3.0 / 36


def test_world_frame_network_is_not_equivariant_and_old_files_load_as_world_frame():
    rng = np.random.default_rng(1)
    net = _trained_like(False)
    ws = [_w(rng, 3)]
    p0, _, _ = _run(net, ws)
    p1, _, _ = _run(net, [_rotate(w, 50.0) for w in ws])
    assert np.abs(p1 - np.roll(p0, 5, axis=1)).max() > 1e-3
    assert _net_config({"hidden": 128}).equivariant is False
    assert NetConfig().equivariant is True


def test_deployed_policy_has_the_stuck_rule_of_wan():
    from types import SimpleNamespace

    from wdtgen.pirl.policy import PIRLPolicy

    pol = PIRLPolicy(_trained_like(True), deterministic=True, seed=3)
    w = _w(np.random.default_rng(2), 3)
    at = lambda xy: SimpleNamespace(wireless=w, pose=np.array([*xy, 0.0]))  # noqa: E731
    first = pol.act(at((1.0, 1.0)))
    assert pol.act(at((2.0, 1.0))) == first  # moved 1 m: the same arg max
    stuck = [pol.act(at((2.1, 1.0))) for _ in range(5)]  # not moving: random far-goal headings
    assert all(ls == 2 for _, ls in stuck)
    assert len({round(h, 6) for h, _ in stuck}) == 5 and first[0] not in {h for h, _ in stuck}
    pol.reset()
    assert pol.act(at((2.1, 1.0))) == first  # a new episode forgets the last pose
    pol.act(at((4.1, 1.0)))
    h, ls = pol.act(at((2.2, 1.0)))  # back and forth: within 0.5 m of the call before last
    assert ls == 2 and h != first[0]
    # a bare W(p) has no pose: no stuck rule
    assert pol.act(w) == pol.act(w) == (first[0], first[1])


def test_deployed_policy_explores_as_wan_when_no_path_is_detected():
    import dataclasses

    from wdtgen.nav import HierarchicalNav
    from wdtgen.nav.policies import outage_heading
    from wdtgen.pirl.policy import PIRLPolicy
    from wdtgen.testing.navfield import room_scene

    nav = HierarchicalNav(room_scene(targets_xy=((5.0, 3.0),), start_xy=(1.0, 1.0)))
    obs = nav.reset([0], [0])[0]
    empty = dataclasses.replace(obs, wireless=np.full_like(obs.wireless, np.nan))
    pol = PIRLPolicy(_trained_like(True), seed=1)
    heading, ls = pol.act(empty)
    expected = outage_heading(empty, np.random.default_rng(12345))  # WAN's rule
    assert ls == 2 and heading == pytest.approx(expected)
    pol.reset()  # with a detected path the network decides
    p, _ = pol.distribution(obs)
    want = pol._headings[int(np.argmax(p))]  # the arg max bin, measured from the exact AoA
    pol.reset()
    assert pol.act(obs)[0] == pytest.approx(want)


def test_no_valid_path_keeps_the_world_frame():
    net = _trained_like(True)
    empty = np.full((5, 3), np.nan, np.float32)
    x = torch.from_numpy(encode_wireless(empty))[None, None]
    xr, shift = net.align(x)
    assert int(shift[0, 0]) == 0 and torch.equal(xr, x)


def test_prior_logit_starts_the_policy_on_the_strongest_aoa():
    rng = np.random.default_rng(3)
    torch.manual_seed(0)
    net = PolicyNet(NetConfig(prior_logit=4.0)).eval()
    ws = [_w(rng, n) for n in (1, 2, 3, 5) for _ in range(10)]
    p = _run(net, ws)[0]
    for w, pk in zip(ws, p, strict=True):
        k = int(np.round(np.radians(w[0, 1]) * 36 / (2 * np.pi))) % 36  # the strongest AoA's bin
        assert int(np.argmax(pk)) == k
        assert abs(pk[k] - np.e**4 / (np.e**4 + 35)) < 0.02
    # the prior is the default start of an equivariant network; 0 (NPRL's) is uniform, and a
    # world-frame network (no AoA frame) starts uniform by default
    assert NetConfig().prior_logit == 4.0 and NetConfig(equivariant=False).prior_logit == 0.0
    u = _run(PolicyNet(NetConfig(prior_logit=0.0)).eval(), ws[:3])[0]
    assert np.allclose(u, 1 / 36, atol=0.01)
    from wdtgen.errors import ConfigError

    with pytest.raises(ConfigError, match="equivariant"):
        NetConfig(prior_logit=4.0, equivariant=False)


def test_ls_trunk_keeps_the_link_state_loss_off_the_direction_features():
    torch.manual_seed(0)
    net = PolicyNet(NetConfig(ls_trunk=True, prior_logit=4.0))
    rng = np.random.default_rng(5)
    w = np.stack([_w(rng, 1 + t % 5) for t in range(6)])[None]  # (1, T=6, 5, 3)
    x = torch.from_numpy(encode_wireless(w))
    h0 = net.initial_state(1)
    assert h0.shape == (1, 1, 3 * net.cfg.hidden) and net.actor_state_size == 2 * net.cfg.hidden
    logits, ls_logits, value, h = net(x, h0)
    assert h.shape == h0.shape and logits.shape == (1, 6, net.cfg.n_bins)
    ce = torch.nn.functional.cross_entropy(ls_logits[0], torch.tensor([0, 1, 2, 2, 1, 0]))
    ce.backward()
    assert all(p.grad is None for p in net.actor.parameters())  # the direction's features
    assert all(p.grad is None for p in net.direction.parameters())
    assert any(p.grad is not None and p.grad.abs().sum() > 0 for p in net.ls_net.parameters())
    # deployment runs the actor and the link-state stack, step by step, as the whole sequence
    a_logits, a_ls, ha = None, None, torch.zeros(1, 1, net.actor_state_size)
    with torch.no_grad():
        for t in range(6):
            a_logits, a_ls, ha = net.actor_step(x[:, t : t + 1], ha)
    assert torch.allclose(a_logits[0, 0], logits[0, -1], atol=1e-5)
    assert torch.allclose(a_ls[0, 0], ls_logits[0, -1], atol=1e-5)


@pytest.mark.parametrize("exact", [True, False])
def test_the_prior_bin_heads_along_the_exact_strongest_aoa(exact):
    from wdtgen.pirl.policy import PIRLPolicy

    torch.manual_seed(0)
    net = PolicyNet(NetConfig(prior_logit=8.0, exact_heading=exact)).eval()
    pol = PIRLPolicy(net)
    rng = np.random.default_rng(11)
    for _ in range(20):
        w = _w(rng, 3)
        pol.reset()
        heading, _ = pol.act({"wireless": w})
        aoa = np.radians(w[0, 1])
        step = 2 * np.pi / net.cfg.n_bins
        want = aoa if exact else np.round(aoa / step) * step  # the AoA, or its bin's centre
        assert np.isclose(np.angle(np.exp(1j * (heading - want))), 0.0, atol=1e-6)
