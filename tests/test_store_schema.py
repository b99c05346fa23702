"""The store schema: xarray round trip, Paths + Estimates conversion, docs up to date."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from hypothesis import given, settings
from hypothesis import strategies as st

from wdtgen.extract.estimates import Estimates
from wdtgen.pipeline.units import make_units
from wdtgen.store import VARIABLES, open_dataset, unit_arrays
from wdtgen.store.docs import render_markdown
from wdtgen.store.schema import DIMENSION_NAMES, UNIT_VARIABLES, VARIABLES_BY_NAME
from wdtgen.testing import C0, build_synthetic_store, synthetic_build
from wdtgen.trace.paths import LOS, OUTAGE, REFLECTION, Paths, link_states

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    build = synthetic_build(n_tx=2, rx_per_unit=64)
    path = tmp_path_factory.mktemp("schema") / "synth-room.zarr"
    build_synthetic_store(path, build)
    return build, path


def test_xarray_round_trip_every_variable(built):
    build, path = built
    ds = xr.open_zarr(path)  # plain xarray, no wdtgen help
    sizes = build.layout.sizes()
    for var in VARIABLES:
        da = ds[var.name]
        assert da.dims == var.dims, var.name
        assert da.dtype == var.np_dtype, var.name
        assert da.attrs["units"] == var.units and da.attrs["description"] == var.description
        assert da.shape == tuple(sizes[d] for d in var.dims)
    assert set(ds.dims) <= set(DIMENSION_NAMES)
    assert ds.attrs["complete"] is True
    # stored values equal what the compute function produced, unit by unit
    for unit in build.units():
        expected = build.compute(unit)
        for name in UNIT_VARIABLES:
            got = ds[name].isel(tx=unit.tx, rx=unit.rx_slice).values
            np.testing.assert_array_equal(got, expected[name], err_msg=name)
    np.testing.assert_array_equal(ds.tx_position.values, build.static.tx_position)
    np.testing.assert_array_equal(ds.rx_position.values, build.static.rx_position)
    np.testing.assert_array_equal(ds.floor_map.values, build.static.floor_map)
    assert ds.floor_map.attrs["resolution_m"] == 0.05
    assert ds.nav_map.attrs["resolution_m"] == 0.25
    assert ds.unit_done.values.all()


def test_root_attributes_rebuild_the_config(built):
    build, path = built
    ds = open_dataset(path)
    a = ds.attrs
    assert a["config"] == json.loads(json.dumps(build.config))
    assert a["seed"] == build.attrs["seed"] and a["map_name"] == "synth-room"
    assert a["map_source"] == "procedural:synth-room" and len(a["map_sha256"]) == 64
    assert a["wdtgen_version"]
    assert {"trace", "extract", "store_write", "units_wall"} <= set(a["stage_timings_s"])
    counts = a["link_state_counts"]
    ls = ds.link_state.values
    assert sum(counts.values()) == ls.size
    assert counts["LOS"] == np.count_nonzero(ls == LOS)
    assert counts["outage"] == np.count_nonzero(ls == OUTAGE)
    assert all(counts[k] > 0 for k in ("LOS", "first-order NLOS", "higher-order NLOS"))


def test_chunked_sharded_compressed(built):
    build, path = built
    ds = xr.open_zarr(path)
    enc = ds.path_gain_db.encoding
    assert enc["chunks"] == (1, 64, build.layout.n_path)
    assert enc["shards"][1] == 64 * build.layout.n_blocks
    assert type(enc["compressors"][0]).__name__ == "ZstdCodec"
    # one shard file per tx per unit variable (not one file per chunk)
    files = list((path / "path_gain_db").rglob("c/*/*/*"))
    assert len([f for f in files if f.is_file()]) == build.layout.n_tx


def test_stored_paths_obey_free_space_physics(built):
    build, path = built
    ds = open_dataset(path)
    tx = ds.tx_position.values
    rx = ds.rx_position.values
    lam = C0 / build.compute.frequency_hz
    los = ds.path_interactions.values == 0
    t_idx, r_idx, p_idx = np.nonzero(los)
    d = np.linalg.norm(rx[r_idx] - tx[t_idx], axis=1)
    gain = ds.path_gain_db.values[t_idx, r_idx, p_idx]
    np.testing.assert_allclose(gain, 20 * np.log10(lam / (4 * np.pi * d)), atol=1e-3)
    np.testing.assert_allclose(ds.path_delay_s.values[t_idx, r_idx, p_idx], d / C0, rtol=1e-6)
    # LOS: AoA azimuth is the reverse of the AoD azimuth
    aoa = ds.path_aoa_az_deg.values[t_idx, r_idx, p_idx]
    aod = ds.path_aod_az_deg.values[t_idx, r_idx, p_idx]
    np.testing.assert_allclose(np.cos(np.radians(aoa - aod)), -1.0, atol=1e-5)
    # LOS links are exactly those with a zero-interaction path
    np.testing.assert_array_equal(ds.link_state.values == LOS, los.any(axis=2))
    # paths sorted strongest first, padding NaN / -1 consistent
    g = ds.path_gain_db.values
    assert np.all(np.nan_to_num(np.diff(g, axis=2), nan=-1.0) <= 1e-4)
    pad = np.isnan(g)
    assert np.array_equal(pad, ds.path_interactions.values == -1)
    assert np.all(ds.path_kinds.values[pad] == -1)
    assert np.all(np.isnan(ds.path_phase_deg.values[pad]))
    ph = ds.path_phase_deg.values[~pad]
    assert ph.min() > -180.0 and ph.max() <= 180.0


def _paths(gain: np.ndarray, n_int: np.ndarray, valid: np.ndarray, D: int = 2) -> Paths:
    L, K = gain.shape
    kinds = np.where(np.arange(D)[None, None, :] < n_int[..., None], REFLECTION, -1).astype(np.int8)
    f = np.arange(L * K, dtype=np.float32).reshape(L, K)
    with np.errstate(divide="ignore"):
        gdb = np.where(valid, 20 * np.log10(np.abs(gain)), -np.inf)
    state, strongest = link_states(gdb, n_int, valid)
    return Paths(
        tx_position=np.zeros(3),
        rx_position=np.ones((L, 3)),
        gain=gain.astype(np.complex64),
        delay_s=f.astype(np.float64) * 1e-9,
        aoa_az_deg=f,
        aoa_el_deg=f,
        aod_az_deg=-f,
        aod_el_deg=f,
        n_interactions=n_int.astype(np.int8),
        kinds=kinds,
        points=np.zeros((L, K, D, 3), np.float32),
        valid=valid,
        link_state=state,
        strongest_n_interactions=strongest,
    )


def _estimates(L: int, E: int) -> Estimates:
    v = np.arange(L * E, dtype=np.float32).reshape(L, E)
    valid = v < 3
    return Estimates(v, v, v, v, v / 10, valid)


def test_unit_arrays_truncates_pads_and_converts_phase():
    gain = np.array([[0.1 * np.exp(1j * np.pi), 0.05j, 0.01, 0.001]])  # strongest first
    paths = _paths(gain, np.array([[1, 2, 1, 1]]), np.array([[True, True, True, False]]))
    out = unit_arrays(paths, _estimates(1, 4), n_path=3, n_est=5, n_hop=4)
    assert set(out) == set(UNIT_VARIABLES)
    for name, arr in out.items():
        var = VARIABLES_BY_NAME[name]
        assert arr.dtype == var.np_dtype, name
    np.testing.assert_allclose(
        out["path_gain_db"][0], [-20.0, 20 * np.log10(0.05), -40.0], rtol=1e-6
    )
    np.testing.assert_allclose(out["path_phase_deg"][0], [180.0, 90.0, 0.0], atol=1e-4)
    np.testing.assert_array_equal(out["path_interactions"][0], [1, 2, 1])
    assert out["path_kinds"].shape == (1, 3, 4)
    np.testing.assert_array_equal(out["path_kinds"][0, 1], [REFLECTION, REFLECTION, -1, -1])
    # estimates: E=4 padded to 5, invalid entries NaN
    np.testing.assert_array_equal(out["est_snr_db"][0, :3], [0, 1, 2])
    assert np.isnan(out["est_snr_db"][0, 3:]).all()
    # a padded (invalid) path and more stored paths than traced: NaN / -1
    out = unit_arrays(paths, _estimates(1, 5), n_path=6, n_est=5, n_hop=2)
    assert np.isnan(out["path_gain_db"][0, 3:]).all()
    assert np.isnan(out["path_aoa_az_deg"][0, 3:]).all()
    assert (out["path_interactions"][0, 3:] == -1).all() and (out["path_kinds"][0, 3:] == -1).all()


def test_unit_arrays_refuses_to_drop_interactions():
    gain = np.array([[0.1, 0.05]])
    paths = _paths(gain, np.array([[1, 3]]), np.array([[True, True]]), D=3)
    with pytest.raises(ValueError, match="hop dimension"):
        unit_arrays(paths, _estimates(1, 5), n_path=2, n_hop=2)
    with pytest.raises(ValueError, match="links"):
        unit_arrays(paths, _estimates(2, 5))


def test_units_cover_every_receiver_once():
    units = make_units(3, 1000, rx_per_unit=256, map_name="m", run_seed=1)
    assert len(units) == 3 * 4
    for t in range(3):
        cover = np.concatenate([np.arange(u.rx_start, u.rx_stop) for u in units if u.tx == t])
        np.testing.assert_array_equal(cover, np.arange(1000))
    assert units[-1].n_links == 1000 - 3 * 256


def test_docs_dataset_md_is_up_to_date():
    text = render_markdown()
    for var in VARIABLES:
        assert f"`{var.name}`" in text
    doc = REPO / "docs" / "dataset.md"
    assert doc.exists(), "docs/dataset.md missing: python -m wdtgen.store.docs > docs/dataset.md"
    assert doc.read_text() == text, (
        "docs/dataset.md is stale: python -m wdtgen.store.docs > docs/dataset.md"
    )


@settings(max_examples=40, deadline=None)
@given(
    L=st.integers(1, 4),
    K=st.integers(1, 7),
    D=st.integers(1, 4),
    n_path=st.integers(1, 8),
    seed=st.integers(0, 2**16),
)
def test_unit_arrays_keeps_the_strongest_paths(L, K, D, n_path, seed):
    rng = np.random.default_rng(seed)
    amp = np.sort(rng.uniform(1e-6, 1.0, (L, K)), axis=1)[:, ::-1]
    gain = amp * np.exp(1j * rng.uniform(-np.pi, np.pi, (L, K)))
    valid = np.sort(rng.random((L, K)) < 0.8, axis=1)[:, ::-1]  # valid paths first
    n_int = np.where(valid, rng.integers(0, D + 1, (L, K)), -1)
    paths = _paths(gain, n_int, valid, D=D)
    out = unit_arrays(paths, _estimates(L, 5), n_path=n_path, n_hop=D)
    k = min(K, n_path)
    keep = valid[:, :k]
    want_db = np.where(keep, 20 * np.log10(amp[:, :k]), np.nan)
    np.testing.assert_allclose(out["path_gain_db"][:, :k], want_db, rtol=1e-5, atol=1e-4)
    assert np.isnan(out["path_gain_db"][:, k:]).all()
    # phase in (-180, 180], equal to the angle of the gain modulo 360
    ph = out["path_phase_deg"][:, :k][keep]
    assert np.all((ph > -180) & (ph <= 180))
    d = np.angle(np.exp(1j * np.radians(ph))) - np.angle(gain[:, :k][keep].astype(np.complex64))
    assert np.allclose(np.angle(np.exp(1j * d)), 0, atol=1e-3)
    np.testing.assert_array_equal(out["path_interactions"][:, :k], np.where(keep, n_int[:, :k], -1))
    hops = (out["path_kinds"] >= 0).sum(axis=2)
    np.testing.assert_array_equal(hops, np.maximum(out["path_interactions"], 0))
