"""Every bad input of issue 15 exits 2 with a message naming the value, and leaves no store;
damaged stores are refused by inspect --verify, plot and export (exit 2, never wrong numbers)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys

import numpy as np
import pytest
from click.testing import CliRunner

from wdtgen.cli import cli
from wdtgen.store import verify_store
from wdtgen.testing import build_synthetic_store, synthetic_build

FAST = ["--set", "rx.spacing_m=1.0", "--no-progress", "--workers", "1"]


def _leftovers(out) -> list[str]:
    return sorted(p.name for p in out.iterdir()) if out.exists() else []


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--tx", "5,-5,10"], "TX 0 z (targets.positions) = 10 m is not inside the room"),
        (["--set", "rx.height_m=5"], "rx.height_m = 5 m is not inside the room"),
        (["--set", "channel.tx_power_dbm=1e9"], "channel.tx_power_dbm must be within -60..60"),
        (["--set", "channel.tx_power_dbm=nan"], "channel.tx_power_dbm must be a finite number"),
        (["--set", "channel.rx_device=nope"], "unknown antenna device 'nope'"),
    ],
)
def test_bad_settings_exit_2_and_leave_no_store(tmp_path, args, message):
    out = tmp_path / "stores"
    r = CliRunner().invoke(cli, ["build", "--map", "demo", "-o", str(out), *FAST, *args])
    assert r.exit_code == 2, r.output
    assert message in r.output
    assert _leftovers(out) == []


def test_tx_file_with_binary_bytes_or_nan(tmp_path):
    out = tmp_path / "stores"
    binary = tmp_path / "tx.csv"
    binary.write_bytes(b"\x89PNG\r\n\x1a\n\x00\xff\xfe")
    r = CliRunner().invoke(
        cli, ["build", "--map", "demo", "--tx-file", str(binary), "-o", str(out), *FAST]
    )
    assert r.exit_code == 2 and "is not a text CSV file" in r.output
    nan = tmp_path / "nan.csv"
    nan.write_text(",x,y,z\n0,5,-5,nan\n")
    r = CliRunner().invoke(
        cli, ["build", "--map", "demo", "--tx-file", str(nan), "-o", str(out), *FAST]
    )
    assert r.exit_code == 2 and "(5, -5, nan) m is not finite" in r.output
    assert "JSON" not in r.output
    assert _leftovers(out) == []


def test_unreachable_scheduler_is_found_before_the_store(tmp_path, monkeypatch):
    pytest.importorskip("distributed")
    import wdtgen.pipeline.runner as runner

    monkeypatch.setattr(runner, "CONNECT_TIMEOUT_S", 1)
    out = tmp_path / "stores"
    r = CliRunner().invoke(
        cli,
        [
            "build",
            "--map",
            "demo",
            "--tx",
            "5,-5,1.5",
            "-o",
            str(out),
            "--scheduler",
            "tcp://127.0.0.1:9",
            *FAST,
        ],
    )
    assert r.exit_code == 2, r.output
    assert "cannot connect to the dask scheduler at 'tcp://127.0.0.1:9'" in r.output
    assert _leftovers(out) == []


def test_broken_pipe_ends_quietly():
    proc = subprocess.run(
        f"{sys.executable} -m wdtgen maps list --no-area | head -1",
        shell=True,
        capture_output=True,
        text=True,
        executable="/bin/bash",
        env={**os.environ, "WDTGEN_MAPS_DIR": ""},
    )
    assert proc.stdout.startswith("name")
    assert proc.stderr == "", proc.stderr  # no traceback, no "internal error"


# --- damaged stores -------------------------------------------------------------------------


@pytest.fixture(scope="module")
def intact(tmp_path_factory):
    path = tmp_path_factory.mktemp("intact") / "synth-room.zarr"
    build_synthetic_store(path, synthetic_build(n_tx=2, rx_per_unit=64))
    return path


def _copy(intact, tmp_path):
    dst = tmp_path / "damaged" / intact.name
    shutil.copytree(intact, dst)
    return dst


def test_intact_store_verifies(intact):
    report = verify_store(intact)
    assert report.ok and report.checksums and report.chunks_read > 0, report.format()
    r = CliRunner().invoke(cli, ["inspect", "--verify", str(intact)])
    assert r.exit_code == 0 and "intact" in r.output


def test_deleted_shard_is_reported_and_refused(intact, tmp_path):
    path = _copy(intact, tmp_path)
    os.remove(path / "est_snr_db" / "c" / "0" / "0" / "0")  # one shard: tx 0, all rx blocks
    report = verify_store(path)
    assert {(d.variable, d.kind, d.tx) for d in report.damages} == {("est_snr_db", "missing", 0)}
    assert sorted(d.block for d in report.damages) == list(range(5))
    r = CliRunner().invoke(cli, ["inspect", "--verify", str(path)])
    assert r.exit_code == 2 and "est_snr_db: tx 0, rx block 0 (rx 0..63): missing" in r.output
    r = CliRunner().invoke(cli, ["inspect", str(path)])  # the quick check sees it too
    assert "DAMAGED" in r.output and "complete, 30/30" not in r.output
    r = CliRunner().invoke(cli, ["plot", str(path), "--what", "snr", "-o", str(tmp_path / "p.png")])
    assert r.exit_code == 2 and "est_snr_db" in r.output and not (tmp_path / "p.png").exists()
    out = tmp_path / "csv"
    r = CliRunner().invoke(cli, ["export", str(path), "--format", "nyu-csv", "-o", str(out)])
    assert r.exit_code == 2 and "est_snr_db" in r.output and _leftovers(out) == []
    # tx 1 is intact: its plot still works
    r = CliRunner().invoke(
        cli, ["plot", str(path), "--what", "snr", "--tx", "1", "-o", str(tmp_path / "p1.png")]
    )
    assert r.exit_code == 0, r.output


def test_corrupt_bytes_are_reported_and_refused(intact, tmp_path):
    path = _copy(intact, tmp_path)
    shard = path / "link_state" / "c" / "1" / "0"
    data = bytearray(shard.read_bytes())
    data[10] ^= 0xFF  # inside the first chunk of tx 1
    shard.write_bytes(bytes(data))
    report = verify_store(path)
    assert [(d.variable, d.kind, d.tx, d.block) for d in report.damages] == [
        ("link_state", "corrupt", 1, 0)
    ]
    r = CliRunner().invoke(cli, ["plot", str(path), "--tx", "1", "-o", str(tmp_path / "p.png")])
    assert r.exit_code == 2 and "checksum mismatch" in r.output
    assert "Traceback" not in r.output and "asyncio" not in r.output
    r = CliRunner().invoke(cli, ["export", str(path), "--format", "mat", "-o", str(tmp_path / "m")])
    assert r.exit_code == 2 and _leftovers(tmp_path / "m") == []
    # a damaged shard index
    path2 = _copy(intact, tmp_path / "two")
    shard = path2 / "path_gain_db" / "c" / "0" / "0" / "0"
    data = bytearray(shard.read_bytes())
    data[-6] ^= 0x01
    shard.write_bytes(bytes(data))
    kinds = {(d.variable, d.kind) for d in verify_store(path2).damages}
    assert kinds == {("path_gain_db", "corrupt")}


def test_unit_marked_done_with_padding_data(intact, tmp_path):
    """A chunk rewritten as all padding (present, valid checksum) is caught by the value rules."""
    import zarr

    path = _copy(intact, tmp_path)
    with zarr.config.set({"array.write_empty_chunks": True}):
        arr = zarr.open_array(str(path / "path_gain_db"), mode="r+")
        arr[0, 64:128] = np.nan
    report = verify_store(path)
    found = {(d.variable, d.kind, d.tx, d.block) for d in report.damages}
    assert ("path_gain_db", "padding", 0, 1) in found, report.format()
    assert all(d.tx == 0 and d.block == 1 for d in report.damages)


def test_unit_with_no_detected_path_is_stored_not_missing(intact, tmp_path):
    """A unit whose estimates are all NaN (no path detected in a block of receivers, common in
    higher-order NLOS) is written as a chunk, so that it verifies intact: zarr skips chunks equal
    to the fill value unless the *array handle* was opened to write them."""
    import zarr

    from wdtgen.store import open_group
    from wdtgen.store.schema import UNIT_VARIABLES
    from wdtgen.store.write import UnitWriter

    path = _copy(intact, tmp_path)
    group = zarr.open_group(str(path), mode="r")
    rx = slice(64, 128)
    arrays = {n: np.asarray(group[n][1, rx]) for n in UNIT_VARIABLES}
    for n in (n for n in UNIT_VARIABLES if n.startswith("est_")):
        arrays[n] = np.full_like(arrays[n], np.nan)
    with UnitWriter(open_group(path, "r+")) as writer:
        writer.write(1, rx, arrays)
    report = verify_store(path)
    assert report.ok, report.format()
    assert np.isnan(zarr.open_group(str(path), mode="r")["est_snr_db"][1, rx]).all()


def test_set_none_unsets_an_optional_setting():
    from wdtgen.configuration import parse_overrides, parse_value
    from wdtgen.pipeline.config import BuildConfig

    assert parse_value("none") is None and parse_value("NULL") is None
    assert parse_value("12.5") == 12.5 and parse_value("wan") == "wan"
    cfg = BuildConfig().replace(parse_overrides(["extract.detect_db=none"]))
    assert cfg.extract.detect_db is None
