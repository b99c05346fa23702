"""End to end: wdtgen build on a procedural map, through xarray, rebuild and worker determinism."""

from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner

from wdtgen.cli import cli
from wdtgen.floorplan import load_floorplan, rx_grid
from wdtgen.pipeline.config import BuildConfig, TargetsConfig
from wdtgen.pipeline.targets import auto_targets, clearance_m
from wdtgen.scene import build_scene
from wdtgen.testing import store_differences
from wdtgen.trace import LOS, NLOS1, NLOS2, TraceConfig, trace

SMALL = [
    "--set",
    "rx.spacing_m=0.6",
    "--set",
    "targets.n_los=1",
    "--set",
    "targets.n_nlos1=1",
    "--set",
    "targets.n_nlos2=1",
    "--no-progress",
]


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    out = tmp_path_factory.mktemp("stores")
    r = CliRunner().invoke(
        cli, ["build", "--map", "synth-B", "-o", str(out), "--workers", "1", *SMALL]
    )
    assert r.exit_code == 0, r.output
    return out / "synth-B.zarr", r.output


def test_store_contents(built):
    import xarray as xr

    path, output = built
    assert "links" in output and "store:" in output
    ds = xr.open_zarr(path)
    assert ds.sizes["tx"] == 3 and ds.sizes["est"] == 5 and ds.sizes["path"] == 25
    ls = ds["link_state"].values
    inter = ds["path_interactions"].values
    gain = ds["path_gain_db"].values
    # link state agrees with the stored paths: LOS links hold a zero-interaction path, NLOS1 links
    # a one-interaction path and none with zero; outage links no path at all
    has = lambda n: np.any((inter == n) & np.isfinite(gain), axis=2)  # noqa: E731
    assert np.all(has(0)[ls == 0])
    assert np.all(has(1)[ls == 1]) and not np.any(has(0)[ls == 1])
    assert np.all(np.isnan(gain[ls == 3]))
    # stored paths are sorted strongest first
    g = np.where(np.isnan(gain), -1e9, gain)
    assert np.all(np.diff(g, axis=2) <= 0)
    # estimates: SNR sorted, angles in (-180, 180]
    snr = ds["est_snr_db"].values
    s = np.where(np.isnan(snr), -1e9, snr)
    assert np.all(np.diff(s, axis=2) <= 1e-4)
    aoa = ds["est_aoa_az_deg"].values
    assert np.nanmin(aoa) > -180 and np.nanmax(aoa) <= 180
    assert np.all(np.isnan(snr[ls == 3]))
    # the strongest estimated AoA points at the TX in most LOS links far enough away
    tx = ds["tx_position"].values[:, None, :2]
    rx = ds["rx_position"].values[None, :, :2]
    to_tx = np.degrees(np.arctan2(tx[..., 1] - rx[..., 1], tx[..., 0] - rx[..., 0]))
    err = np.abs((aoa[..., 0] - to_tx + 180) % 360 - 180)
    far = (np.linalg.norm(tx - rx, axis=2) > 1.0) & (ls == 0)
    assert np.median(err[far]) < 3.0
    attrs = ds.attrs
    assert attrs["complete"] is True and attrs["map_name"] == "synth-B"
    assert set(attrs["stage_timings_s"]) >= {"trace", "channel", "extract"}
    assert attrs["targets"]["mode"] == "auto"


def test_rebuild_from_store_is_bitwise_identical_with_two_workers(built, tmp_path):
    path, _ = built
    r = CliRunner().invoke(
        cli,
        ["build", "--config", str(path), "-o", str(tmp_path), "--workers", "2", "--no-progress"],
    )
    assert r.exit_code == 0, r.output
    assert store_differences(path, tmp_path / "synth-B.zarr") == []


