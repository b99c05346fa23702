"""Store guards: overwrite, config mixing, incomplete stores, bad input, unwritable output."""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest

from wdtgen.errors import ConfigError, InputError, OutputError, StoreError
from wdtgen.pipeline.runner import run_units
from wdtgen.store import (
    UnitWriter,
    create_store,
    mark_complete,
    open_dataset,
    store_status,
    write_unit,
)
from wdtgen.testing import build_synthetic_store, synthetic_build


@pytest.fixture(scope="module")
def build():
    return synthetic_build(n_tx=1, room_m=(3.0, 2.0), rx_per_unit=32)


def _create(path, build, **kw):
    return create_store(path, build.layout, build.config, build.attrs, build.static, **kw)


def test_errors_are_input_errors():
    for cls in (StoreError, OutputError, ConfigError):
        assert issubclass(cls, InputError)


def test_complete_store_is_not_overwritten_without_consent(tmp_path, build):
    path = tmp_path / "a.zarr"
    build_synthetic_store(path, build)
    before = (path / "zarr.json").read_bytes()
    with pytest.raises(OutputError, match="--overwrite"):
        _create(path, build)
    assert (path / "zarr.json").read_bytes() == before
    _create(path, build, overwrite=True)
    st = store_status(path)
    assert st.is_store and not st.complete and st.units_done == 0
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no leftovers


def test_different_configuration_is_never_mixed(tmp_path, build):
    path = tmp_path / "b.zarr"
    _create(path, build)
    units = build.units()
    run_units(path, units[:2], build.compute, progress=False)
    other = dict(build.config, model={**build.config["model"], "ceiling_m": 2.5})
    with pytest.raises(StoreError, match=r"model\.ceiling_m: 3\.0 -> 2\.5") as err:
        create_store(path, build.layout, other, build.attrs, build.static)
    assert "--overwrite" in str(err.value)
    with pytest.raises(StoreError, match="seed: 7 -> 8"):
        create_store(path, build.layout, build.config, dict(build.attrs, seed=8), build.static)
    # same configuration: reopened for resume, the finished units kept
    _create(path, build)
    assert store_status(path).units_done == 2
    # same configuration but other static data: also refused
    moved = dataclasses.replace(build.static, tx_position=build.static.tx_position + 0.1)
    with pytest.raises(StoreError, match="tx_position"):
        create_store(path, build.layout, build.config, build.attrs, moved)


def test_incomplete_store_is_refused_or_warned(tmp_path, build):
    path = tmp_path / "c.zarr"
    _create(path, build)
    run_units(path, build.units()[:1], build.compute, progress=False)
    with pytest.raises(StoreError, match="running the same `wdtgen build` command again"):
        open_dataset(path)
    with pytest.raises(StoreError, match="not written yet"):
        mark_complete(path)
    with pytest.warns(RuntimeWarning, match="incomplete"):
        ds = open_dataset(path, allow_incomplete=True)
    n = build.layout.rx_per_unit
    assert (ds.link_state.values[0, :n] >= 0).all()
    assert (ds.link_state.values[0, n:] == -1).all()  # not computed yet: fill value
    assert np.isnan(ds.path_gain_db.values[0, n:]).all()


def test_not_a_store(tmp_path):
    with pytest.raises(StoreError, match="no store"):
        open_dataset(tmp_path / "missing.zarr")
    (tmp_path / "plain").mkdir()
    (tmp_path / "plain" / "x.txt").write_text("hello")
    with pytest.raises(StoreError, match="not a wdtgen store"):
        open_dataset(tmp_path / "plain")


def test_foreign_directory_is_never_replaced(tmp_path, build):
    target = tmp_path / "mine"
    target.mkdir()
    (target / "thesis.tex").write_text("precious")
    for overwrite in (False, True):
        with pytest.raises(OutputError, match="not a wdtgen store"):
            _create(target, build, overwrite=overwrite)
    assert (target / "thesis.tex").read_text() == "precious"
    # an empty directory is fine
    (tmp_path / "empty.zarr").mkdir()
    _create(tmp_path / "empty.zarr", build)
    assert store_status(tmp_path / "empty.zarr").is_store


def test_unwritable_output(tmp_path, build):
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    with pytest.raises(OutputError, match="cannot create the output directory"):
        _create(blocker / "sub" / "s.zarr", build)


def test_bad_input_leaves_nothing_behind(tmp_path, build):
    bad_static = dataclasses.replace(build.static, rx_position=build.static.rx_position[:-1])
    with pytest.raises(ConfigError, match="rx_position has shape"):
        create_store(tmp_path / "d.zarr", build.layout, build.config, build.attrs, bad_static)
    with pytest.raises(ConfigError, match="JSON"):
        create_store(tmp_path / "d.zarr", build.layout, {"x": object()}, build.attrs, build.static)
    with pytest.raises(ConfigError, match="JSON"):
        create_store(
            tmp_path / "d.zarr", build.layout, {"x": float("nan")}, build.attrs, build.static
        )
    with pytest.raises(ConfigError, match="missing root attributes"):
        create_store(tmp_path / "d.zarr", build.layout, build.config, {"seed": 1}, build.static)
    nan_tx = dataclasses.replace(build.static, tx_position=build.static.tx_position * np.nan)
    with pytest.raises(ConfigError, match="non-finite"):
        create_store(tmp_path / "d.zarr", build.layout, build.config, build.attrs, nan_tx)
    with pytest.raises(ConfigError, match="n_path"):
        dataclasses.replace(build.layout, n_path=0)
    assert list(tmp_path.iterdir()) == []


def test_write_unit_validates(tmp_path, build):
    path = tmp_path / "e.zarr"
    _create(path, build)
    unit = build.units()[0]
    arrays = build.compute(unit)
    with pytest.raises(ValueError, match="not one rx block"):
        write_unit(path, 0, slice(1, unit.rx_stop), arrays)
    with pytest.raises(ValueError, match="missing"):
        write_unit(path, 0, unit.rx_slice, {k: v for k, v in arrays.items() if k != "est_snr_db"})
    bad = dict(arrays, path_gain_db=arrays["path_gain_db"][:, :2])
    with pytest.raises(ValueError, match="path_gain_db has shape"):
        write_unit(path, 0, unit.rx_slice, bad)
    assert not UnitWriter(path).done().any()
    write_unit(path, 0, unit.rx_slice, arrays)
    assert UnitWriter(path).done()[0, 0]


def test_no_warnings_on_the_happy_path(tmp_path, build):
    path = tmp_path / "f.zarr"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        build_synthetic_store(path, build)
        open_dataset(path).load()


def test_leftovers_of_a_killed_creation_are_removed(tmp_path, build):
    for name in (".g.zarr.tmp-0123456789ab", ".g.zarr.old-0123456789ab"):  # wdtgen.atomic names
        (tmp_path / name / "sub").mkdir(parents=True)
    _create(tmp_path / "g.zarr", build)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["g.zarr"]


def test_kill_between_completion_and_consolidation_still_opens(tmp_path, build):
    import json

    path = tmp_path / "h.zarr"
    build_synthetic_store(path, build)
    meta = json.loads((path / "zarr.json").read_text())
    assert meta["consolidated_metadata"] is not None
    meta["consolidated_metadata"] = None  # as if killed right after the attributes write
    (path / "zarr.json").write_text(json.dumps(meta))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ds = open_dataset(path)
    assert ds.attrs["complete"] is True and ds.link_state.shape == (1, build.layout.n_rx)
