"""The build lock: a second build exits 2 naming the holder; a kill -9 leaves a lock that the
next build takes over."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest
from click.testing import CliRunner

from wdtgen.cli import cli
from wdtgen.errors import StoreError
from wdtgen.store.lock import build_lock, lock_path, read_holder

HOLD = """
import sys, time
from wdtgen.store.lock import build_lock
with build_lock(sys.argv[1]):
    print("HELD", flush=True)
    time.sleep(60)
"""


def _holder(tmp_path, store):
    script = tmp_path / "hold.py"
    script.write_text(HOLD)
    proc = subprocess.Popen([sys.executable, str(script), str(store)], stdout=subprocess.PIPE)
    assert proc.stdout.readline().strip() == b"HELD"
    return proc


def test_second_build_is_refused_naming_the_holder_and_a_killed_lock_is_taken_over(tmp_path):
    store = tmp_path / "demo.zarr"
    proc = _holder(tmp_path, store)
    try:
        with pytest.raises(StoreError, match=f"pid {proc.pid} on") as err:
            with build_lock(store):
                pass
        assert "another build is writing" in str(err.value)
        # the CLI: exit 2, the holder in the message, nothing created
        r = CliRunner().invoke(
            cli,
            [
                "build",
                "--map",
                "demo",
                "-o",
                str(tmp_path),
                "--set",
                "rx.spacing_m=1.0",
                "--no-progress",
            ],
        )
        assert r.exit_code == 2, r.output
        assert f"pid {proc.pid}" in r.output and "another build is writing" in r.output
        assert not store.exists()
    finally:
        os.kill(proc.pid, signal.SIGKILL)  # as a crashed build: the lock file stays behind
        proc.wait()
    assert lock_path(store).exists() and read_holder(store)["pid"] == proc.pid
    notes = []
    with build_lock(store, on_stale=notes.append):
        assert read_holder(store)["pid"] == os.getpid()
    assert len(notes) == 1 and f"pid {proc.pid}" in notes[0] and "stale" in notes[0]
    assert not lock_path(store).exists()  # released: removed


def test_lock_is_reentrant_and_released_on_error(tmp_path):
    store = tmp_path / "r.zarr"
    with pytest.raises(RuntimeError):
        with build_lock(store):
            with build_lock(store):  # run_build -> run_units
                assert json.loads(lock_path(store).read_text())["pid"] == os.getpid()
            raise RuntimeError("build failed")
    assert not lock_path(store).exists()
    t0 = time.perf_counter()
    with build_lock(store):
        pass
    assert time.perf_counter() - t0 < 1.0
