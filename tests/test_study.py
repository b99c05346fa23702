"""The study protocol: NPL / SPL / success on hand-made episodes, aggregation over seeds, the
evaluate command and its bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wdtgen.nav.records import EpisodeRecord
from wdtgen.study.metrics import episode_row, npl, spl, summarise


def _record(actions, success, path, shortest=4.0, seed=0, category=0, map_name="m"):
    return EpisodeRecord(
        map_name, 0, seed, category, success, actions, path, shortest, pose_error_m=0.1
    )


def test_npl_and_spl_by_hand():
    assert npl(30, 20) == 1.5
    assert math.isnan(npl(5, 0))
    # an L-shaped drive: 3 m + 4 m travelled where the geodesic is 5 m
    traj = np.array([[0, 0], [3, 0], [3, 4]], float)
    travelled = float(np.sum(np.hypot(*np.diff(traj, axis=0).T)))
    assert spl(True, 5.0, travelled) == pytest.approx(5 / 7)
    assert spl(False, 5.0, travelled) == 0.0
    assert spl(True, 5.0, 4.9) == 1.0  # never above 1 (shortcut inside the success disc)


def test_three_figures_mean_and_std_over_seeds():
    rows = []
    # seed 0: both targets at 2x the oracle; seed 1: 1x, and a failure at the cap (100x)
    for seed, eps in ((0, ((2.0, True), (2.0, True))), (1, ((1.0, True), (100.0, False)))):
        for i, (ratio, ok) in enumerate(eps):
            rec = _record(int(20 * ratio), ok, 5.0 * ratio, shortest=5.0, seed=seed, category=i)
            rows.append(episode_row("p", "baseline", rec, 20))
    s = summarise(rows)
    a = s[("p", "m", "all")]
    assert a["success"][:2] == (0.75, 0.25)  # per seed 1.0 and 0.5
    assert a["npl"][0] == pytest.approx((2.0 + 50.5) / 2)  # the failure counts at its actions
    assert a["npl_success"][0] == pytest.approx((2.0 + 1.0) / 2)  # successful episodes only
    assert a["episodes"] == 4 and a["pose_error_m"] == pytest.approx(0.1)
    los = s[("p", "all", "LOS")]
    assert los["npl"][:2] == (pytest.approx(1.5), pytest.approx(0.5))
    nlos1 = s[("p", "m", "NLOS1")]
    assert nlos1["npl_success"][2] == 1  # the seed whose NLOS1 episode failed is left out


def test_failed_episode_counts_its_actions():
    row = episode_row("p", "baseline", _record(2000, False, 100.0), 40)
    assert row["npl"] == 50.0 and row["spl"] == 0.0 and row["success"] == 0


def _cli(args):
    from click.testing import CliRunner

    from wdtgen.cli.app import cli

    return CliRunner().invoke(cli, ["evaluate", *args])


def test_evaluate_command_writes_tables_plots_and_its_config(tmp_path):
    pytest.importorskip("gymnasium")
    pytest.importorskip("skfmm")
    pytest.importorskip("matplotlib")
    out = tmp_path / "res"
    r = _cli(
        [
            "--policy",
            "oracle",
            "--policy",
            "heading-oracle",
            "--policy",
            "vslam",
            "--test-field",
            "--maps",
            "synth-A",
            "--seeds",
            "2",
            "--set",
            "n_targets=3",
            "--max-actions",
            "300",
            "--no-progress",
            "-o",
            str(out),
        ]
    )
    assert r.exit_code == 0, r.output
    for name in (
        "episodes.csv",
        "summary.csv",
        "results.md",
        "config.toml",
        "npl_spl.png",
        "trajectories_synth-A.png",
    ):
        assert (out / name).stat().st_size > 0
    md = (out / "results.md").read_text()
    assert "TEST field" in md and "| oracle | 1.00 ± 0.00" in md
    assert "heading-oracle (diagnostic)" in md and "Definitions" in md
    import csv

    rows = list(csv.DictReader((out / "episodes.csv").open()))
    assert len(rows) == 3 * 3 * 2
    assert {r["kind"] for r in rows} == {"oracle", "diagnostic", "baseline"}
    from wdtgen.configuration import from_dict, load_toml
    from wdtgen.study import EvalConfig

    cfg = from_dict(EvalConfig, load_toml(out / "config.toml"))
    assert cfg.nav.max_actions == 300 and cfg.n_targets == 3 and cfg.seeds == 2
    # rerun from the written config: the same episodes
    r = _cli(["--config", str(out / "config.toml"), "--no-progress", "-o", str(tmp_path / "b")])
    assert r.exit_code == 0, r.output
    assert (tmp_path / "b" / "episodes.csv").read_text() == (out / "episodes.csv").read_text()


def test_evaluate_trains_one_classifier_for_wan_and_wan_aoa(tmp_path):
    pytest.importorskip("skfmm")
    pytest.importorskip("matplotlib")
    out = tmp_path / "res"
    args = ["--policy", "oracle", "--policy", "wan", "--policy", "wan-aoa", "--test-field"]
    args += ["--maps", "synth-A", "--train-maps", "synth-B", "--seeds", "1", "--set", "n_targets=2"]
    args += ["--max-actions", "200"]
    r = _cli([*args, "--no-progress", "-o", str(out)])
    assert r.exit_code == 0, r.output
    assert "wan-aoa: link-state classifier hold-out accuracy" in r.output
    from wdtgen.nav import PlannerConfig
    from wdtgen.study.policies import policy_spec
    from wdtgen.testing.navfield import geometric_scene

    calls, trained = [], {}
    train = lambda: calls.append(1) or [geometric_scene("synth-B", n_tx=2)]  # noqa: E731
    a = policy_spec("wan", PlannerConfig(), train, trained=trained)
    b = policy_spec("wan-aoa", PlannerConfig(), train, trained=trained)
    assert len(calls) == 1 and a.info["model"] is b.info["model"]  # trained once, shared
    import csv

    rows = list(csv.DictReader((out / "episodes.csv").open()))
    assert {r["policy"] for r in rows} == {"oracle", "wan", "wan-aoa"}
    assert {r["kind"] for r in rows if r["policy"].startswith("wan")} == {"baseline"}
    # wan-aoa without training maps is refused like wan
    from wdtgen.errors import ConfigError

    with pytest.raises(ConfigError, match="training maps"):
        policy_spec("wan-aoa", PlannerConfig())


def test_evaluate_bad_input_exits_2_before_any_compute_and_writes_nothing(tmp_path):
    pytest.importorskip("skfmm")
    r = _cli(["--policy", "no-such-policy", "--test-field", "-o", str(tmp_path / "a")])
    assert r.exit_code == 2 and "unknown policy" in r.output
    assert not (tmp_path / "a").exists()
    r = _cli(
        [
            "--policy",
            "oracle",
            "--stores",
            str(tmp_path / "none"),
            "--maps",
            "synth-A",
            "-o",
            str(tmp_path / "b"),
        ]
    )
    assert r.exit_code == 2 and "no store" in r.output
    assert not (tmp_path / "b").exists()
    blocker = tmp_path / "file"
    blocker.write_text("x")
    r = _cli(["--policy", "oracle", "--test-field", "--maps", "synth-A", "-o", str(blocker)])
    assert r.exit_code == 2 and "is a file" in r.output
    r = _cli(
        [
            "--policy",
            "oracle",
            "--test-field",
            "--set",
            "nav.robot_radius_m=-1",
            "-o",
            str(tmp_path / "c"),
        ]
    )
    assert r.exit_code == 2 and "robot_radius_m" in r.output


def test_evaluate_refuses_a_store_without_targets_or_a_damaged_one(tmp_path):
    pytest.importorskip("zarr")
    pytest.importorskip("skfmm")
    import shutil

    import zarr

    from wdtgen.pipeline import build_store

    stores = tmp_path / "stores"
    build_store("synth-C", stores / "synth-C.zarr", _tiny_build(), workers=1, progress=False)
    bad = tmp_path / "bad"
    shutil.copytree(stores, bad)
    g = zarr.open_group(str(bad / "synth-C.zarr"), mode="r+")
    attrs = dict(g.attrs)
    attrs.pop("targets")
    g.attrs.clear()
    g.attrs.update(attrs)
    r = _cli(
        [
            "--policy",
            "oracle",
            "--stores",
            str(bad),
            "--maps",
            "synth-C",
            "--seeds",
            "1",
            "-o",
            str(tmp_path / "o1"),
        ]
    )
    assert r.exit_code == 2 and "targets" in r.output and not (tmp_path / "o1").exists()
    damaged = tmp_path / "damaged"
    shutil.copytree(stores, damaged)
    shard = next(
        p
        for p in (damaged / "synth-C.zarr" / "est_snr_db").rglob("*")
        if p.is_file() and p.name != "zarr.json"
    )
    shard.unlink()
    r = _cli(
        [
            "--policy",
            "oracle",
            "--stores",
            str(damaged),
            "--maps",
            "synth-C",
            "--seeds",
            "1",
            "-o",
            str(tmp_path / "o2"),
        ]
    )
    assert r.exit_code == 2 and "est_snr_db" in r.output
    r = _cli(
        [
            "--policy",
            "oracle",
            "--stores",
            str(stores),
            "--maps",
            "synth-C",
            "--seeds",
            "1",
            "--no-progress",
            "-o",
            str(tmp_path / "o3"),
        ]
    )
    assert r.exit_code == 0, r.output


def _tiny_build():
    from wdtgen.pipeline import BuildConfig

    return BuildConfig().replace(
        {"rx.spacing_m": 0.6, "targets.n_los": 1, "targets.n_nlos1": 1, "targets.n_nlos2": 1}
    )
