"""Beam-sweep measurement synthesis: traced paths -> noisy (RX channel x delay x codeword) tensors.

Algorithm (per link, vectorised over links):

1. Keep the ``max_paths`` strongest valid paths (``Paths`` are sorted strongest first).
2. Complex amplitude ``alpha_p = sqrt(P_tx) g_p e^{j psi_p}`` with a random phase psi_p.
3. RX response ``A[m, p]``: normalised signature of RX array a(m) toward the AoA, times a random
   phase per RX array (arrays are not phase-synchronised); TX response ``B[c, p]``: codeword c's
   amplitude gain toward the AoD (see :class:`wdtgen.antenna.Device`).
4. Strongest tap: the path with the largest beamformed power ``|alpha|^2 max_a|s_a|^2 max_c|B_c|^2``
   sets the centre tap ``n0 = round(fs (tau_p + tau_0))``, tau_0 ~ U[0, 1/fs) a random timing
   offset. Only taps ``n0 - h .. n0 + h`` are computed.
5. ``X[m, d, c] = sum_p alpha_p A[m, p] sinc(n0 + d - h - fs (tau_p + tau_0)) B[c, p] + noise``,
   the noise i.i.d. CN(0, N) per sample, N = kTB + loss (``ChannelConfig.noise_power_w``).

Randomness: one Generator per link from its seed; the draws are, in order, ``max_paths`` path
phases, one phase per RX array, the timing offset, then the noise; so a link's measurement
depends only on its own paths and seed, never on the batch it is computed in.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..antenna.device import Device
from ..antenna.registry import load_device
from ..errors import ConfigError
from ..trace.paths import OUTAGE, Paths
from .config import ChannelConfig
from .seeds import link_generators

CHUNK_LINKS = 512


@dataclass(frozen=True, eq=False)
class Measurement:
    """Beam-sweep measurements of L links.

    tensor          (L, M, D, C) complex64 [sqrt(W)]: M = RX channels (array-major), D = 2 h + 1
                    delay taps (centre = strongest tap), C = TX codewords
    noise_power_w   noise power per complex sample [W]
    center_delay_s  (L,) float64 [s]: path delay (in the ``Paths`` delay frame) that falls on the
                    centre tap, so a true relative delay is ``delay_s - center_delay_s``; NaN
                    for links without paths
    link_ok         (L,) bool: the link has at least one path (False: the tensor is noise only)
    sample_rate_hz  [Hz]
    """

    tensor: np.ndarray
    noise_power_w: float
    center_delay_s: np.ndarray
    link_ok: np.ndarray
    sample_rate_hz: float

    @property
    def n_links(self) -> int:
        return int(self.tensor.shape[0])


def resolve_devices(
    config: ChannelConfig, rx_device: Device | str | None, tx_device: Device | str | None
) -> tuple[Device, Device]:
    """Devices from objects or registry names; objects must match the names in ``config``."""
    out = []
    for dev, name, role in (
        (rx_device, config.rx_device, "rx"),
        (tx_device, config.tx_device, "tx"),
    ):
        dev = load_device(dev or name) if dev is None or isinstance(dev, str) else dev
        if dev.name != name:
            raise ConfigError(
                f"{role} device {dev.name!r} differs from ChannelConfig.{role}_device={name!r}; "
                f"pass ChannelConfig({role}_device={dev.name!r})"
            )
        out.append(dev)
    if out[1].codebook is None:
        raise ConfigError(f"TX device {out[1].name!r} has no codebook to sweep")
    return out[0], out[1]


def beam_gains(
    rx: Device, tx: Device, aoa_az, aoa_el, aod_az, aod_el
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Array responses of paths (any leading shape S).

    Returns rx signatures (S, A_rx, N_rx) complex128, codeword responses (S, C) complex128,
    best-RX-array gain max_a |s_a|^2 (S,) and best-codeword gain max_c |B_c|^2 (S,) [linear].
    """
    s_rx = rx.signatures(aoa_az, aoa_el)
    b_tx = tx.codeword_response(aod_az, aod_el)
    g_rx = np.max(np.sum(np.abs(s_rx) ** 2, axis=-1), axis=-1)
    g_tx = np.max(np.abs(b_tx) ** 2, axis=-1)
    return s_rx, b_tx, g_rx, g_tx


def path_snr_db(
    paths: Paths,
    config: ChannelConfig | None = None,
    rx_device: Device | str | None = None,
    tx_device: Device | str | None = None,
) -> np.ndarray:
    """(L, K) float64 true beamformed SNR [dB] of every path: the SNR after matched filtering
    over the best RX array with the best TX codeword, ``P_tx |g|^2 G_rx G_tx / N``; -inf for
    padding. This is the quantity :func:`wdtgen.extract.estimate` reports as ``snr_db``."""
    config = config or ChannelConfig()
    rx, tx = resolve_devices(config, rx_device, tx_device)
    az, el = np.nan_to_num(paths.aoa_az_deg), np.nan_to_num(paths.aoa_el_deg)
    _, _, g_rx, g_tx = beam_gains(
        rx, tx, az, el, np.nan_to_num(paths.aod_az_deg), np.nan_to_num(paths.aod_el_deg)
    )
    p = config.tx_power_w * np.abs(np.nan_to_num(paths.gain.astype(np.complex128))) ** 2
    with np.errstate(divide="ignore"):
        snr = 10 * np.log10(p * g_rx * g_tx / config.noise_power_w)
    return np.where(paths.valid, snr, -np.inf)


