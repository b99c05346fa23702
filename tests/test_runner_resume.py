"""Resumable, deterministic unit runner: kill -9 and resume, worker-count determinism, seeds."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from wdtgen.channel import link_seeds
from wdtgen.errors import ConfigError, StoreError
from wdtgen.pipeline.runner import run_units
from wdtgen.pipeline.units import Unit, make_units, unit_seed
from wdtgen.store import UnitWriter, create_store, mark_complete, store_status
from wdtgen.testing import build_synthetic_store, store_differences, synthetic_build

BUILD_KW = dict(n_tx=3, room_m=(6.0, 4.5), rx_per_unit=32)  # 300 receivers -> 3 x 10 units


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """An uninterrupted in-process build."""
    build = synthetic_build(**BUILD_KW)
    path = tmp_path_factory.mktemp("ref") / "synth-room.zarr"
    build_synthetic_store(path, build, workers=1)
    return build, path


SCRIPT = """
import sys, time
from wdtgen.pipeline.runner import run_units
from wdtgen.testing import synthetic_build
from wdtgen.store import create_store

class Slow:
    def __init__(self, fn, delay):
        self.fn, self.delay = fn, delay
    def __call__(self, unit):
        time.sleep(self.delay)
        return self.fn(unit)

if __name__ == "__main__":
    path, delay, workers = sys.argv[1], float(sys.argv[2]), int(sys.argv[3])
    b = synthetic_build(**{kw})
    create_store(path, b.layout, b.config, b.attrs, b.static)
    run_units(path, b.units(), Slow(b.compute, delay), workers=workers, progress=False)
    print("FINISHED")
"""


def _start_and_kill(script, path, delay, workers, min_done, timeout=60.0):
    """Start a build in a subprocess, kill -9 it once ``min_done`` units are recorded."""
    proc = subprocess.Popen(
        [sys.executable, str(script), str(path), str(delay), str(workers)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        start_new_session=True,  # its own process group: kill the pool workers too
    )
    t0 = time.monotonic()
    try:
        while time.monotonic() - t0 < timeout:
            if proc.poll() is not None:
                break
            st = store_status(path) if (path / "zarr.json").exists() else None
            if st is not None and st.is_store and st.units_done >= min_done:
                break
            time.sleep(0.01)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        out, err = proc.communicate()
    assert b"FINISHED" not in out, "the build finished before it could be killed"
    assert proc.returncode == -signal.SIGKILL, err.decode()[-2000:]


@pytest.mark.parametrize("workers", [1, 2])
def test_kill9_then_resume_is_bitwise_identical(tmp_path, reference, workers):
    build, ref_path = reference
    script = tmp_path / "build_script.py"
    script.write_text(textwrap.dedent(SCRIPT).replace("{kw}", repr(BUILD_KW)))
    path = tmp_path / "synth-room.zarr"
    # first kill while computing (slow units); with one worker, a second kill at any moment of
    # fast writes (with a process pool the first kill already lands amid concurrent results)
    _start_and_kill(script, path, delay=0.15 if workers == 1 else 0.1, workers=workers, min_done=3)
    first = store_status(path)
    assert 3 <= first.units_done < first.units_total and not first.complete
    if workers == 1:
        _start_and_kill(script, path, delay=0.0, workers=1, min_done=first.units_done + 1)
    second = store_status(path)
    assert first.units_done <= second.units_done < second.units_total
    # resume with the same command: only the missing units run
    create_store(path, build.layout, build.config, build.attrs, build.static)
    report = run_units(path, build.units(), build.compute, workers=1, progress=False)
    assert report.units_skipped == second.units_done
    assert report.units_run == second.units_total - second.units_done
    mark_complete(path, {"total": 0.0, "units": 0.0})
    assert store_differences(ref_path, path) == []


def test_unit_written_but_not_recorded_is_redone(tmp_path, reference):
    """A kill between a unit's data and its record: the garbage is overwritten identically."""
    build, ref_path = reference
    path = tmp_path / "synth-room.zarr"
    create_store(path, build.layout, build.config, build.attrs, build.static)
    units = build.units()
    run_units(path, units[:4], build.compute, progress=False)
    writer = UnitWriter(path)
    victim = units[5]
    arrays = build.compute(victim)
    garbage = {k: np.full_like(v, 7) for k, v in arrays.items()}
    for name in list(garbage)[:6]:  # half the variables written, then "killed"
        writer.arrays[name][victim.tx : victim.tx + 1, victim.rx_slice] = garbage[name][None]
    (path / "link_state" / "c" / "0" / "0.deadbeef.partial").write_bytes(b"torn write")
    assert not writer.done()[victim.tx, victim.block]
    report = run_units(path, units, build.compute, workers=1, progress=False)
    assert report.units_skipped == 4
    mark_complete(path, {"total": 0.0, "units": 0.0})
    assert store_differences(ref_path, path) == []


