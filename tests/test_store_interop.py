"""xarray-native stores: coordinates, the RX lattice, exact netCDF / HDF5 / MAT round trips,
channel responses and radio maps, stored path vertices, the dataset card."""

from __future__ import annotations

import json

import numpy as np
import pytest
import xarray as xr
from click.testing import CliRunner

from wdtgen.channel import cfr, cir, radio_map, subcarrier_frequencies
from wdtgen.cli import cli
from wdtgen.store import flat_attrs, lattice, nested_attrs, open_dataset, to_netcdf
from wdtgen.store.schema import COORDINATES, VARIABLES
from wdtgen.testing import C0, build_synthetic_store, synthetic_build


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    path = tmp_path_factory.mktemp("interop") / "synth-room.zarr"
    build_synthetic_store(path, synthetic_build(n_tx=2, rx_per_unit=64))
    return path


def test_coordinates_and_label_selection(store):
    ds = xr.open_zarr(store)  # plain xarray sees the coordinates
    assert set(COORDINATES) | {"tx", "rx"} <= set(ds.coords)
    np.testing.assert_array_equal(ds.rx_x.values, ds.rx_position.values[:, 0])
    np.testing.assert_array_equal(ds.tx_z.values, ds.tx_position.values[:, 2])
    np.testing.assert_array_equal(ds.rx_row.values, ds.rx_grid_index.values[:, 0])
    sel = ds.link_state.sel(tx=1).load().where(ds.rx_x.load() > 3.0, drop=True)
    assert (sel.rx_x > 3.0).all() and sel.sizes["rx"] == int((ds.rx_x.values > 3.0).sum())


def test_lattice_nearest_selection(store):
    ds = open_dataset(store)
    snr = ds.est_snr_db.isel(tx=0, est=0)
    g = lattice(snr)
    assert g.dims == ("y", "x") and np.all(np.diff(g.x) > 0) and np.all(np.diff(g.y) > 0)
    rng = np.random.default_rng(1)
    for r in rng.choice(ds.sizes["rx"], 10, replace=False):
        x, y = float(ds.rx_x[r]), float(ds.rx_y[r])
        near = g.sel(x=x + 0.07, y=y - 0.05, method="nearest")  # < half the 0.3 m pitch
        assert int(near.rx_index) == r
        np.testing.assert_array_equal(near.values, snr.values[r])
    # cells without a receiver are padding, every receiver appears once
    idx = g.rx_index.values
    assert sorted(idx[idx >= 0]) == list(range(ds.sizes["rx"]))
    assert np.isnan(g.values[idx < 0]).all()
    whole = lattice(ds[["link_state", "path_gain_db"]])
    assert whole.link_state.dtype == np.int8 and (whole.link_state.values[:, idx < 0] == -1).all()
    assert whole.path_gain_db.dims == ("tx", "y", "x", "path")


def test_netcdf_and_hdf5_round_trips_are_exact(store, tmp_path):
    pytest.importorskip("h5netcdf")
    ds = open_dataset(store).load()
    for suffix in (".nc", ".h5"):
        path = to_netcdf(ds, tmp_path / f"x{suffix}")
        back = open_dataset(path).load()
        xr.testing.assert_identical(back, ds)
        assert back.attrs == ds.attrs and back.attrs["complete"] is True
        for name in ds.variables:
            assert back[name].dtype == ds[name].dtype, name
            assert back[name].attrs == ds[name].attrs, name
    attrs = {"a": {"b": [1, 2.5]}, "ok": False, "n": 3, "s": "x", "f": 0.1}
    assert nested_attrs(flat_attrs(attrs)) == attrs


def test_export_mat_round_trip_is_exact(store, tmp_path):
    from scipy.io import loadmat

    r = CliRunner().invoke(cli, ["export", str(store), "--format", "mat", "-o", str(tmp_path)])
    assert r.exit_code == 0, r.output
    m = loadmat(tmp_path / "synth-room.mat")
    ds = open_dataset(store)
    for var in VARIABLES:
        want = ds[var.name].values
        if var.group == "unit":
            for t in range(ds.sizes["tx"]):
                got = m[f"tx_{t + 1}"][0, 0][var.name]
                assert got.dtype == want.dtype, var.name
                np.testing.assert_array_equal(got.reshape(want[t].shape), want[t], var.name)
        elif var.group == "static":
            got = m["static"][0, 0][var.name]
            assert got.dtype == want.dtype, var.name
            np.testing.assert_array_equal(got.reshape(want.shape), want, var.name)
    meta = m["meta"][0, 0]
    assert json.loads(str(meta["attributes_json"][0])) == json.loads(json.dumps(ds.attrs))
    assert str(meta["map_name"][0]) == "synth-room"


