"""`wdtgen export --format nyu-csv` and `wdtgen inspect`."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from wdtgen.cli.export import export_command
from wdtgen.cli.inspect import inspect_command
from wdtgen.errors import OutputError, StoreError
from wdtgen.pipeline.runner import run_units
from wdtgen.store import create_store, open_dataset
from wdtgen.store.export import export_nyu_csv, nyu_columns
from wdtgen.testing import build_synthetic_store, synthetic_build


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    build = synthetic_build(n_tx=2, rx_per_unit=64)
    path = tmp_path_factory.mktemp("export") / "synth-room.zarr"
    build_synthetic_store(path, build)
    return build, path


def test_nyu_csv_layout_and_values(tmp_path, built):
    build, path = built
    files = export_nyu_csv(path, tmp_path / "csv")
    assert [f.name for f in files] == [
        "synth-room_Tx_1_beam_search.csv",
        "synth-room_Tx_2_beam_search.csv",
        "synth-room_tx_pos.csv",
    ]
    ds = open_dataset(path)
    # {map}_tx_pos.csv: the layout of the published Bowlus_tx_pos.csv (",x,y,z", 0-based index)
    pos = pd.read_csv(files[-1], index_col=0)
    assert list(pos.columns) == ["x", "y", "z"] and list(pos.index) == [0, 1]
    np.testing.assert_allclose(pos.to_numpy(), ds.tx_position.values, atol=1e-6)
    for t, f in enumerate(files[:-1]):
        header = f.read_text().splitlines()[0].split(",")
        assert header == nyu_columns(5)
        assert header[:8] == [
            "lineIndex",
            "rxPos_1",
            "rxPos_2",
            "rxPosInd_1",
            "rxPosInd_2",
            "los",
            "linkState",
            "Nlos1st",
        ]
        assert header[-1] == "peakFracResult_5" and "aoaAzResult_1" in header
        df = pd.read_csv(f)  # as the public navigation code reads it
        assert len(df) == ds.sizes["rx"]
        np.testing.assert_array_equal(df["lineIndex"], np.arange(1, len(df) + 1))
        np.testing.assert_allclose(df["rxPos_1"], ds.rx_position.values[:, 0], atol=1e-6)
        np.testing.assert_allclose(df["rxPos_2"], ds.rx_position.values[:, 1], atol=1e-6)
        np.testing.assert_array_equal(df["rxPosInd_1"], ds.rx_grid_index.values[:, 0] + 1)
        np.testing.assert_array_equal(df["rxPosInd_2"], ds.rx_grid_index.values[:, 1] + 1)
        ls = ds.link_state.values[t]
        expected = np.select([ls == 0, ls == 1, ls == 2, ls == 3], [1, 2, 3, 0])
        np.testing.assert_array_equal(df["linkState"], expected)
        np.testing.assert_array_equal(df["los"], ls == 0)
        np.testing.assert_array_equal(df["Nlos1st"], ls == 1)
        pairs = {"aoaAzResult": "est_aoa_az_deg", "aodAzResult": "est_aod_az_deg"}
        pairs |= {"snrResult": "est_snr_db", "peakFracResult": "est_peak_frac"}
        for prefix, var in pairs.items():
            got = df[[f"{prefix}_{i}" for i in range(1, 6)]].to_numpy()
            want = np.nan_to_num(ds[var].values[t].astype(np.float64), nan=0.0)
            want[ls == 3] = 0.0
            np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-6)
        assert np.isfinite(df.to_numpy()).all()  # no NaN: readers take max() of SNR columns
        assert (df.loc[df["linkState"] == 0, "snrResult_1"] == 0).all()


def test_export_refuses_to_overwrite(tmp_path, built):
    _, path = built
    export_nyu_csv(path, tmp_path)
    with pytest.raises(OutputError, match="--overwrite"):
        export_nyu_csv(path, tmp_path)
    export_nyu_csv(path, tmp_path, overwrite=True)
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_export_cli(tmp_path, built):
    _, path = built
    out = tmp_path / "o"
    res = CliRunner().invoke(export_command, [str(path), "--format", "nyu-csv", "-o", str(out)])
    assert res.exit_code == 0, res.output
    assert "wrote 3 nyu-csv files" in res.output
    res = CliRunner().invoke(export_command, [str(path), "-o", str(out)])
    assert isinstance(res.exception, OutputError)
    res = CliRunner().invoke(export_command, [str(path), "--format", "parquet", "-o", str(out)])
    assert res.exit_code == 2 and "nyu-csv" in res.output


def test_inspect_cli(built):
    build, path = built
    res = CliRunner().invoke(inspect_command, [str(path)])
    assert res.exit_code == 0, res.output
    assert "complete" in res.output and "INCOMPLETE" not in res.output
    ds = open_dataset(path)
    los = int((ds.link_state.values == 0).sum())
    assert f"LOS {los} (" in res.output
    for name in ("path_gain_db", "est_snr_db", "floor_map", "unit_done"):
        assert name in res.output
    assert "kB in" in res.output or "MB in" in res.output
    res = CliRunner().invoke(inspect_command, [str(path), "--json"])
    summary = json.loads(res.output)
    assert summary["complete"] is True and summary["size_bytes"] > 0
    assert summary["link_state_counts"]["LOS"] == los
    assert summary["attributes"]["config"] == json.loads(json.dumps(build.config))
    assert summary["dims"]["tx"] == 2


def test_inspect_incomplete_and_foreign(tmp_path):
    build = synthetic_build(n_tx=1, room_m=(3.0, 2.0), rx_per_unit=32)
    path = tmp_path / "half.zarr"
    create_store(path, build.layout, build.config, build.attrs, build.static)
    run_units(path, build.units()[:1], build.compute, progress=False)
    res = CliRunner().invoke(inspect_command, [str(path), "--json"])
    summary = json.loads(res.output)
    assert summary["complete"] is False and summary["units_done"] == 1
    assert sum(summary["link_state_counts"].values()) == 32
    res = CliRunner().invoke(inspect_command, [str(path)])
    assert "INCOMPLETE" in res.output and "run the same `wdtgen build` command" in res.output
    res = CliRunner().invoke(export_command, [str(path), "-o", str(tmp_path / "x")])
    assert isinstance(res.exception, StoreError)
    res = CliRunner().invoke(inspect_command, [str(tmp_path / "nothing.zarr")])
    assert isinstance(res.exception, StoreError)
