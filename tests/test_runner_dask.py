"""The runner on dask.distributed: same store as in-process, and it survives a lost worker."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

distributed = pytest.importorskip("distributed")

from wdtgen.pipeline.runner import run_units  # noqa: E402
from wdtgen.store import create_store, mark_complete, store_status  # noqa: E402
from wdtgen.testing import (  # noqa: E402
    build_synthetic_store,
    store_differences,
    synthetic_build,
)

BUILD_KW = dict(n_tx=2, room_m=(4.5, 3.0), rx_per_unit=32)


class CrashOnce:
    """Kills its worker process (as a node failure would) the first time it meets one unit."""

    def __init__(self, fn, marker: str, tx: int, block: int):
        self.fn, self.marker, self.tx, self.block = fn, marker, tx, block

    def __call__(self, unit):
        if (unit.tx, unit.block) == (self.tx, self.block) and not os.path.exists(self.marker):
            Path(self.marker).write_text(str(os.getpid()))
            os._exit(1)
        return self.fn(unit)


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        worker_dashboard_address=None,
    ) as cl:
        yield cl


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    build = synthetic_build(**BUILD_KW)
    path = tmp_path_factory.mktemp("ref") / "synth-room.zarr"
    build_synthetic_store(path, build, workers=1)
    return build, path


def test_distributed_client_and_address_match_in_process(tmp_path, cluster, reference):
    build, ref_path = reference
    with distributed.Client(cluster) as client:
        report = build_synthetic_store(tmp_path / "client.zarr", build, scheduler=client)
        assert report.units_run == len(build.units())
        # the client is the caller's: still usable afterwards
        assert client.submit(sum, [1, 2]).result() == 3
    assert store_differences(ref_path, tmp_path / "client.zarr") == []
    build_synthetic_store(tmp_path / "addr.zarr", build, scheduler=cluster.scheduler_address)
    assert store_differences(ref_path, tmp_path / "addr.zarr") == []


def test_lost_worker_is_survived(tmp_path, cluster, reference):
    build, ref_path = reference
    path = tmp_path / "crash.zarr"
    marker = tmp_path / "crashed"
    create_store(path, build.layout, build.config, build.attrs, build.static)
    fn = CrashOnce(build.compute, str(marker), tx=1, block=1)
    with distributed.Client(cluster) as client:
        report = run_units(path, build.units(), fn, scheduler=client, progress=False)
    assert marker.exists(), "the worker was not killed"
    assert report.units_run == len(build.units())
    assert store_status(path).units_done == len(build.units())
    mark_complete(path, {"total": 0.0, "units": 0.0})
    assert store_differences(ref_path, path) == []
