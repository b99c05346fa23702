"""Grid scans of estimated factors against the array and pulse models, with sub-grid refinement.

All scans evaluate a matched-filter score on a uniform grid, take the best grid point and refine
it by fitting a parabola through it and its two neighbours (circularly for angles). Scores are
normalised so that the noise-free peak equals the factor's squared correlation with the model
(<= 1, = 1 for a perfect fit).

AoA, non-coherent across RX arrays (each array has an unknown phase): for a unit-norm RX factor
f = [f_1; ...; f_A],  S(theta) = (sum_a |s_a(theta)^H f_a|)^2 / sum_a |s_a(theta)|^2, which is
the maximum over per-array phases of |<e^{j phi} s(theta), f>|^2 / |s|^2, so the noise-free
maximum is exactly at the true angle.
AoD, from magnitudes only (codewords are separate bursts): the same form with |B_c(phi)| and |f_c|.
Delay, coherent over the taps: S(tau) = |p(tau)^H f|^2 / |p(tau)|^2, p_d(tau) = sinc(d - h - tau).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..antenna.device import Device


@dataclass(frozen=True, eq=False)
class ScanTables:
    """Precomputed model responses on the scan grids (azimuth at elevation 0).

    aoa_grid_deg (G,), rx_conj (A, N, G) conj signatures, rx_norm2 (A, G) |s_a|^2;
    aod_grid_deg (H,), tx_abs (C, H) |B_c|, tx_norm2 (H,) sum_c |B_c|^2, tx_best (H,) max_c |B_c|^2;
    delay_grid (T,) [samples], pulse_conj (D, T), pulse_norm2 (T,).
    """

    aoa_grid_deg: np.ndarray
    rx_conj: np.ndarray
    rx_norm2: np.ndarray
    aod_grid_deg: np.ndarray
    tx_abs: np.ndarray
    tx_norm2: np.ndarray
    tx_best: np.ndarray
    delay_grid: np.ndarray
    pulse_conj: np.ndarray
    pulse_norm2: np.ndarray


def scan_tables(
    rx: Device, tx: Device, half_window: int, aoa_step: float, aod_step: float, tau_step: float
) -> ScanTables:
    aoa = -180.0 + aoa_step * np.arange(int(round(360.0 / aoa_step)))
    s = rx.signatures(aoa, 0.0)  # (G, A, N)
    aod = -180.0 + aod_step * np.arange(int(round(360.0 / aod_step)))
    b = np.abs(tx.codeword_response(aod, 0.0)).T  # (C, H)
    tau = np.arange(-half_window, half_window + tau_step / 2, tau_step)
    d = np.arange(2 * half_window + 1) - half_window
    p = np.sinc(d[:, None] - tau[None, :])
    return ScanTables(
        aoa,
        np.ascontiguousarray(s.conj().transpose(1, 2, 0)).astype(np.complex64),
        np.sum(np.abs(s) ** 2, axis=2).T,
        aod,
        b,
        np.sum(b**2, axis=0),
        np.max(b**2, axis=0),
        tau,
        p,
        np.sum(p**2, axis=0),
    )


def _refine(score: np.ndarray, circular: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Best index (n,), sub-grid offset in steps (n,) in [-0.5, 0.5], peak value (n,)."""
    n, g = score.shape
    k = np.argmax(score, axis=1)
    rows = np.arange(n)
    if circular:
        lo, hi = score[rows, (k - 1) % g], score[rows, (k + 1) % g]
    else:
        lo = score[rows, np.maximum(k - 1, 0)]
        hi = score[rows, np.minimum(k + 1, g - 1)]
    mid = score[rows, k]
    den = lo - 2 * mid + hi
    with np.errstate(divide="ignore", invalid="ignore"):
        off = np.where(den < 0, 0.5 * (lo - hi) / den, 0.0)
    off = np.clip(off, -0.5, 0.5)
    if not circular:
        off = np.where((k == 0) | (k == g - 1), 0.0, off)
    peak = mid - 0.25 * (lo - hi) * off
    return k, off, peak


def scan_aoa(f_rx: np.ndarray, t: ScanTables, n_arrays: int):
    """f_rx (n, A N) unit-norm RX factors -> AoA [deg] (n,), score (n,), best-array share (n,)."""
    n = f_rx.shape[0]
    f = np.ascontiguousarray(f_rx.reshape(n, n_arrays, -1).transpose(1, 0, 2), dtype=np.complex64)
    amp = sum(np.abs(f[a] @ t.rx_conj[a]) for a in range(n_arrays))  # (n, G)
    score = amp**2 / t.rx_norm2.sum(axis=0)[None]
    k, off, peak = _refine(score, circular=True)
    step = t.aoa_grid_deg[1] - t.aoa_grid_deg[0]
    az = t.aoa_grid_deg[k] + off * step
    share = t.rx_norm2[:, k].max(axis=0) / t.rx_norm2[:, k].sum(axis=0)
    return np.mod(az + 180.0, 360.0) - 180.0, peak, share


def scan_aod(f_tx: np.ndarray, t: ScanTables):
    """f_tx (n, C) unit-norm codeword factors -> AoD [deg] (n,), score (n,), best-codeword share."""
    amp = np.abs(f_tx) @ t.tx_abs  # (n, H)
    score = amp**2 / t.tx_norm2[None]
    k, off, peak = _refine(score, circular=True)
    step = t.aod_grid_deg[1] - t.aod_grid_deg[0]
    az = t.aod_grid_deg[k] + off * step
    return np.mod(az + 180.0, 360.0) - 180.0, peak, t.tx_best[k] / t.tx_norm2[k]


def scan_delay(f_d: np.ndarray, t: ScanTables):
    """f_d (n, D) delay factors -> delay [samples] rel. to the centre tap (n,), score, |p|^2."""
    score = np.abs(f_d @ t.pulse_conj) ** 2 / t.pulse_norm2[None]
    k, off, peak = _refine(score, circular=False)
    step = t.delay_grid[1] - t.delay_grid[0]
    tau = t.delay_grid[k] + off * step
    norm2 = np.sum(
        np.sinc(np.arange(f_d.shape[1])[None] - f_d.shape[1] // 2 - tau[:, None]) ** 2, 1
    )
    return tau, peak, norm2
