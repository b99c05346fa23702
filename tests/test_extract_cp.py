"""Path extraction: batched CP vs tensorly, planted-path recovery, noise, outage, validation."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from wdtgen.antenna import load_device
from wdtgen.channel import ChannelConfig, link_seeds, path_snr_db, synthesize
from wdtgen.errors import ConfigError
from wdtgen.extract import ExtractConfig, estimate
from wdtgen.extract.cp import cp_batched, cp_reference
from wdtgen.testing import paths_from_lists, planted_paths

RX, TX = load_device("rx-3x-ula-1x8"), load_device("tx-3x-upa-2x4")


def _ang_err(a, b):
    return np.abs(np.mod(np.asarray(a, float) - b + 180.0, 360.0) - 180.0)


def _match(est, paths, snr_true):
    """Per true path: the estimate with the closest AoA; errors (L, K) in AoA, AoD, SNR, delay."""
    d = _ang_err(est.aoa_az_deg[:, None, :], paths.aoa_az_deg[:, :, None])  # (L, K, E)
    j = np.argmin(np.where(np.isnan(d), np.inf, d), axis=2)

    def pick(a):
        return np.take_along_axis(a[:, None, :].repeat(d.shape[1], 1), j[..., None], 2)[..., 0]

    return (
        np.take_along_axis(d, j[..., None], 2)[..., 0],
        _ang_err(pick(est.aod_az_deg), paths.aod_az_deg),
        pick(est.snr_db) - snr_true,
        pick(est.delay_s),
    )


def _congruence(u, v):
    return np.abs(np.sum(u.conj() * v, axis=0))


def _residual(x, cp):
    w, a, b, c = cp
    rec = np.einsum("lr,lir,ljr,lkr->lijk", w, a, b, c)
    flat = x.reshape(x.shape[0], -1)
    return rec, np.linalg.norm(rec.reshape(flat.shape) - flat, axis=1) / np.linalg.norm(
        flat, axis=1
    )


def test_batched_cp_equals_tensorly_parafac() -> None:
    rng = np.random.default_rng(11)
    n, r = 6, 5
    f = [rng.standard_normal((n, d, r)) + 1j * rng.standard_normal((n, d, r)) for d in (24, 11, 24)]
    w = np.array([1.0, 0.6, 0.35, 0.2, 0.1])
    x = np.einsum("lir,ljr,lkr,r->lijk", *f, w)
    x = x + 0.003 * (rng.standard_normal(x.shape) + 1j * rng.standard_normal(x.shape))
    x = x.astype(np.complex64)
    ours, ref = cp_batched(x, r, n_iter=200, tol=1e-10, ridge=0.0), cp_reference(x, r)
    (_, res_b), (_, res_t) = _residual(x, ours), _residual(x, ref)
    # never a worse fit than tensorly (whose SVD-initialised ALS can stall in a swamp) ...
    assert np.all(res_b <= res_t * (1 + 1e-4))
    same = np.abs(res_b - res_t) <= 1e-4 * res_t
    assert same.sum() >= 4
    # ... and where both reach the same optimum, the same components
    wb, ab, bb, cb = ours
    wt, at, bt, ct = ref
    for li in np.flatnonzero(same):
        ib, it = np.argsort(-wb[li]), np.argsort(-wt[li])
        np.testing.assert_allclose(wb[li, ib], wt[li, it], rtol=1e-3)
        for fb_, ft_ in ((ab, at), (bb, bt), (cb, ct)):
            assert np.all(_congruence(fb_[li][:, ib], ft_[li][:, it]) > 0.9999)


@pytest.mark.parametrize("tx_power_dbm", [23.0, 3.0])
def test_batched_cp_matches_tensorly_on_channel_tensors(tx_power_dbm: float) -> None:
    paths = planted_paths(4, np.random.default_rng(2))
    cfg = ChannelConfig(tx_power_dbm=tx_power_dbm)
    x = synthesize(paths, RX, TX, cfg, link_seeds(0, "t", 0, range(4))).tensor
    ecfg = ExtractConfig()
    # unregularised (ridge 0) like tensorly; the default ridge only adds Tikhonov shrinkage
    ours = cp_batched(x, 5, ecfg.max_iter, ecfg.tol, 0.0, ecfg.n_full_iter)
    (rec_b, res_b), (rec_t, res_t) = _residual(x, ours), _residual(x, cp_reference(x, 5))
    assert np.all(res_b <= res_t * (1 + 1e-3))
    if tx_power_dbm > 10:  # signal-dominated: the same rank-5 model
        diff = np.linalg.norm((rec_b - rec_t).reshape(4, -1), axis=1)
        assert np.all(diff < 1e-3 * np.linalg.norm(x.reshape(4, -1), axis=1))


@pytest.mark.parametrize("method", ["cp", "svd"])
def test_planted_paths_recovered_at_high_snr(method: str) -> None:
    paths = planted_paths(40, np.random.default_rng(1))
    cfg = ChannelConfig()  # 5 m, 23 dBm: beamformed SNR ~ 50-57 dB
    meas = synthesize(paths, RX, TX, cfg, link_seeds(1, "planted", 0, range(40)))
    est = estimate(meas, RX, TX, ExtractConfig(method=method))
    snr_true = path_snr_db(paths, cfg)
    e_aoa, e_aod, e_snr, dly = _match(est, paths, snr_true)
    # sorted by SNR, all five valid
    assert est.valid.all()
    assert np.all(np.diff(est.snr_db, axis=1) <= 0)
    if method == "cp":
        assert e_aoa.max() < 0.5 and e_aod.max() < 0.5
        assert np.abs(e_snr).max() < 0.5
        true_rel = paths.delay_s - meas.center_delay_s[:, None]
        assert np.abs(dly - true_rel).max() * cfg.sample_rate_hz < 0.05
    else:  # the study's estimator: AoD on the codeword grid, cross-talk between paths
        assert np.median(e_aoa) < 0.5
        assert np.median(e_aod) < 7.5 and e_aod.max() <= 15.0  # within one codeword step
        assert np.median(np.abs(e_snr)) < 1.0


def test_cp_degrades_gracefully_with_noise() -> None:
    paths = planted_paths(60, np.random.default_rng(4))
    med, frac_valid, wrong = [], [], []
    for p_dbm in (23.0, -7.0, -17.0, -27.0):
        cfg = ChannelConfig(tx_power_dbm=p_dbm)
        meas = synthesize(paths, RX, TX, cfg, link_seeds(2, "noise", 0, range(60)))
        est = estimate(meas, RX, TX, ExtractConfig())
        e_aoa, *_ = _match(est, paths, path_snr_db(paths, cfg))
        med.append(np.nanmedian(e_aoa[:, 0]) if est.valid.any() else np.inf)
        frac_valid.append(est.valid.mean())
        # a reported (valid) component far from every true path counts as wrong
        d = _ang_err(est.aoa_az_deg[:, :, None], paths.aoa_az_deg[:, None, :]).min(axis=2)
        wrong.append(np.mean(d[est.valid] > 5.0) if est.valid.any() else 0.0)
    assert med[0] < 0.1 and med[1] < 0.5 and med[2] < 2.0  # ~57, 27, 17 dB beamformed SNR
    assert med[0] <= med[1] <= med[2]
    assert frac_valid[0] == 1.0 and frac_valid[0] >= frac_valid[1] >= frac_valid[2] >= frac_valid[3]
    assert frac_valid[3] < 0.2  # ~7 dB: mostly below the noise floor, marked invalid
    assert max(wrong) < 0.05


@pytest.mark.parametrize("method", ["cp", "svd"])
def test_outage_and_pure_noise_give_no_paths(method: str) -> None:
    paths = paths_from_lists([[]] * 150, max_paths=2)
    meas = synthesize(paths, RX, TX, ChannelConfig(), link_seeds(3, "out", 0, range(150)))
    est = estimate(meas, RX, TX, ExtractConfig(method=method))
    assert not est.valid.any()
    assert np.isnan(est.snr_db).all() and np.isnan(est.aoa_az_deg).all()
    # the noise floor also holds when the link is not flagged as outage
    flagged = dataclasses.replace(meas, link_ok=np.ones(150, bool))
    est = estimate(flagged, RX, TX, ExtractConfig(method=method))
    assert est.valid.mean() < 0.002


def test_estimates_contract_shapes_and_dtypes() -> None:
    paths = planted_paths(3, np.random.default_rng(0))
    meas = synthesize(paths, RX, TX, ChannelConfig(), [1, 2, 3])
    est = estimate(meas, RX, TX, ExtractConfig(n_paths=4))
    for name in ("snr_db", "aoa_az_deg", "aod_az_deg", "delay_s", "peak_frac"):
        a = getattr(est, name)
        assert a.shape == (3, 4) and a.dtype == np.float32
    assert est.valid.dtype == bool
    assert np.all((est.aoa_az_deg > -180) & (est.aoa_az_deg <= 180))
    d = ChannelConfig().n_delay  # peak_frac = max / mean of |delay correlation| over d taps
    assert np.all((est.peak_frac >= 1) & (est.peak_frac <= d))


def test_extract_config_validation() -> None:
    cfg = ExtractConfig(method="svd", rank=6, n_paths=5)
    assert ExtractConfig(**cfg.to_dict()) == cfg
    with pytest.raises(ConfigError, match="method"):
        ExtractConfig(method="music")
    with pytest.raises(ConfigError, match="n_paths"):
        ExtractConfig(rank=3, n_paths=5)
    with pytest.raises(ConfigError, match="aoa_grid_deg"):
        ExtractConfig(aoa_grid_deg=2.0)
    assert ExtractConfig(detect_db=None).detect_db is None
    for bad in ("12", True, float("nan")):
        with pytest.raises(ConfigError, match="detect_db"):
            ExtractConfig(detect_db=bad)
    meas = synthesize(planted_paths(1, np.random.default_rng(0)), RX, TX, ChannelConfig(), [0])
    cut = dataclasses.replace(meas, tensor=meas.tensor[:, :8])
    with pytest.raises(ConfigError, match="does not match"):
        estimate(cut, RX, TX, ExtractConfig())


def _links(meas, rows):
    """The measurement of the links ``rows`` only."""
    return dataclasses.replace(
        meas,
        tensor=meas.tensor[rows],
        center_delay_s=meas.center_delay_s[rows],
        link_ok=meas.link_ok[rows],
    )


@pytest.mark.parametrize("method", ["cp", "svd"])
def test_estimates_do_not_depend_on_batching(method: str) -> None:
    from wdtgen.testing import random_indoor_paths

    paths = random_indoor_paths(40, np.random.default_rng(8))
    meas = synthesize(paths, RX, TX, ChannelConfig(), link_seeds(4, "b", 0, range(40)))
    full = estimate(meas, RX, TX, ExtractConfig(method=method))
    small = estimate(meas, RX, TX, ExtractConfig(method=method, chunk_links=7))
    sub = np.array([33, 2, 17])
    part = estimate(_links(meas, sub), RX, TX, ExtractConfig(method=method))
    for name in ("snr_db", "aoa_az_deg", "aod_az_deg", "delay_s", "valid"):
        a = getattr(full, name)
        np.testing.assert_array_equal(getattr(small, name), a)
        np.testing.assert_array_equal(getattr(part, name), a[sub])


def test_aoa_scan_is_non_coherent_across_rx_arrays() -> None:
    """A phase rotation of any RX array (no phase sync between arrays) changes no estimate."""
    paths = planted_paths(10, np.random.default_rng(6))
    meas = synthesize(paths, RX, TX, ChannelConfig(), link_seeds(5, "phase", 0, range(10)))
    rot = np.exp(1j * np.array([0.0, 2.1, -1.3], dtype=np.float32)).astype(np.complex64)
    x = (meas.tensor.reshape(10, 3, 8, 11, 24) * rot[None, :, None, None, None]).reshape(
        meas.tensor.shape
    )
    a = estimate(meas, RX, TX, ExtractConfig())
    b = estimate(dataclasses.replace(meas, tensor=x), RX, TX, ExtractConfig())
    np.testing.assert_allclose(b.aoa_az_deg, a.aoa_az_deg, atol=1e-2)
    np.testing.assert_allclose(b.aod_az_deg, a.aod_az_deg, atol=1e-2)
    np.testing.assert_allclose(b.snr_db, a.snr_db, atol=1e-2)


def _share_cell(est, cfg, i):
    """Pairs of valid components of link i that lie within one resolution cell."""
    v = np.flatnonzero(est.valid[i])
    aoa, aod = est.aoa_az_deg[i][v], est.aod_az_deg[i][v]
    dly = est.delay_s[i][v] * ChannelConfig().sample_rate_hz
    out = 0
    for a in range(len(v)):
        for b in range(a + 1, len(v)):
            out += (
                _ang_err(aoa[a], aoa[b]) < cfg.merge_aoa_deg
                and _ang_err(aod[a], aod[b]) < cfg.merge_aod_deg
                and abs(dly[a] - dly[b]) < cfg.merge_delay_samples
            )
    return out


@pytest.mark.parametrize("n_paths", [1, 2, 3, 4, 5])
def test_no_duplicate_components_when_the_link_has_fewer_paths_than_the_rank(n_paths):
    paths = planted_paths(80, np.random.default_rng(10 + n_paths), n_paths=n_paths)
    ecfg = ExtractConfig()
    # beamformed SNR of the strongest path about 15 (matched-filter detection), 60 and 30 dB
    for p_dbm in (-22.0, 23.0, -7.0):
        cfg = ChannelConfig(tx_power_dbm=p_dbm)
        meas = synthesize(paths, RX, TX, cfg, link_seeds(4, "dup", n_paths, range(80)))
        est = estimate(meas, RX, TX, ecfg)
        # Planted paths are 360 / n apart in AoA and AoD: all resolvable.
        assert (est.valid.sum(axis=1) <= n_paths).all()
        assert sum(_share_cell(est, ecfg, i) for i in range(80)) == 0
        if p_dbm > 10:
            assert (est.valid.sum(axis=1) == n_paths).mean() >= 0.95
    # Without the merge, rank 5 splits a lone path into copies: the criterion is not vacuous.
    if n_paths == 1:
        raw = ExtractConfig(merge_aoa_deg=0.0)
        est = estimate(meas, RX, TX, raw)
        assert (est.valid.sum(axis=1) > 1).mean() > 0.1


def test_single_path_links_report_exactly_one_component():
    paths = planted_paths(300, np.random.default_rng(21), n_paths=1)
    for p_dbm in (23.0, -7.0):
        cfg = ChannelConfig(tx_power_dbm=p_dbm)
        meas = synthesize(paths, RX, TX, cfg, link_seeds(5, "one", 0, range(300)))
        assert path_snr_db(paths, cfg).min() > 25.0
        est = estimate(meas, RX, TX, ExtractConfig())
        assert (est.valid.sum(axis=1) == 1).mean() >= 0.99
        e_aoa = _ang_err(est.aoa_az_deg[:, 0], paths.aoa_az_deg[:, 0])
        assert np.median(e_aoa) <= 0.1 if p_dbm > 10 else np.median(e_aoa) <= 0.3


def _single_paths_at(n, snr_db, seed):
    """n single-path links, TX power set so that the median beamformed SNR is ``snr_db``."""
    paths = planted_paths(n, np.random.default_rng(seed), n_paths=1)
    p = 23.0 + snr_db - np.median(path_snr_db(paths, ChannelConfig())[:, 0])
    cfg = ChannelConfig(tx_power_dbm=float(p))
    meas = synthesize(paths, RX, TX, cfg, link_seeds(6, "weak", seed, range(n)))
    return paths, meas, path_snr_db(paths, cfg)[:, 0]


def test_weak_single_paths_are_detected_exactly_once():
    """10-15 dB beamformed SNR: the HOSVD start of CP is noise-dominated there; the matched-filter
    detection finds the path, exactly once."""
    paths, meas, snr = _single_paths_at(400, 13.0, 31)
    sel = (snr >= 10.0) & (snr < 15.0)
    assert sel.sum() > 250
    est = estimate(meas, RX, TX, ExtractConfig())
    n_valid = est.valid.sum(axis=1)[sel]
    assert (n_valid == 1).mean() >= 0.99
    e_aoa = _ang_err(est.aoa_az_deg[:, 0], paths.aoa_az_deg[:, 0])[sel]
    assert np.nanmedian(e_aoa) < 1.5 and np.mean(e_aoa > 5.0) <= 0.01
    e_aod = _ang_err(est.aod_az_deg[:, 0], paths.aod_az_deg[:, 0])[sel]
    assert np.nanmedian(e_aod) < 3.0
    # without the detection CP misses most of them
    plain = estimate(meas, RX, TX, ExtractConfig(detect_db=None))
    assert (plain.valid.sum(axis=1)[sel] == 1).mean() < 0.6


def test_pure_noise_links_give_almost_no_detection():
    """The detection threshold sits above the matched-filter maximum of (almost) all pure-noise
    tensors (docs/antenna-channel.md: 0.1 % of links at the default 12.5 dB)."""
    n = 2000
    meas = synthesize(
        paths_from_lists([[]] * n, max_paths=1),
        RX,
        TX,
        ChannelConfig(),
        link_seeds(7, "n", 0, range(n)),
    )
    meas = dataclasses.replace(meas, link_ok=np.ones(n, bool))  # not flagged as outage
    est = estimate(meas, RX, TX, ExtractConfig())
    assert est.valid.any(axis=1).mean() <= 0.005
    assert est.valid.sum(axis=1).max() <= 1


def test_estimates_with_detection_are_bitwise_deterministic():
    """Weak links (detection active) give bitwise identical estimates for a fixed seed, any batch
    size and any subset."""
    paths, meas, snr = _single_paths_at(90, 12.0, 41)
    cfg = ExtractConfig()
    a = estimate(meas, RX, TX, cfg)
    assert a.valid.any(axis=1).mean() > 0.8
    b = estimate(meas, RX, TX, cfg)
    small = estimate(meas, RX, TX, dataclasses.replace(cfg, chunk_links=7))
    sub = np.array([77, 3, 40, 41, 12])
    part = estimate(_links(meas, sub), RX, TX, cfg)
    for name in ("snr_db", "aoa_az_deg", "aod_az_deg", "delay_s", "peak_frac", "valid"):
        ref = getattr(a, name)
        np.testing.assert_array_equal(getattr(b, name), ref)
        np.testing.assert_array_equal(getattr(small, name), ref)
        np.testing.assert_array_equal(getattr(part, name), ref[sub])
