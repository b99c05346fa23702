"""PIRL training: PPO improves a tiny task; checkpoint save / resume continues identically;
the trained network loads as a wdtgen.nav GlobalPolicy."""

from __future__ import annotations

import csv

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("skfmm")

from wdtgen.errors import ConfigError, InputError  # noqa: E402
from wdtgen.nav import NavConfig  # noqa: E402
from wdtgen.pirl.model import NetConfig  # noqa: E402
from wdtgen.pirl.policy import PIRLPolicy  # noqa: E402
from wdtgen.pirl.ppo import PPOConfig, gae  # noqa: E402
from wdtgen.pirl.rewards import RewardConfig  # noqa: E402
from wdtgen.pirl.tasks import build_schedule  # noqa: E402
from wdtgen.pirl.train import Trainer  # noqa: E402
from wdtgen.pirl.train_config import TrainConfig  # noqa: E402
from wdtgen.testing.navfield import room_scene as open_room_scene  # noqa: E402


@pytest.fixture(autouse=True)
def _one_thread():
    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)


def _room():
    return open_room_scene(targets_xy=((5.0, 3.0), (3.0, 5.0)), start_xy=(1.0, 1.0))


def _cfg(**kw) -> TrainConfig:
    base = dict(
        maps=("test-room",),
        test_field=True,
        targets_per_map=2,
        max_episodes=12,
        success_window=10,
        success_needed=10,
        n_envs=4,
        checkpoint_every=1,
        ppo=PPOConfig(rollout_steps=48),
        nav=NavConfig(max_actions=300),
        net=NetConfig(prior_logit=0.0),  # the uniform start: what PPO learns is visible
    )
    base.update(kw)
    return TrainConfig(**base)


def _expected_cos(net, scene, tx=0) -> float:
    pol = PIRLPolicy(net)
    w = scene.wireless(np.int64(tx), scene.start_pose[:2])
    p, _ = pol.distribution({"wireless": w})
    return float(p @ np.cos(pol._bins - np.radians(w[0, 1])))


def test_gae_matches_discounted_returns_when_lambda_is_one():
    r = np.array([1.0, 0.0, 2.0])
    v = np.array([0.5, 0.2, 0.1])
    adv, ret = gae(r, v, bootstrap=0.3, gamma=0.9, lam=1.0)
    expect = [1 + 0.9 * 0 + 0.81 * 2 + 0.729 * 0.3, 0 + 0.9 * 2 + 0.81 * 0.3, 2 + 0.9 * 0.3]
    assert ret == pytest.approx(expect)
    assert adv == pytest.approx(np.array(expect) - v)


