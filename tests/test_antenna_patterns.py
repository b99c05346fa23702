"""Element and array patterns: energy conservation, 3GPP shape, whitening, sector coverage."""

from __future__ import annotations

import numpy as np
import pytest

from wdtgen.antenna import ArrayGeometry, list_antennas, load_device, load_element


def _fibonacci_sphere(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Near-uniform points on the sphere (a quadrature independent of the implementation's)."""
    i = np.arange(n) + 0.5
    el = np.degrees(np.arcsin(1 - 2 * i / n))
    az = np.mod(np.degrees(np.pi * (1 + 5**0.5) * i), 360.0) - 180.0
    return az, el


ELEMENTS = [e.name for e in list_antennas() if e.kind == "element"]


@pytest.mark.parametrize("name", ELEMENTS)
def test_element_has_unit_average_power_gain(name: str) -> None:
    az, el = _fibonacci_sphere(400_000)
    avg = load_element(name).gain(az, el).mean()
    assert avg == pytest.approx(1.0, rel=2e-3)


def test_3gpp_element_shape() -> None:
    e = load_element("patch-28ghz-3gpp")
    peak = e.gain(0.0, 0.0)
    assert 10 * np.log10(e.gain(32.5, 0.0) / peak) == pytest.approx(-3.0, abs=1e-9)
    assert 10 * np.log10(e.gain(0.0, 32.5) / peak) == pytest.approx(-3.0, abs=1e-9)
    assert 10 * np.log10(e.gain(180.0, 0.0) / peak) == pytest.approx(-30.0, abs=1e-9)
    # energy-normalised peak: the 38.901 shape at nominal 8 dBi averages to ~ -1.8 dB
    assert 9.0 < e.peak_gain_dbi < 10.5


def test_cavity_patch_is_front_facing() -> None:
    e = load_element("patch-28ghz-cavity")
    assert e.gain(0.0, 0.0) > 3.0  # > 4.8 dBi at boresight
    back_db = 10 * np.log10(e.gain(180.0, 0.0) / e.gain(0.0, 0.0))
    assert back_db == pytest.approx(-20.0 - 10 * np.log10(e.gain(0.0, 0.0) / e._scale), abs=1e-6)


@pytest.mark.parametrize("name", ["rx-3x-ula-1x8", "tx-3x-upa-2x4"])
def test_whitened_signatures_have_identity_average_covariance(name: str) -> None:
    arr = load_device(name).arrays[1]
    az, el = _fibonacci_sphere(200_000)
    s = arr.signature(az, el)
    cov = s.T @ s.conj() / s.shape[0]
    np.testing.assert_allclose(cov, np.eye(arr.n_elements), atol=5e-3)


def test_plane_wave_phase_progression() -> None:
    arr = ArrayGeometry("t", (1, 4), (0.5, 0.5), 30.0, 0.0, load_element("isotropic"))
    b = arr.raw_signature(np.array([30.0 + 20.0]), np.array([0.0]))[0]
    np.testing.assert_allclose(b[1:] / b[:-1], np.exp(1j * np.pi * np.sin(np.radians(20.0))))
    np.testing.assert_allclose(np.abs(b), 1.0)


@pytest.mark.parametrize("name", ["rx-3x-ula-1x8", "tx-3x-upa-2x4"])
def test_three_sectors_cover_360_degrees(name: str) -> None:
    dev = load_device(name)
    az = np.arange(-180.0, 180.0, 0.25)
    best = dev.array_gain(az, 0.0).max(axis=1)
    ripple_db = 10 * np.log10(best.max() / best.min())
    # measured: 1.7 dB (1x8 ULA), 4.3 dB (2x4 UPA) -- "about 3-4 dB"
    assert ripple_db <= 4.5
    assert 10 * np.log10(best.min()) > 10.0  # every direction has > 10 dB array gain


def test_codeword_gain_is_beamforming_gain_and_best_at_its_direction() -> None:
    tx = load_device("tx-3x-upa-2x4")
    cb = tx.codebook
    r = tx.codeword_response(cb.az_deg, cb.el_deg)  # (C, C): direction x codeword
    g = np.abs(r) ** 2
    np.testing.assert_array_equal(np.argmax(g, axis=1), np.arange(cb.n_codewords))
    own = tx.array_gain(cb.az_deg, cb.el_deg)[np.arange(cb.n_codewords), cb.array_index]
    np.testing.assert_allclose(np.diag(g), own, rtol=1e-9)
