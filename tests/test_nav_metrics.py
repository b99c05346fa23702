"""NPL / SPL / success on hand-made trajectories, aggregation, tables and the evaluate command."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wdtgen.nav.agents import EpisodeRecord
from wdtgen.nav.metrics import episode_row, markdown_table, npl, spl, summarise


def _record(actions, success, path, shortest=4.0, seed=0, category=0, map_name="m"):
    traj = np.zeros((actions + 1, 2))
    return EpisodeRecord(map_name, 0, seed, category, success, actions, path, shortest, traj)


def test_npl_and_spl_by_hand():
    assert npl(30, 20) == 1.5
    assert math.isnan(npl(5, 0))
    # an L-shaped drive: 3 m + 4 m travelled where the geodesic is 5 m
    traj = np.array([[0, 0], [3, 0], [3, 4]], float)
    travelled = float(np.sum(np.hypot(*np.diff(traj, axis=0).T)))
    assert spl(True, 5.0, travelled) == pytest.approx(5 / 7)
    assert spl(False, 5.0, travelled) == 0.0
    assert spl(True, 5.0, 4.9) == 1.0  # never above 1 (shortcut inside the success disc)


def test_episode_rows_and_summary_mean_std_over_seeds():
    rows = []
    # seed 0: both targets take 2x the oracle; seed 1: 1x and 3x -> per-seed means 2.0 and 2.0
    for seed, ratios in ((0, (2.0, 2.0)), (1, (1.0, 3.0))):
        for i, r in enumerate(ratios):
            rec = _record(int(20 * r), True, 5.0 * r, shortest=5.0, seed=seed, category=i)
            rows.append(episode_row("p", rec, 20))
    s = summarise(rows)
    mean, std, n = s[("p", "m", "all")]["npl"]
    assert (mean, std, n) == (2.0, 0.0, 4)
    mean, std, _ = s[("p", "m", "NLOS1")]["npl"]  # category 1: ratios 2.0 and 3.0 over seeds
    assert mean == pytest.approx(2.5) and std == pytest.approx(0.5)
    mean, _, _ = s[("p", "all", "LOS")]["spl"]
    assert mean == pytest.approx((0.5 + 1.0) / 2)
    assert s[("p", "m", "all")]["success"][0] == 1.0
    table = markdown_table(s, "npl")
    lines = table.splitlines()
    assert lines[0].startswith("| policy | m LOS | m NLOS1 | m all |")
    assert lines[2].startswith("| p | 1.50 ± 0.50 | 2.50 ± 0.50 | 2.00 ± 0.00 |")


def test_failed_episode_counts_its_actions():
    row = episode_row("p", _record(2000, False, 100.0), 40)
    assert row["npl"] == 50.0 and row["spl"] == 0.0 and row["success"] == 0


def test_evaluate_command_writes_tables_and_plots(tmp_path):
    pytest.importorskip("gymnasium")
    pytest.importorskip("skfmm")
    pytest.importorskip("matplotlib")
    from click.testing import CliRunner

    from wdtgen.cli.evaluate import evaluate_cmd

    out = tmp_path / "res"
    args = [
        "--policy",
        "oracle",
        "--policy",
        "vslam",
        "--maps",
        "synth-A",
        "--seeds",
        "2",
        "--targets",
        "4",
        "--max-actions",
        "300",
        "-o",
        str(out),
    ]
    r = CliRunner().invoke(evaluate_cmd, args, catch_exceptions=False)
    assert r.exit_code == 0, r.output
    for name in (
        "episodes.csv",
        "summary.csv",
        "results.md",
        "npl_spl.png",
        "trajectories_synth-A.png",
    ):
        assert (out / name).stat().st_size > 0
    md = (out / "results.md").read_text()
    assert "TEST field" in md and "| oracle | 1.00 ± 0.00" in md
    import csv

    rows = list(csv.DictReader((out / "episodes.csv").open()))
    assert len(rows) == 2 * 4 * 2
    assert {r["policy"] for r in rows} == {"oracle", "vslam"}


def test_evaluate_rejects_unknown_policy(tmp_path):
    pytest.importorskip("skfmm")
    from wdtgen.errors import ConfigError
    from wdtgen.nav.evaluate import policy_spec

    with pytest.raises(ConfigError, match="unknown policy"):
        policy_spec("no-such-policy")
    with pytest.raises(ConfigError, match="training maps"):
        policy_spec("wan")
