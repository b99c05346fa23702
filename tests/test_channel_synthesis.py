"""Channel synthesis: signal model, noise power, SNR scaling, window, determinism by seed."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from wdtgen.antenna import load_device
from wdtgen.channel import ChannelConfig, link_seeds, path_snr_db, synthesize
from wdtgen.errors import ConfigError
from wdtgen.testing import paths_from_lists, planted_paths, random_indoor_paths

RX, TX = load_device("rx-3x-ula-1x8"), load_device("tx-3x-upa-2x4")
QUIET = ChannelConfig(
    add_noise=False, random_path_phase=False, random_array_phase=False, random_timing_offset=False
)


def test_noise_power_is_ktb_plus_loss() -> None:
    cfg = ChannelConfig()
    expect_dbm = -174.0 + 10 * math.log10(400e6) + 6.0
    assert 10 * math.log10(cfg.noise_power_w) + 30 == pytest.approx(expect_dbm)
    paths = paths_from_lists([[]] * 40, max_paths=3)  # outage: noise only
    meas = synthesize(paths, RX, TX, cfg, link_seeds(0, "m", 0, range(40)))
    assert not meas.link_ok.any() and np.isnan(meas.center_delay_s).all()
    x = meas.tensor
    assert x.shape == (40, 24, 11, 24) and x.dtype == np.complex64
    p = np.mean(np.abs(x.astype(np.complex128)) ** 2)
    assert p == pytest.approx(cfg.noise_power_w, rel=0.02)
    # circular: real and imaginary parts equal and uncorrelated
    assert np.var(x.real) == pytest.approx(np.var(x.imag), rel=0.03)
    assert abs(np.mean(x.real * x.imag)) < 0.02 * np.var(x.real)


def test_single_path_is_the_rank_one_model() -> None:
    g, tau = 1e-4 * np.exp(0.3j), 37.5e-9  # exactly 15 samples at 400 MHz
    paths = paths_from_lists([[(g, tau, 40.0, -70.0, 10.0, 5.0)]])
    meas = synthesize(paths, RX, TX, QUIET, [1])
    x = meas.tensor[0].astype(np.complex128)
    s_rx = RX.signatures(40.0, 10.0).reshape(-1)
    b_tx = TX.codeword_response(-70.0, 5.0)
    pulse = np.zeros(11)
    pulse[5] = 1.0  # integer delay: all energy on the centre tap
    want = np.sqrt(QUIET.tx_power_w) * g * np.einsum("m,d,c->mdc", s_rx, pulse, b_tx)
    np.testing.assert_allclose(x, want, rtol=2e-6, atol=1e-6 * np.abs(want).max())
    assert meas.center_delay_s[0] == pytest.approx(tau)


def test_fractional_delay_uses_sinc_and_centres_on_strongest_path() -> None:
    paths = paths_from_lists([[(1e-4, 30.3e-9, 0.0, 0.0), (3e-5, 34.0e-9, 100.0, 100.0)]])
    meas = synthesize(paths, RX, TX, QUIET, [0])
    taps = np.sum(np.abs(meas.tensor[0].astype(np.complex128)) ** 2, axis=(0, 2))
    assert int(np.argmax(taps)) == 5
    # centre tap at round(30.3 ns * 400 MHz) = 12 samples = 30 ns
    assert meas.center_delay_s[0] == pytest.approx(30e-9)


def test_window_size_follows_config() -> None:
    cfg = dataclasses.replace(QUIET, half_window=3)
    meas = synthesize(planted_paths(2, np.random.default_rng(0)), RX, TX, cfg, [1, 2])
    assert meas.tensor.shape == (2, 24, 7, 24)


def test_ten_db_tx_power_moves_true_snr_by_ten_db() -> None:
    paths = random_indoor_paths(20, np.random.default_rng(3))
    a = path_snr_db(paths, ChannelConfig(tx_power_dbm=23.0))
    b = path_snr_db(paths, ChannelConfig(tx_power_dbm=13.0))
    ok = paths.valid
    np.testing.assert_allclose(a[ok] - b[ok], 10.0, atol=1e-9)
    meas_a = synthesize(paths, RX, TX, dataclasses.replace(QUIET, tx_power_dbm=23.0), range(20))
    meas_b = synthesize(paths, RX, TX, dataclasses.replace(QUIET, tx_power_dbm=13.0), range(20))
    ea = np.sum(np.abs(meas_a.tensor.astype(np.complex128)) ** 2)
    eb = np.sum(np.abs(meas_b.tensor.astype(np.complex128)) ** 2)
    assert 10 * np.log10(ea / eb) == pytest.approx(10.0, abs=1e-4)


def test_bitwise_deterministic_and_independent_of_batching() -> None:
    paths = random_indoor_paths(12, np.random.default_rng(5))
    seeds = link_seeds(7, "house-1", 3, np.arange(12))
    cfg = ChannelConfig()
    a = synthesize(paths, RX, TX, cfg, seeds).tensor
    b = synthesize(paths, RX, TX, cfg, seeds).tensor
    assert np.array_equal(a.view(np.uint32), b.view(np.uint32))
    # the same link computed alone or in another order gives the same bits
    order = np.array([11, 3, 0, 7])
    sub = _take(paths, order)
    c = synthesize(sub, RX, TX, cfg, seeds[order]).tensor
    assert np.array_equal(c.view(np.uint32), a[order].view(np.uint32))
    # a different seed changes the measurement
    d = synthesize(paths, RX, TX, cfg, link_seeds(8, "house-1", 3, np.arange(12))).tensor
    assert not np.array_equal(a, d)


def _take(paths, idx):
    fields = {}
    for f in dataclasses.fields(paths):
        v = getattr(paths, f.name)
        fields[f.name] = v if f.name == "tx_position" else v[idx]
    return type(paths)(**fields)


def test_link_seeds_are_distinct_and_stable() -> None:
    s = link_seeds(1, "a", 0, np.arange(1000))
    assert len(np.unique(s)) == 1000
    assert np.array_equal(s, link_seeds(1, "a", 0, np.arange(1000)))
    for other in (
        link_seeds(2, "a", 0, np.arange(1000)),
        link_seeds(1, "b", 0, np.arange(1000)),
        link_seeds(1, "a", 1, np.arange(1000)),
    ):
        assert not np.any(other == s)


def test_seed_sequence_input_and_seed_count_check() -> None:
    paths = planted_paths(3, np.random.default_rng(0))
    m1 = synthesize(paths, RX, TX, ChannelConfig(), np.random.SeedSequence(4))
    m2 = synthesize(paths, RX, TX, ChannelConfig(), np.random.SeedSequence(4).spawn(3))
    assert np.array_equal(m1.tensor, m2.tensor)
    with pytest.raises(ConfigError, match="one seed per link"):
        synthesize(paths, RX, TX, ChannelConfig(), [1, 2])


def test_config_validation_and_round_trip() -> None:
    cfg = ChannelConfig(tx_power_dbm=10.0, max_paths=7)
    assert ChannelConfig(**cfg.to_dict()) == cfg
    with pytest.raises(ConfigError, match="max_paths"):
        ChannelConfig(max_paths=0)
    with pytest.raises(ConfigError, match="sample_rate_hz"):
        ChannelConfig(sample_rate_hz=-1.0)
    with pytest.raises(ConfigError, match="half_window"):
        ChannelConfig(half_window=2.5)
    with pytest.raises(ConfigError, match="differs from ChannelConfig"):
        synthesize(planted_paths(1, np.random.default_rng(0)), TX, TX, ChannelConfig(), [0])


def test_only_the_strongest_max_paths_are_used() -> None:
    paths = paths_from_lists([[(1e-4, 20e-9, 0.0, 0.0), (5e-5, 21e-9, 90.0, 90.0)]])
    one = synthesize(paths, RX, TX, dataclasses.replace(QUIET, max_paths=1), [0]).tensor
    alone = synthesize(paths_from_lists([[(1e-4, 20e-9, 0.0, 0.0)]]), RX, TX, QUIET, [0]).tensor
    np.testing.assert_array_equal(one, alone)