def test_existing_store_guards(built, tmp_path):
    path, _ = built
    # same command again: nothing to do
    r = CliRunner().invoke(cli, ["build", "--map", "synth-B", "-o", str(path.parent), *SMALL])
    assert r.exit_code == 0 and "already complete" in r.output
    # another configuration into a complete store: refused with a hint
    r = CliRunner().invoke(
        cli, ["build", "--map", "synth-B", "-o", str(path.parent), *SMALL, "--seed", "5"]
    )
    assert r.exit_code == 2 and "--overwrite" in r.output


def test_auto_targets_categories():
    fp = load_floorplan("synth-C")
    scene = build_scene(fp)
    rx = rx_grid(fp)
    cfg = TargetsConfig()
    t = auto_targets(fp, scene, rx, cfg, TraceConfig())
    assert len(t.positions) == 10
    # each target's category is its traced link state from the start (reciprocity)
    start = np.array([*t.start_xy_m, cfg.height_m])
    states = trace(scene, start, t.positions, TraceConfig()).link_state
    np.testing.assert_array_equal(states, t.category)
    wanted = [LOS] * 3 + [NLOS1] * 3 + [NLOS2] * 4
    assert sum(a == b for a, b in zip(t.category, wanted)) >= 10 - len(t.report["notes"]) * 4
    assert (clearance_m(fp, t.positions[:, :2]) >= cfg.min_clearance_m).all()
    d = np.linalg.norm(t.positions[:, None, :2] - t.positions[None, :, :2], axis=2)
    assert d[np.triu_indices(10, 1)].min() > 0.3  # spread, never the same point twice


def test_tx_off_floor_exit_2(tmp_path):
    r = CliRunner().invoke(
        cli, ["build", "--map", "demo", "--tx", "0,0,1.5", "-o", str(tmp_path / "s")]
    )
    assert r.exit_code == 2 and "nearest free cell" in r.output
    assert not (tmp_path / "s").exists()


def test_config_show_round_trips(tmp_path):
    r = CliRunner().invoke(cli, ["config", "show"])
    assert r.exit_code == 0 and "[trace]" in r.output and "# [Hz]" in r.output
    p = tmp_path / "c.toml"
    p.write_text(r.output.replace("# start_xy_m = (unset)", ""))
    from wdtgen.pipeline.config import load_config_file

    assert load_config_file(p)[0] == BuildConfig()


@pytest.mark.parametrize(
    "what",
    ["link-state", "snr", "aoa", "gain", "rss", "delay-spread", "angular-spread", "paths"],
)
def test_plot_each_view(built, tmp_path, what):
    path, _ = built
    out = tmp_path / f"{what}.png"
    r = CliRunner().invoke(
        cli, ["plot", str(path), "--tx", "1", "--what", what, "--rx", "5", "-o", str(out)]
    )
    assert r.exit_code == 0, r.output
    assert out.read_bytes()[:4] == b"\x89PNG" and out.stat().st_size > 20_000
    assert [p.name for p in tmp_path.iterdir()] == [out.name]  # no temporary file left


def test_plot_bad_tx_exit_2(built, tmp_path):
    path, _ = built
    r = CliRunner().invoke(cli, ["plot", str(path), "--tx", "99", "-o", str(tmp_path / "x.png")])
    assert r.exit_code == 2 and "--tx must be in 0..2" in r.output
    assert not (tmp_path / "x.png").exists()


def test_retraced_paths_match_the_store(built):
    import xarray as xr

    from wdtgen.pipeline.build import retrace_link

    path, _ = built
    ds = xr.open_zarr(path)
    p = retrace_link(path, 1, 5)
    stored = ds["path_delay_s"].values[1, 5]
    n = int(np.isfinite(stored).sum())
    np.testing.assert_allclose(p.delay_s[0, :n], stored[:n], rtol=1e-6)