def test_worker_counts_give_identical_stores(tmp_path, reference):
    build, ref_path = reference
    path = tmp_path / "w2.zarr"
    report = build_synthetic_store(path, build, workers=2)
    assert report.units_run == len(build.units()) and report.links_per_s > 0
    assert store_differences(ref_path, path) == []
    # the comparison itself is sensitive: one changed value is found
    other = tmp_path / "changed.zarr"
    build_synthetic_store(other, build)
    w = UnitWriter(other)
    w.arrays["est_snr_db"][0, 0, 0] = 1.0
    diffs = store_differences(ref_path, other)
    assert len(diffs) == 1 and diffs[0].startswith("bytes differ: est_snr_db/")


def test_complete_store_reruns_nothing(tmp_path, reference):
    build, ref_path = reference
    report = run_units(ref_path, build.units(), build.compute, progress=False)
    assert report.units_run == 0 and report.units_skipped == len(build.units())


def test_runner_rejects_bad_units_and_options(tmp_path, reference):
    build, _ = reference
    path = tmp_path / "x.zarr"
    create_store(path, build.layout, build.config, build.attrs, build.static)
    with pytest.raises(ConfigError, match="workers"):
        run_units(path, build.units(), build.compute, workers=0)
    name, seed = build.attrs["map_name"], build.attrs["seed"]
    wrong = make_units(3, 300, rx_per_unit=50, map_name=name, run_seed=seed)
    with pytest.raises(ConfigError, match="rx_per_unit"):
        run_units(path, wrong, build.compute, progress=False)
    twice = build.units()[:1] * 2
    with pytest.raises(ConfigError, match="twice"):
        run_units(path, twice, build.compute, progress=False)
    outside = [Unit(9, 0, 0, 32, name, seed)]
    with pytest.raises(ConfigError, match="outside"):
        run_units(path, outside, build.compute, progress=False)
    other_run = make_units(3, 300, rx_per_unit=32, map_name=name, run_seed=seed + 1)
    with pytest.raises(ConfigError, match="another run"):
        run_units(path, other_run, build.compute, progress=False)
    assert store_status(path).units_done == 0


def test_two_writers_are_refused(tmp_path, reference):
    import fcntl

    build, _ = reference
    path = tmp_path / "lock.zarr"
    create_store(path, build.layout, build.config, build.attrs, build.static)
    from wdtgen.store.lock import lock_path

    fd = os.open(lock_path(path), os.O_RDWR | os.O_CREAT)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # another build holds the store
        with pytest.raises(StoreError, match="another build is writing"):
            run_units(path, build.units(), build.compute, progress=False)
    finally:
        os.close(fd)
    report = run_units(path, build.units()[:2], build.compute, progress=False)  # released
    assert report.units_run == 2


def _boom(unit):
    if unit.block == 2:
        raise RuntimeError("stage failed")
    return _boom.inner(unit)


def test_compute_error_propagates_and_keeps_finished_units(tmp_path, reference):
    build, ref_path = reference
    path = tmp_path / "err.zarr"
    create_store(path, build.layout, build.config, build.attrs, build.static)
    _boom.inner = build.compute
    with pytest.raises(RuntimeError, match="stage failed"):
        run_units(path, build.units(), _boom, progress=False)
    assert store_status(path).units_done == 2  # blocks 0, 1 of tx 0
    run_units(path, build.units(), build.compute, progress=False)
    mark_complete(path, {"total": 0.0, "units": 0.0})
    assert store_differences(ref_path, path) == []