def test_ppo_improves_a_tiny_task(tmp_path):
    """One LOS target in an open room: heading towards the AoA is what pays. Within ~100 episodes
    the policy's expected alignment with the AoA at the start rises from ~0 and so does the
    episode return."""
    sc = open_room_scene(targets_xy=((5.0, 3.0),), start_xy=(1.0, 1.0))
    cfg = _cfg(
        targets_per_map=1,
        max_episodes=100,
        ppo=PPOConfig(rollout_steps=64),
        random_start=False,
        nav=NavConfig(max_actions=200),
    )
    tr = Trainer(cfg, tmp_path / "run", scenes={"test-room": sc})
    before = _expected_cos(tr.net, sc)
    tr.train()
    after = _expected_cos(tr.net, sc)
    assert abs(before) < 0.05
    assert after > 0.15, (before, after)
    rows = list(csv.DictReader((tmp_path / "run" / "episodes.csv").open()))
    ret = np.array([float(r["return"]) for r in rows])
    ok = np.array([int(r["success"]) for r in rows])
    assert len(rows) == 100 or ok[-10:].all()  # the cap, or solved (10 of the last 10)
    n = min(30, len(rows) // 3)
    assert ret[-n:].mean() > ret[:n].mean()  # PPO raised the return it maximises
    # the evaluation file is a GlobalPolicy of wdtgen.nav
    from wdtgen.nav import GlobalPolicy
    from wdtgen.pirl import load_policy

    pol = load_policy(tmp_path / "run" / "pirl.pt")
    assert isinstance(pol, GlobalPolicy) and pol.deterministic and pol.sensors == ()
    pol.reset()
    w = sc.wireless(np.int64(0), sc.start_pose[:2])
    heading, ls = pol.act({"wireless": w})
    assert 0.0 <= heading < 2 * np.pi and ls in (0, 1, 2)
    pol.reset()
    assert pol.act({"wireless": w}) == (heading, ls)  # deterministic: the arg max


def _read(path):
    return list(csv.reader(path.open()))


def test_checkpoint_resume_continues_identically(tmp_path):
    sc = _room()
    cfg = _cfg(rotation=True)  # rotation stages too
    full = Trainer(cfg, tmp_path / "full", scenes={"test-room": sc})
    full.train()
    part = Trainer(cfg, tmp_path / "part", scenes={"test-room": sc})
    part.train(max_updates=3)  # "interrupted" after the 3rd update
    assert part.state["stage"] < len(part.schedule)
    # rows written after the checkpoint must be dropped on resume: fake a crash mid-batch
    with (tmp_path / "part" / "episodes.csv").open("a") as f:
        f.write("garbage,row\n")
    resumed = Trainer(cfg, tmp_path / "part", resume=True, scenes={"test-room": sc})
    assert resumed.state["updates"] == 3
    resumed.train()
    a, b = full.net.state_dict(), resumed.net.state_dict()
    assert all(torch.equal(a[k], b[k]) for k in a)
    for name in ("episodes.csv", "tasks.csv"):
        assert _read(tmp_path / "full" / name) == _read(tmp_path / "part" / name)
    ua, ub = _read(tmp_path / "full" / "updates.csv"), _read(tmp_path / "part" / "updates.csv")
    sec = ua[0].index("seconds")
    assert [r[:sec] for r in ua] == [r[:sec] for r in ub]
    # a finished run resumes as a no-op; an existing run is not overwritten silently
    again = Trainer(cfg, tmp_path / "part", resume=True, scenes={"test-room": sc})
    assert again.train()["updates"] == full.state["updates"]
    with pytest.raises(InputError, match="--resume"):
        Trainer(cfg, tmp_path / "full", scenes={"test-room": sc})
    with pytest.raises(ConfigError, match="another configuration"):
        Trainer(_cfg(seed=1), tmp_path / "full", resume=True, scenes={"test-room": sc})


def test_schedule_orders_targets_by_category_and_rotates(tmp_path):
    sc = open_room_scene(
        targets_xy=((5.0, 3.0), (3.0, 5.0), (5.0, 5.0)),
        link_state_fn=lambda t, xy: np.full(len(xy), [2, 0, 1][t]),
    )
    tr = Trainer(_cfg(targets_per_map=3), tmp_path / "r", scenes={"test-room": sc})
    assert [(t, c) for _, t, c in tr.tasks] == [(1, 0), (2, 1), (0, 2)]
    assert [p for _, p in tr.schedule] == ["main"] * 3  # rotation only for nprl by default
    s = build_schedule(4, rotation=True, seed=0)
    main = [i for i, (_, p) in enumerate(s) if p == "main"]
    assert [s[i][0] for i in main] == [0, 1, 2, 3]
    # after task k, floor((k + 1) / 2) distinct finished tasks are revisited
    for k, i in enumerate(main):
        nxt = main[k + 1] if k + 1 < len(main) else len(s)
        rot = [t for t, _ in s[i + 1 : nxt]]
        assert len(rot) == ((k + 1) // 2 if k >= 1 else 0)
        assert len(set(rot)) == len(rot) and all(t <= k for t in rot)
    assert TrainConfig(maps=("m",), test_field=True, reward=RewardConfig(kind="nprl")).use_rotation


def test_task_ends_on_success_criterion(tmp_path):
    """A target 0.3 m from the fixed start is reached at once: the task stops after 6 episodes."""
    sc = open_room_scene(targets_xy=((1.3, 1.0),), start_xy=(1.0, 1.0))
    cfg = _cfg(targets_per_map=1, max_episodes=50, success_needed=6, n_envs=2, random_start=False)
    tr = Trainer(cfg, tmp_path / "r", scenes={"test-room": sc})
    tr.train()
    rows = list(csv.DictReader((tmp_path / "r" / "tasks.csv").open()))
    assert rows[0]["episodes"] == "6" and rows[0]["solved"] == "1"