def synthesize(
    paths: Paths,
    rx_device: Device | str | None,
    tx_device: Device | str | None,
    config: ChannelConfig,
    seeds: np.ndarray | Sequence[int] | np.random.SeedSequence | Sequence[np.random.SeedSequence],
) -> Measurement:
    """Noisy beam-sweep measurements of every link of ``paths``.

    seeds: (L,) integer seeds (see :func:`wdtgen.channel.link_seeds`), a list of L
    ``SeedSequence``, or one ``SeedSequence`` that is spawned L times.
    """
    rx, tx = resolve_devices(config, rx_device, tx_device)
    n_links = paths.n_links
    gens = link_generators(seeds, n_links)
    m, d, c = rx.n_channels, config.n_delay, tx.codebook.n_codewords
    tensor = np.empty((n_links, m, d, c), dtype=np.complex64)
    center = np.full(n_links, np.nan)
    ok = np.zeros(n_links, dtype=bool)
    for lo in range(0, n_links, CHUNK_LINKS):
        sl = slice(lo, min(lo + CHUNK_LINKS, n_links))
        _synth_chunk(paths, sl, rx, tx, config, gens[sl], tensor[sl], center[sl], ok[sl])
    return Measurement(tensor, config.noise_power_w, center, ok, config.sample_rate_hz)


def _draws(gens, config: ChannelConfig, n_rx_arrays: int, n_noise: int):
    k = config.max_paths
    n = len(gens)
    path_phase = np.empty((n, k))
    array_phase = np.empty((n, n_rx_arrays))
    offset = np.empty(n)
    noise = np.empty((n, 2 * n_noise), dtype=np.float32)
    for i, g in enumerate(gens):
        path_phase[i] = g.random(k)
        array_phase[i] = g.random(n_rx_arrays)
        offset[i] = g.random()
        g.standard_normal(out=noise[i], dtype=np.float32)
    return path_phase, array_phase, offset, noise


def _synth_chunk(paths, sl, rx, tx, config, gens, out, center, ok) -> None:
    n, m, d, c = out.shape
    k = min(config.max_paths, paths.max_paths)
    path_phase, array_phase, offset, noise = _draws(gens, config, rx.n_arrays, m * d * c)
    valid = paths.valid[sl, :k] & (paths.link_state[sl, None] != OUTAGE)
    g = np.where(valid, np.nan_to_num(paths.gain[sl, :k].astype(np.complex128)), 0.0)
    if config.random_path_phase:
        g = g * np.exp(2j * np.pi * path_phase[:, :k])
    alpha = np.sqrt(config.tx_power_w) * g  # (n, k)

    def ang(a):
        return np.where(valid, np.nan_to_num(a[sl, :k].astype(np.float64)), 0.0)

    s_rx, b_tx, g_rx, g_tx = beam_gains(
        rx,
        tx,
        ang(paths.aoa_az_deg),
        ang(paths.aoa_el_deg),
        ang(paths.aod_az_deg),
        ang(paths.aod_el_deg),
    )
    if config.random_array_phase:
        s_rx = s_rx * np.exp(2j * np.pi * array_phase)[:, None, :, None]
    s_rx = s_rx.reshape(n, k, m)  # (n, k, M)

    tau0 = offset / config.sample_rate_hz if config.random_timing_offset else np.zeros(n)
    delay = np.where(valid, np.nan_to_num(paths.delay_s[sl, :k]), 0.0)
    beam_power = np.where(valid, np.abs(alpha) ** 2 * g_rx * g_tx, -1.0)
    best = np.argmax(beam_power, axis=1)
    ok[:] = valid.any(axis=1)
    t_samples = (delay + tau0[:, None]) * config.sample_rate_hz  # (n, k)
    n0 = np.round(np.take_along_axis(t_samples, best[:, None], axis=1))  # (n, 1)
    center[:] = np.where(ok, n0[:, 0] / config.sample_rate_hz - tau0, np.nan)
    taps = np.arange(d) - config.half_window
    pulse = np.sinc(taps[None, None, :] + n0[:, :, None] - t_samples[:, :, None])  # (n, k, D)

    # X[l, m, d, c] = sum_p (alpha A)[l, p, m] pulse[l, p, d] B[l, p, c]
    # contiguous operands keep numpy's batched matmul on BLAS (3-4x faster than strided)
    left = np.ascontiguousarray((s_rx * alpha[:, :, None]).astype(np.complex64).transpose(0, 2, 1))
    right = pulse.astype(np.float32)[:, :, :, None] * b_tx.astype(np.complex64)[:, :, None, :]
    flat = out.reshape(n, m, d * c)
    np.matmul(left, right.reshape(n, k, d * c), out=flat)
    if config.add_noise:
        z = noise.view(np.complex64).reshape(n, m, d * c)
        z *= np.float32(np.sqrt(config.noise_power_w / 2))
        flat += z
