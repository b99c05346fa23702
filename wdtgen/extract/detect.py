"""Structured matched-filter (beam-scan) detection of a weak path straight from the raw tensor.

The CP fit starts from a truncated HOSVD of each link tensor. A path whose energy is below the
top singular value of the noise unfoldings cannot steer those subspaces: at a beamformed SNR of
10 dB a single path holds ~14 dB x N of energy in the 24 x 11 x 24 tensor, while the largest
squared singular value of a noise-only mode-1 unfolding (24 x 264) is ~26 dB x N, so the rank-5
RX subspace captures no more of the path than a random one (docs/antenna-channel.md). A
matched filter with the known models integrates the whole path energy coherently instead:

    T(theta, tau, phi) = (sum_a |s_a(theta)^H X_a x_2 p(tau) x_3 conj(B(phi))|)^2
                         / (sum_a |s_a(theta)|^2 |p(tau)|^2 |B(phi)|^2)

coherent over the RX elements of one array, the delay taps (sinc pulse p) and the codewords
(complex codeword responses B_c: the bursts of one sweep are phase-coherent in the measurement
model), non-coherent across the RX arrays (each has an unknown phase, as in the AoA scan). For
one path at the grid point, T ~ its whole energy; for noise, T / N at one cell is ~ Exp(1) and
its maximum over the grid stays below ``ExtractConfig.detect_db`` in (almost) all links.

The delay scan covers the centre tap +- half a sample only: the measurement window is centred on
the tap of the strongest path, so the strongest path of a link always lies there (fewer cells
also lower the noise maximum). RX arrays are evaluated only where they see at least 1 % of the
total signature energy (their front half-plane).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..antenna.device import Device

AOA_STEP_DEG = 3.0  # < 1/4 of the 1x8 RX half-power beamwidth (~13 deg): <= 0.15 dB scallop
AOD_STEP_DEG = 5.0  # ~1/5 of the 2x4 TX beamwidth (~26 deg)
DELAY_GRID = np.array([-0.5, -0.25, 0.0, 0.25, 0.5])  # samples from the centre tap
MIN_ARRAY_SHARE = 0.01  # an RX array enters the score where |s_a|^2 >= 1 % of sum_a |s_a|^2
SUB_CHUNK = 32  # links per scan batch (memory: SUB_CHUNK x G x T x H float32)


@dataclass(frozen=True, eq=False)
class DetectTables:
    """Unit-norm model responses on the detection grids (azimuth at elevation 0).

    aoa_deg (G,); rx_conj[a] (G_a, N) conj RX signatures of array a on its grid points
    rx_start[a] + 0 .. G_a - 1 (mod G, a contiguous arc), scaled by 1 / sqrt(sum_a |s_a|^2);
    rx_sig (G, A, N) signatures (for the init);
    aod_deg (H,), tx_conj (C, H) conj(B_c) / |B|, tx_resp (H, C) B / |B|;
    delay (T,) [samples], pulse (D, T) p / |p|.
    """

    aoa_deg: np.ndarray
    rx_start: tuple
    rx_conj: tuple
    rx_sig: np.ndarray
    aod_deg: np.ndarray
    tx_conj: np.ndarray
    tx_resp: np.ndarray
    delay: np.ndarray
    pulse: np.ndarray


def detect_tables(rx: Device, tx: Device, half_window: int) -> DetectTables:
    aoa = -180.0 + AOA_STEP_DEG * np.arange(int(round(360.0 / AOA_STEP_DEG)))
    s = rx.signatures(aoa, 0.0)  # (G, A, N)
    g = np.sum(np.abs(s) ** 2, axis=2)  # (G, A)
    total = g.sum(axis=1)
    idx = tuple(_arc(g[:, a] >= MIN_ARRAY_SHARE * total) for a in range(s.shape[1]))
    conj = tuple(
        np.ascontiguousarray(s[i, a].conj() / np.sqrt(total[i, None])).astype(np.complex64)
        for a, i in enumerate(idx)
    )
    aod = -180.0 + AOD_STEP_DEG * np.arange(int(round(360.0 / AOD_STEP_DEG)))
    b = tx.codeword_response(aod, 0.0)  # (H, C)
    b = b / np.linalg.norm(b, axis=1, keepdims=True)
    d = np.arange(2 * half_window + 1) - half_window
    p = np.sinc(d[:, None] - DELAY_GRID[None])
    return DetectTables(
        aoa,
        tuple(int(i[0]) for i in idx),
        conj,
        s,
        aod,
        np.ascontiguousarray(b.conj().T).astype(np.complex64),
        b,
        DELAY_GRID.copy(),
        (p / np.linalg.norm(p, axis=0)).astype(np.complex64),
    )


def _arc(mask: np.ndarray) -> np.ndarray:
    """Indices of the one circular run of True in mask (G,), in order from its start."""
    g = mask.size
    start = int(np.flatnonzero(mask & ~np.roll(mask, 1))[0]) if not mask.all() else 0
    idx = ((start + np.arange(g)) % g)[: int(mask.sum())]
    if not mask[idx].all():
        raise ValueError("an RX array must see one contiguous arc of azimuths")
    return idx


def _add_arc(q: np.ndarray, z: np.ndarray, start: int) -> None:
    """q[:, (start + i) % G] += z[:, i] for q (n, G, ...), z (n, G_a, ...), without a gather."""
    g, ga = q.shape[1], z.shape[1]
    head = min(ga, g - start)
    q[:, start : start + head] += z[:, :head]
    q[:, : ga - head] += z[:, head:]


def scan_score(x: np.ndarray, t: DetectTables) -> np.ndarray:
    """Matched-filter score sqrt(T) (n, G, T, H) float32 of tensors x (n, M, D, C) [sqrt(W)]."""
    n, m, d, c = x.shape
    n_arrays = len(t.rx_conj)
    ne = m // n_arrays
    y = np.matmul(x.transpose(0, 1, 3, 2), t.pulse)  # (n, M, C, T)
    nt, nh = t.pulse.shape[1], t.tx_conj.shape[1]
    y = np.matmul(y.transpose(0, 1, 3, 2).reshape(n * m * nt, c), t.tx_conj)  # (n M T, H)
    y = y.reshape(n, m, nt * nh)
    q = np.zeros((n, len(t.aoa_deg), nt * nh), np.float32)
    for a in range(n_arrays):
        z = np.matmul(t.rx_conj[a], y[:, a * ne : (a + 1) * ne])  # (n, G_a, T H)
        _add_arc(q, np.abs(z), t.rx_start[a])
    return q.reshape(n, len(t.aoa_deg), nt, nh)


def detect(x: np.ndarray, t: DetectTables, noise_power_w: float):
    """Strongest matched-filter cell of every link of x (n, M, D, C) and its rank-1 start.

    Returns stat (n,) float64 = max T / N [1] and unit-norm factors (n, M), (n, D), (n, C)
    complex128: the signatures at the peak AoA with the per-array phases of the data, the pulse
    at the peak delay and the codeword responses at the peak AoD.
    """
    n, m = x.shape[:2]
    stat = np.empty(n)
    gi, ti, hi = (np.empty(n, np.int64) for _ in range(3))
    for lo in range(0, n, SUB_CHUNK):
        sl = slice(lo, min(lo + SUB_CHUNK, n))
        q = scan_score(x[sl], t)
        flat = q.reshape(q.shape[0], -1)
        k = np.argmax(flat, axis=1)
        stat[sl] = flat[np.arange(len(k)), k].astype(np.float64) ** 2 / noise_power_w
        gi[sl], ti[sl], hi[sl] = np.unravel_index(k, q.shape[1:])
    s = t.rx_sig[gi]  # (n, A, N)
    pulse = t.pulse[:, ti].T.astype(np.complex128)  # (n, D)
    tx = t.tx_resp[hi]  # (n, C)
    dc = (pulse[:, :, None] * tx[:, None, :]).reshape(n, -1, 1).conj()
    w = np.matmul(x.reshape(n, m, -1).astype(np.complex128), dc)  # (n, M, 1)
    z = np.sum(s.conj() * w.reshape(s.shape), axis=2)  # (n, A)
    phase = z / np.maximum(np.abs(z), 1e-300)
    a = (s * phase[:, :, None]).reshape(n, m)
    a /= np.linalg.norm(a, axis=1, keepdims=True)
    return stat, a, pulse, tx