def test_cir_and_cfr_follow_the_stored_paths(store):
    ds = open_dataset(store)
    resp = cir(ds, 1)
    g = ds.path_gain_db.values[1]
    assert resp.a.shape == (ds.sizes["rx"], 1, 1, ds.sizes["path"])
    np.testing.assert_allclose(
        20 * np.log10(np.abs(resp.a[..., 0, 0, :][resp.valid])), g[resp.valid], atol=1e-4
    )
    assert np.all(resp.a[..., 0, 0, :][~resp.valid] == 0)
    # LOS path: Friis amplitude and delay d / c
    los = ds.path_interactions.values[1] == 0
    r, k = np.nonzero(los)
    d = np.linalg.norm(ds.rx_position.values[r] - ds.tx_position.values[1], axis=1)
    np.testing.assert_allclose(np.abs(resp.a[r, 0, 0, k]), C0 / 28e9 / (4 * np.pi * d), rtol=1e-4)
    np.testing.assert_allclose(resp.tau_s[r, k], d / C0, rtol=1e-6)
    # CFR: at f = 0 the sum of the coefficients; a single path is a pure phase ramp
    h, f = cfr(ds, 1, n_subcarriers=32, bandwidth_hz=100e6)
    np.testing.assert_array_equal(f, subcarrier_frequencies(32, 100e6))
    assert f[16] == 0.0 and np.isclose(f[1] - f[0], 100e6 / 32)
    np.testing.assert_allclose(
        h[:, 0, 0, 16], resp.a[:, 0, 0, :].sum(axis=1), rtol=1e-5, atol=1e-12
    )
    one = np.flatnonzero(resp.valid.sum(axis=1) == 1)
    if one.size:
        i = one[0]
        k = np.flatnonzero(resp.valid[i])[0]
        want = resp.a[i, 0, 0, k] * np.exp(-2j * np.pi * f * resp.tau_s[i, k])
        np.testing.assert_allclose(h[i, 0, 0], want, rtol=1e-5)
    # power: the mean |H|^2 over a wide band approaches the incoherent sum of the path powers
    hw, _ = cfr(ds, 1, n_subcarriers=4096, bandwidth_hz=20e9)
    p_inc = np.sum(np.abs(resp.a[:, 0, 0, :]) ** 2, axis=1)
    ok = p_inc > 0
    ratio = np.mean(np.abs(hw[ok, 0, 0]) ** 2, axis=1) / p_inc[ok]
    assert np.median(np.abs(10 * np.log10(ratio))) < 0.5
    # with arrays, the element responses multiply in
    arr = cir(ds, 1, rx=[0, 5], rx_array="rx-3x-ula-1x8", tx_array="tx-3x-upa-2x4")
    assert arr.a.shape == (2, 24, 24, ds.sizes["path"])


def test_radio_maps_definitions(store):
    ds = open_dataset(store)
    p = 10 ** (ds.path_gain_db.values[0].astype(np.float64) / 10)
    p = np.nan_to_num(p)
    gain = radio_map(ds, 0, "gain").values
    has = p.sum(axis=1) > 0
    np.testing.assert_allclose(gain[has], 10 * np.log10(p.sum(axis=1)[has]), rtol=1e-9)
    assert np.isnan(gain[~has]).all()
    rss = radio_map(ds, 0, "rss", tx_power_dbm=20.0).values
    np.testing.assert_allclose(rss[has], gain[has] + 20.0)
    ds_ = radio_map(ds, 0, "delay-spread").values
    as_ = radio_map(ds, 0, "angular-spread").values
    one = has & (np.isfinite(ds.path_gain_db.values[0]).sum(axis=1) == 1)
    assert np.allclose(ds_[one], 0, atol=1e-15) and np.allclose(as_[one], 0, atol=1e-5)
    multi = has & ~one
    assert np.all(ds_[multi] > 0) and np.all(ds_[multi] < 100e-9)
    # hand-made links: two equal paths 20 deg apart (also across the +-180 wrap), and a delay
    # spread of two equal paths 10 ns apart = 5 ns
    fake = xr.Dataset(
        {
            "link_state": (("tx", "rx"), np.array([[1, 1]], np.int8)),
            "path_gain_db": (("tx", "rx", "path"), np.full((1, 2, 2), -60.0)),
            "path_aoa_az_deg": (("tx", "rx", "path"), np.array([[[10.0, 30.0], [170.0, -170.0]]])),
            "path_delay_s": (("tx", "rx", "path"), np.array([[[10e-9, 20e-9], [0.0, 10e-9]]])),
        }
    )
    want = np.degrees(np.sqrt(-2 * np.log(np.cos(np.radians(10.0)))))
    np.testing.assert_allclose(radio_map(fake, 0, "angular-spread").values, [want, want])
    np.testing.assert_allclose(radio_map(fake, 0, "delay-spread").values, [5e-9, 5e-9])
    np.testing.assert_allclose(radio_map(fake, 0, "gain").values, -60 + 10 * np.log10(2))


def test_path_vertices_are_stored_and_plotted_without_retracing(store, tmp_path):
    ds = open_dataset(store)
    v = ds.path_vertices.values
    n = ds.path_interactions.values
    fin = np.isfinite(v).all(axis=-1)
    np.testing.assert_array_equal(fin.sum(axis=-1), np.maximum(n, 0))
    # floor / ceiling bounces of the synthetic model: z = 0 or the 3 m ceiling
    z = v[..., 2][fin]
    assert np.all(np.isclose(z, 0.0) | np.isclose(z, 3.0))
    r = CliRunner().invoke(
        cli,
        [
            "plot",
            str(store),
            "--what",
            "paths",
            "--tx",
            "0",
            "--rx",
            "5",
            "-o",
            str(tmp_path / "p.png"),
        ],
    )
    assert r.exit_code == 0, r.output
    assert (tmp_path / "p.png").stat().st_size > 20_000


def test_dataset_card(store):
    r = CliRunner().invoke(cli, ["inspect", "--card", str(store)])
    assert r.exit_code == 0, r.output
    text = r.output
    for needle in (
        "# Dataset card: synth-room",
        "## Provenance",
        "## How to cite",
        "## Licence of the data",
        "procedural",
        "configuration sha256",
        "Status: complete",
    ):
        assert needle in text, needle
    ds = open_dataset(store)
    assert ds.attrs["config_sha256"] in text and "schema 2" in text
