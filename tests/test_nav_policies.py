"""Oracle, hierarchical interface, link-state classifier, WAN vs random."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("skfmm")

from wdtgen.nav import NavConfig, PlannerConfig  # noqa: E402
from wdtgen.nav.agents import (  # noqa: E402
    GlobalPolicy,
    HierarchicalAgent,
    OracleAgent,
    oracle_actions,
    run_episodes,
)
from wdtgen.nav.classifier import LinkStateMLP, confusion_matrix, encode, train_classifier  # noqa: E402
from wdtgen.nav.evaluate import PolicySpec, evaluate_scene  # noqa: E402
from wdtgen.nav.policies import RandomPolicy, VslamPolicy, WanPolicy  # noqa: E402
from wdtgen.nav.testfield import geometric_scene  # noqa: E402


@pytest.mark.parametrize("name", ["synth-A", "synth-P", "demo"])
def test_oracle_reaches_every_target_with_npl_one(name):
    scene = geometric_scene(name, n_tx=6)
    rows, _ = evaluate_scene(scene, [PolicySpec("oracle", None)], [0, 1])
    assert len(rows) == 12
    assert all(r["success"] == 1 for r in rows)
    assert all(r["npl"] == 1.0 for r in rows)
    recs = oracle_actions(scene)
    again = run_episodes(
        scene,
        [OracleAgent() for _ in recs],
        [r.target for r in recs],
        np.zeros(len(recs), int),
        NavConfig().noise_free(),
    )
    for a, b in zip(recs, again, strict=True):
        assert a.n_actions == b.n_actions
        # the geodesic is a lower bound of the driven length, which stays close to it
        assert a.shortest_m - 1e-6 <= a.path_length_m <= 1.25 * a.shortest_m + 0.5
        assert a.n_actions * 0.25 >= a.shortest_m - 1e-6


class _Recorder:
    def __init__(self):
        self.calls: list[int] = []

    def reset(self):
        self.calls.clear()

    def act(self, obs):
        self.calls.append(obs.n_actions)
        assert not hasattr(obs, "true_pose")
        return float(obs.pose[2] + 1.0), 2


def test_global_policy_is_called_every_h_l_steps():
    scene = geometric_scene("synth-A", n_tx=4)
    rec = _Recorder()
    assert isinstance(rec, GlobalPolicy)
    cfg = PlannerConfig(global_interval=20)
    run_episodes(scene, [HierarchicalAgent(rec, cfg)], [0], [0], NavConfig(max_actions=200))
    gaps = np.diff(rec.calls)
    assert rec.calls[0] == 0 and len(rec.calls) >= 200 // 20
    assert gaps.max() <= 20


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
            agents = [HierarchicalAgent(make(int(s))) for s in seeds]
            recs += run_episodes(scene, agents, np.full(3, t), seeds, cfg, record_trajectory=False)
        out[name] = (np.mean([r.success for r in recs]), np.mean([r.n_actions for r in recs]))
    assert out["wan"][0] >= 0.9
    assert out["wan"][0] > out["random"][0]
    assert out["wan"][1] < 0.5 * out["random"][1]


def test_vslam_finds_a_target_without_wireless():
    scene = geometric_scene("synth-A", n_tx=4)
    recs = run_episodes(scene, [HierarchicalAgent(VslamPolicy(0))], [1], [0], NavConfig())
    assert recs[0].success
