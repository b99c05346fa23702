"""``wdtgen train-pirl`` / ``wdtgen pirl-results`` end to end on a tiny budget."""

from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner

torch = pytest.importorskip("torch")
pytest.importorskip("skfmm")
pytest.importorskip("gymnasium")

from wdtgen.cli.errors import ErrorMappingGroup  # noqa: E402
from wdtgen.cli.pirl import pirl_results_cmd, train_pirl_cmd  # noqa: E402


@pytest.fixture()
def cli():
    group = ErrorMappingGroup("wdtgen")
    group.add_command(train_pirl_cmd)
    group.add_command(pirl_results_cmd)
    n = torch.get_num_threads()
    yield group
    torch.set_num_threads(n)


def test_train_smoke_resume_and_report(cli, tmp_path):
    run = tmp_path / "run"
    args = ["train-pirl", "--test-field", "--maps", "synth-A", "--smoke", "-o", str(run)]
    r = CliRunner().invoke(cli, [*args, "--max-updates", "1"])
    assert r.exit_code == 0, r.output
    assert "stopped" in r.output and (run / "checkpoint.pt").exists()
    r = CliRunner().invoke(cli, args)  # an existing run is not overwritten
    assert r.exit_code == 2 and "--resume" in r.output
    r = CliRunner().invoke(cli, [*args, "--resume"])
    assert r.exit_code == 0, r.output
    assert "finished" in r.output and (run / "pirl.pt").exists()
    for name in ("episodes.csv", "updates.csv", "tasks.csv", "config.json", "config.toml"):
        assert (run / name).stat().st_size > 0
    # the run's config.toml holds every setting, the nav and planner sections included
    from wdtgen.configuration import from_dict, load_toml
    from wdtgen.pirl.train_config import TrainConfig

    cfg = from_dict(TrainConfig, load_toml(run / "config.toml"))
    assert cfg.nav.max_actions == 400 and cfg.planner.global_interval == 25
    # the evaluation file is what `wdtgen evaluate --policy <checkpoint>` loads
    import numpy as np

    from wdtgen.nav import GlobalPolicy, NavConfig, PlannerConfig, run_policy_episodes
    from wdtgen.study.policies import policy_spec
    from wdtgen.testing.navfield import geometric_scene

    spec = policy_spec(str(run / "pirl.pt"), PlannerConfig())
    assert spec.kind == "learned" and spec.sensors == ()
    pol = spec.make(0)
    assert isinstance(pol, GlobalPolicy)
    scene = geometric_scene("synth-A", n_tx=2)
    rec = run_policy_episodes(scene, [pol], np.array([0]), np.array([0]), NavConfig(max_actions=60))
    assert rec[0].n_actions <= 60 and len(rec[0].trajectory) == rec[0].n_actions + 1
    out = tmp_path / "docs" / "results.md"
    r = CliRunner().invoke(
        cli, ["pirl-results", "--runs", str(run), "--map", "synth-A", "-o", str(out)]
    )
    assert r.exit_code == 0, r.output
    text = out.read_text()
    assert "geometric TEST field" in text and "Interpretability" in text
    assert "Sample efficiency" in text


def test_train_needs_a_data_source(cli, tmp_path):
    r = CliRunner().invoke(cli, ["train-pirl", "--maps", "synth-A", "-o", str(tmp_path / "x")])
    assert r.exit_code == 2 and "--stores" in r.output
    r = CliRunner().invoke(
        cli,
        ["train-pirl", "--stores", str(tmp_path), "--maps", "synth-A", "-o", str(tmp_path / "y")],
    )
    assert r.exit_code == 2 and "wdtgen build" in r.output


def test_goal_check_and_training_seed_spread():
    from wdtgen.study.pirl_zero_shot import goal_check, over_training_seeds

    def st(npl, succ=1.0):
        return {
            "npl": (npl, 0.1, 20),
            "success": (succ, 0.0, 20),
            "npl_success": (npl, 0.1, 20),
            "spl": (0.5, 0.0, 20),
            "episodes": 100,
            "pose_error_m": 0.1,
        }

    summary = {}
    for seed, v in ((0, 2.0), (1, 2.4), (2, 2.2)):
        for c in ("LOS", "NLOS1", "NLOS2", "all"):
            summary[(f"pirl-s{seed}", "all", c)] = st(v if c == "NLOS2" else 1.0)
    for c in ("LOS", "NLOS1", "NLOS2", "all"):
        summary[("wan", "all", c)] = st(3.0 if c == "NLOS2" else 1.0)
        summary[("no-ls", "all", c)] = st(2.3 if c == "NLOS2" else 1.0)
    groups = over_training_seeds(summary)
    mean, std, n = groups[("pirl (3 seeds)", "all", "NLOS2")]["npl"]
    assert n == 3 and mean == pytest.approx(2.2) and std == pytest.approx(np.std([2.0, 2.4, 2.2]))
    summary.update(groups)
    text = "\n".join(goal_check(summary))
    row = "| pirl (3 seeds) | 1.00 (<= 1.02) | 1.00 (<= 1.35) | 2.20 (<= 2.20) | 1.00 (>= 0.99) |"
    assert f"{row} yes |" in text
    assert "pirl (3 seeds) NPL 2.20 is better than wan 3.00" in text
    # 2.3 is within PIRL's training-seed spread (2.2 +- 0.16): not a clear ablation effect
    assert "ablation no-ls NPL 2.30 is not worse" in text
    # an ablation trained with several seeds is compared by its mean over them
    for seed, v in ((0, 2.6), (1, 2.8), (2, 2.7)):
        for c in ("LOS", "NLOS1", "NLOS2", "all"):
            summary[(f"no-snr-s{seed}", "all", c)] = st(v if c == "NLOS2" else 1.0)
    summary.update(over_training_seeds(summary))
    text = "\n".join(goal_check(summary))
    assert "ablation no-snr (3 seeds) NPL 2.70 is worse than pirl (3 seeds) 2.20" in text
