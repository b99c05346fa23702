"""peak_frac is the original peakFrac: max / mean of the path's delay-correlation magnitude."""

from __future__ import annotations

import numpy as np
import pytest

from wdtgen.antenna import load_device
from wdtgen.channel import ChannelConfig, synthesize
from wdtgen.extract import ExtractConfig, estimate
from wdtgen.testing import paths_from_lists

RX, TX = load_device("rx-3x-ula-1x8"), load_device("tx-3x-upa-2x4")


def _expected(offset_samples: float, half_window: int) -> float:
    d = np.arange(-half_window, half_window + 1)
    mag = np.abs(np.sinc(d - offset_samples))
    return float(mag.max() / mag.mean())


@pytest.mark.parametrize("method", ["cp", "svd"])
@pytest.mark.parametrize("offset", [0.0, 0.25, 0.5])
def test_peak_frac_of_one_path_is_the_sinc_peak_to_mean(method, offset):
    cfg = ChannelConfig(add_noise=False, random_timing_offset=False, random_path_phase=False)
    fs = cfg.sample_rate_hz
    # the strongest tap lands at round(delay fs); the pulse sits `offset` samples after it
    delay = (40 + offset) / fs
    paths = paths_from_lists([[(1e-4, delay, 30.0, -60.0)]] * 4)
    meas = synthesize(paths, RX, TX, cfg, [1, 2, 3, 4])
    est = estimate(meas, RX, TX, ExtractConfig(method=method))
    pf = est.peak_frac[:, 0]
    want = _expected(offset if offset < 0.5 else -0.5, cfg.half_window)  # round(40.5) = 40
    np.testing.assert_allclose(pf, want, rtol=2e-3)
    assert est.valid[:, 0].all()


def test_peak_frac_falls_with_noise():
    """A weak path's correlation is buried in noise: its peak-to-mean ratio drops toward the
    noise-only value, while a strong path keeps the noise-free one."""
    cfg = ChannelConfig(random_timing_offset=False, random_path_phase=False)
    fs = cfg.sample_rate_hz
    strong = paths_from_lists([[(1e-4, 40 / fs, 30.0, -60.0)]] * 50)  # 53 dB
    weak = paths_from_lists([[(2e-6, 40 / fs, 30.0, -60.0)]] * 50)  # beamformed SNR 19 dB
    pf = {}
    for name, p in (("strong", strong), ("weak", weak)):
        meas = synthesize(p, RX, TX, cfg, np.arange(50))
        est = estimate(meas, RX, TX, ExtractConfig())
        pf[name] = np.nanmedian(np.where(est.valid[:, 0], est.peak_frac[:, 0], np.nan))
    assert pf["strong"] > 10.5 and pf["weak"] < 0.8 * pf["strong"]
