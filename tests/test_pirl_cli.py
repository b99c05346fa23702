"""``wdtgen train-pirl`` / ``wdtgen pirl-results`` end to end on a tiny budget."""

from __future__ import annotations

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
    from wdtgen.pirl.train import TrainConfig

    cfg = from_dict(TrainConfig, load_toml(run / "config.toml"))
    assert cfg.nav.max_actions == 400 and cfg.planner.global_interval == 50
    # the evaluation file is what `wdtgen evaluate --policy <checkpoint>` loads
    import numpy as np

    from wdtgen.nav import GlobalPolicy, NavConfig, PlannerConfig, run_policy_episodes
    from wdtgen.nav.testfield import geometric_scene
    from wdtgen.study.policies import policy_spec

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


def test_study_comparison_states_the_goal_check():
    from wdtgen.pirl.results import study_comparison

    def row(npl, succ=1.0):
        return {"npl_mean": npl, "success_mean": succ}

    get = {
        ("pirl", "all", "all"): row(2.0, 0.9),
        ("pirl", "all", "LOS"): row(1.1),
        ("pirl", "all", "NLOS2"): row(3.0),
        ("wan", "all", "NLOS2"): row(4.0),
        ("nprl", "all", "NLOS2"): row(2.5),
        ("oracle", "all", "NLOS2"): row(1.0),
        ("pirl-s1", "all", "all"): row(2.2, 0.8),
        ("pirl-s1", "all", "NLOS2"): row(3.5),
    }
    text = "\n".join(study_comparison(get, ["oracle", "pirl", "wan", "nprl", "pirl-s1"]))
    assert "| pirl-s1 (measured here) | - | - | 3.50 | 0.80 |" in text
    assert "(3.50)" not in text  # seed reruns are not compared with pirl
    assert "| study (reported) | 1.01 | 1.40 | 2.60 | 1.00 |" in text
    assert "| pirl (measured here) | 1.10 | - | 3.00 | 0.90 |" in text
    assert "is better than wan (4.00)" in text and "is not better than nprl (2.50)" in text
    assert "oracle" not in text.split("(the goal)")[1]
    assert study_comparison({}, ["wan"]) == []