def test_inspect_and_export(built, tmp_path):
    path, _ = built
    r = CliRunner().invoke(cli, ["inspect", str(path)])
    assert r.exit_code == 0 and "complete" in r.output and "link_state" in r.output
    r = CliRunner().invoke(cli, ["export", str(path), "--format", "nyu-csv", "-o", str(tmp_path)])
    assert r.exit_code == 0, r.output
    files = sorted(p.name for p in tmp_path.glob("*_beam_search.csv"))
    assert files == [f"synth-B_Tx_{i}_beam_search.csv" for i in (1, 2, 3)]
    assert (tmp_path / "synth-B_tx_pos.csv").exists()
    header = (tmp_path / files[0]).read_text().splitlines()[0]
    assert header.startswith("lineIndex,rxPos_1,rxPos_2,rxPosInd_1,rxPosInd_2")
    assert "aoaAzResult_1" in header and "snrResult_5" in header


def test_nyu_csv_columns_have_the_documented_meanings(built, tmp_path):
    """Read an export as the public navigation code does, with docs/dataset.md's semantics."""
    import pandas as pd

    from wdtgen.pipeline.config import BuildConfig

    path, _ = built
    r = CliRunner().invoke(cli, ["export", str(path), "--format", "nyu-csv", "-o", str(tmp_path)])
    assert r.exit_code == 0, r.output
    import xarray as xr

    ds = xr.open_zarr(path)
    half = BuildConfig.from_dict(ds.attrs["config"]["build"]).channel.half_window
    tx = pd.read_csv(tmp_path / "synth-B_tx_pos.csv", index_col=0)
    np.testing.assert_allclose(tx[["x", "y", "z"]].to_numpy(), ds.tx_position.values, atol=1e-5)
    for t in range(ds.sizes["tx"]):
        df = pd.read_csv(tmp_path / f"synth-B_Tx_{t + 1}_beam_search.csv")
        state = df["linkState"].to_numpy()
        assert set(np.unique(state)) <= {0, 1, 2, 3}
        np.testing.assert_array_equal(df["los"], state == 1)
        np.testing.assert_array_equal(df["Nlos1st"], state == 2)
        live = state != 0
        pf = df[[f"peakFracResult_{i}" for i in range(1, 6)]].to_numpy()
        snr = df[[f"snrResult_{i}" for i in range(1, 6)]].to_numpy()
        valid = snr != 0
        # peakFrac = max/mean of |correlation| over the 2h+1 taps: within [1, 2h+1] where valid
        assert np.all((pf[valid] >= 1.0) & (pf[valid] <= 2 * half + 1 + 1e-4))
        assert np.all(pf[~valid] == 0) and np.all(snr[~live] == 0)
        # snrResult sorted strongest first among valid entries; angles in (-180, 180]
        s = np.where(valid, snr, -1e9)
        assert np.all(np.diff(s, axis=1) <= 1e-4)
        for col in ("aoaAzResult", "aodAzResult"):
            a = df[[f"{col}_{i}" for i in range(1, 6)]].to_numpy()[valid]
            assert np.all((a > -180) & (a <= 180))
        # a strong path stands out of its window: most LOS links have peakFrac above 3
        assert np.median(pf[state == 1, 0]) > 3.0


def test_stored_vertices_are_the_traced_interaction_points(built):
    import xarray as xr

    from wdtgen.pipeline.build import retrace_link

    path, _ = built
    ds = xr.open_zarr(path)
    for rx in (0, 5, 17):
        p = retrace_link(path, 1, rx)
        v = ds.path_vertices.values[1, rx]
        n = ds.path_interactions.values[1, rx]
        k = int(np.sum(n >= 0))
        d = v.shape[1]
        want = np.where(np.isfinite(p.points[0, :k, :d]), p.points[0, :k, :d], np.nan)
        np.testing.assert_allclose(v[:k], want, atol=1e-5)
        hops = np.isfinite(v[:k]).all(axis=-1).sum(axis=-1)
        np.testing.assert_array_equal(hops, np.maximum(n[:k], 0))