def test_seeds_are_deterministic_and_distinct():
    a = unit_seed(42, "Bowlus", 3, 1).generate_state(4)
    np.testing.assert_array_equal(a, unit_seed(42, "Bowlus", 3, 1).generate_state(4))
    others = [
        unit_seed(43, "Bowlus", 3, 1),
        unit_seed(42, "Arkansaw", 3, 1),
        unit_seed(42, "Bowlus", 2, 1),
        unit_seed(42, "Bowlus", 3, 0),
    ]
    states = {tuple(s.generate_state(4)) for s in others} | {tuple(a)}
    assert len(states) == 5
    u = make_units(4, 100, 32, "Bowlus", 42)[5]
    np.testing.assert_array_equal(u.rng().random(3), u.rng().random(3))
    np.testing.assert_array_equal(
        u.seed().generate_state(4), unit_seed(42, "Bowlus", 1, 1).generate_state(4)
    )
    s = link_seeds(42, "Bowlus", 0, np.arange(10))
    assert s.dtype == np.uint64 and len(set(s.tolist())) == 10
    assert s[7] == link_seeds(42, "Bowlus", 0, [7])[0]  # independent of the batch
    assert s[7] != link_seeds(42, "Bowlus", 1, [7])[0] != link_seeds(43, "Bowlus", 0, [7])[0]
    with pytest.raises(ConfigError):
        unit_seed(-1, "m", 0, 0)


def test_progress_bar_counts_links(tmp_path, reference, capsys):
    build, _ = reference
    path = tmp_path / "p.zarr"
    create_store(path, build.layout, build.config, build.attrs, build.static)
    run_units(path, build.units()[:3], build.compute, progress=False)
    assert capsys.readouterr().err == ""
    run_units(path, build.units(), build.compute, progress=True, desc="synth")
    err = capsys.readouterr().err
    assert "synth" in err and "link/s" in err
    assert " 96.0/900 " in err and " 900/900 " in err  # resumed at 96 links, ends at all


def test_unreachable_scheduler_is_a_config_error(tmp_path, reference, monkeypatch):
    pytest.importorskip("distributed")
    import wdtgen.pipeline.runner as runner

    build, _ = reference
    path = tmp_path / "s.zarr"
    create_store(path, build.layout, build.config, build.attrs, build.static)
    monkeypatch.setattr(runner, "CONNECT_TIMEOUT_S", 0.5)
    with pytest.raises(ConfigError, match="cannot connect to the dask scheduler"):
        run_units(path, build.units(), build.compute, scheduler="tcp://127.0.0.1:9", progress=False)


def test_run_build_summarises_and_skips_an_identical_complete_store(tmp_path, reference):
    from wdtgen.errors import OutputError
    from wdtgen.pipeline.orchestrate import run_build

    build, ref_path = reference
    path = tmp_path / "synth-room.zarr"
    args = (path, build.layout, build.config, build.attrs, build.static, build.compute)
    summary = run_build(*args, progress=False, timings_s={"floorplan": 0.5})
    assert summary.links == 900 and not summary.already_complete
    assert summary.report.units_run == 30
    st = summary.stage_timings_s
    assert {"floorplan", "trace", "extract", "store_write", "store_create", "units_wall"} <= set(st)
    assert 0 < st["trace"] < 60 and st["floorplan"] == 0.5
    text = summary.format()
    assert "900 links" in text and "LOS" in text and "MB in" in text and "links/s" in text
    assert store_differences(ref_path, path) == []
    before = (path / "zarr.json").read_bytes()
    again = run_build(*args, progress=False)  # same command again: nothing to do
    assert again.already_complete and "already complete" in again.format()
    assert again.link_state_counts == summary.link_state_counts
    assert (path / "zarr.json").read_bytes() == before
    other = dict(build.config, seed=99)
    with pytest.raises(OutputError, match="--overwrite"):
        run_build(path, build.layout, other, build.attrs, build.static, build.compute)
