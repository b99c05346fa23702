"""Channel impulse and frequency responses of stored links (DeepMIMO / Sionna-style outputs).

From the ground-truth paths of a store (``path_gain_db``, ``path_phase_deg``, ``path_delay_s``
and the path angles), for one transmitter and any receivers:

1. path coefficients ``a_k = 10^(G_k / 20) e^{j phi_k}`` between isotropic antennas;
2. with antenna arrays, ``a[i, j, k] = a_k s_i(AoA_k) t_j(AoD_k)``: ``s`` / ``t`` the element
   signatures of the RX / TX array (:class:`wdtgen.antenna.array.ArrayGeometry`, or every element
   of every array of a :class:`wdtgen.antenna.Device`);
3. ``cir``: ``(a, tau)``, the channel impulse response ``h(t) = sum_k a_k delta(t - tau_k)``;
4. ``cfr``: the OFDM frequency response ``H(f_n) = sum_k a_k exp(-j 2 pi f_n tau_k)`` at
   baseband subcarrier frequencies ``f_n = (n - floor(N / 2)) * bandwidth / N``, n = 0..N-1
   (the carrier phase is part of ``a_k``).

Padding paths have ``a = 0`` and ``tau = NaN`` (their CFR contribution is 0). Only the stored
paths (``layout.n_path`` strongest per link) enter.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError


@dataclass(frozen=True, eq=False)
class ChannelResponse:
    """The paths of ``n_rx`` links of one transmitter as a channel impulse response.

    a        (n_rx, n_rx_ant, n_tx_ant, n_path) complex64 path coefficients [1] (0: padding)
    tau_s    (n_rx, n_path) float64 [s] path delays (NaN: padding)
    valid    (n_rx, n_path) bool
    tx       transmitter index; rx (n_rx,) receiver indices
    """

    a: np.ndarray
    tau_s: np.ndarray
    valid: np.ndarray
    tx: int
    rx: np.ndarray

    @property
    def n_rx(self) -> int:
        return int(self.a.shape[0])


def subcarrier_frequencies(n_subcarriers: int, bandwidth_hz: float) -> np.ndarray:
    """(N,) float64 baseband subcarrier frequencies [Hz], ``(n - N // 2) * bandwidth / N``."""
    if isinstance(n_subcarriers, bool) or not isinstance(n_subcarriers, int | np.integer):
        raise ConfigError(f"n_subcarriers must be an integer >= 1, got {n_subcarriers!r}")
    if n_subcarriers < 1 or n_subcarriers > 1 << 16:
        raise ConfigError(f"n_subcarriers must be in 1..65536, got {n_subcarriers}")
    if not (np.isfinite(bandwidth_hz) and bandwidth_hz > 0):
        raise ConfigError(f"bandwidth_hz must be a positive number [Hz], got {bandwidth_hz!r}")
    n = np.arange(int(n_subcarriers))
    return (n - n_subcarriers // 2) * (float(bandwidth_hz) / n_subcarriers)


def _signatures(antenna, az_deg: np.ndarray, el_deg: np.ndarray) -> np.ndarray | None:
    """(..., n_ant) complex signatures of an array / device toward (az, el); None: isotropic."""
    if antenna is None:
        return None
    if isinstance(antenna, str):
        from ..antenna import load_device

        antenna = load_device(antenna)
    if hasattr(antenna, "signatures"):  # a Device: every element of every array
        s = antenna.signatures(az_deg, el_deg)
        return s.reshape(*s.shape[:-2], -1)
    if hasattr(antenna, "signature"):
        return antenna.signature(az_deg, el_deg)
    raise ConfigError(
        f"antenna must be None (isotropic), a device name, a Device or an ArrayGeometry, got "
        f"{type(antenna).__name__}"
    )


def _rx_index(ds, rx) -> np.ndarray:
    n_rx = ds.sizes["rx"]
    if rx is None:
        return np.arange(n_rx)
    idx = np.atleast_1d(np.asarray(rx, dtype=np.int64))
    if idx.ndim != 1 or (idx.size and (idx.min() < 0 or idx.max() >= n_rx)):
        raise ConfigError(f"rx must be receiver indices in 0..{n_rx - 1}, got {rx!r}")
    return idx


def cir(
    ds,
    tx: int,
    rx: int | Sequence[int] | np.ndarray | None = None,
    rx_array=None,
    tx_array=None,
    normalize_delays: bool = False,
) -> ChannelResponse:
    """Channel impulse response ``(a, tau)`` of transmitter ``tx`` to receivers ``rx``.

    ds          a store opened with :func:`wdtgen.open_dataset` (or ``xarray.open_zarr``)
    rx          receiver indices (default: all)
    rx_array, tx_array  None (isotropic, default), a device name (``wdtgen antennas list``), a
                :class:`~wdtgen.antenna.Device` or an :class:`~wdtgen.antenna.array.ArrayGeometry`
    normalize_delays  subtract each link's smallest path delay (tau of the first arrival = 0)
    """
    n_tx = ds.sizes["tx"]
    if isinstance(tx, bool) or not isinstance(tx, int | np.integer) or not 0 <= tx < n_tx:
        raise ConfigError(f"tx must be a transmitter index in 0..{n_tx - 1}, got {tx!r}")
    idx = _rx_index(ds, rx)
    sel = {"tx": int(tx), "rx": idx}
    g = ds["path_gain_db"].isel(sel).values.astype(np.float64)
    ph = ds["path_phase_deg"].isel(sel).values.astype(np.float64)
    tau = ds["path_delay_s"].isel(sel).values.astype(np.float64)
    valid = np.isfinite(g) & np.isfinite(ph) & np.isfinite(tau)
    a = np.where(valid, 10.0 ** (np.nan_to_num(g) / 20.0) * np.exp(1j * np.radians(ph)), 0.0)
    tau = np.where(valid, tau, np.nan)
    if normalize_delays:
        with np.errstate(invalid="ignore"):
            first = np.nanmin(np.where(valid, tau, np.inf), axis=1, keepdims=True)
        tau = np.where(valid, tau - np.where(np.isfinite(first), first, 0.0), np.nan)
    a = a.astype(np.complex64)
    if rx_array is None and tx_array is None:
        return ChannelResponse(a[:, None, None, :], tau, valid, int(tx), idx)

    def angle(name):
        return np.nan_to_num(ds[name].isel(sel).values.astype(np.float64))

    n, k = a.shape
    ones = np.ones((n, k, 1), np.complex64)
    s_rx = _signatures(rx_array, angle("path_aoa_az_deg"), angle("path_aoa_el_deg"))
    s_tx = _signatures(tx_array, angle("path_aod_az_deg"), angle("path_aod_el_deg"))
    s_rx = ones if s_rx is None else s_rx.astype(np.complex64)  # (n, K, I)
    s_tx = ones if s_tx is None else s_tx.astype(np.complex64)  # (n, K, J)
    left = np.ascontiguousarray((a[:, :, None] * s_rx).transpose(0, 2, 1))  # (n, I, K)
    right = np.ascontiguousarray(s_tx.transpose(0, 2, 1))  # (n, J, K)
    out = np.empty((n, left.shape[1], right.shape[1], k), np.complex64)
    for i in range(left.shape[1]):  # one RX antenna at a time: no (n, I, J, K) temporaries
        np.multiply(left[:, i, None, :], right, out=out[:, i])
    return ChannelResponse(out, tau, valid, int(tx), idx)


def cfr(
    ds_or_cir,
    tx: int | None = None,
    rx=None,
    n_subcarriers: int = 64,
    bandwidth_hz: float | None = None,
    frequencies_hz: np.ndarray | None = None,
    rx_array=None,
    tx_array=None,
    normalize_delays: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """OFDM channel frequency response of stored links (module docstring, step 4).

    ``ds_or_cir`` is a store dataset (then ``tx``, ``rx``, arrays as in :func:`cir`) or a
    :class:`ChannelResponse`. Frequencies: ``frequencies_hz`` (baseband [Hz]) or
    ``n_subcarriers`` spread over ``bandwidth_hz`` (default: the store's sample rate, else
    400 MHz). Returns ``H (n_rx, n_rx_ant, n_tx_ant, n_freq) complex64`` and the frequencies.
    """
    if isinstance(ds_or_cir, ChannelResponse):
        resp = ds_or_cir
        ds = None
    else:
        ds = ds_or_cir
        if tx is None:
            raise ConfigError("cfr(ds, tx, ...) needs the transmitter index tx")
        resp = cir(ds, tx, rx, rx_array, tx_array, normalize_delays)
    if frequencies_hz is None:
        if bandwidth_hz is None:
            bandwidth_hz = store_sample_rate_hz(ds)
        f = subcarrier_frequencies(n_subcarriers, bandwidth_hz)
    else:
        f = np.asarray(frequencies_hz, dtype=np.float64).ravel()
        if not np.all(np.isfinite(f)):
            raise ConfigError("frequencies_hz must be finite [Hz]")
    tau = np.where(resp.valid, resp.tau_s, 0.0)  # padding: a = 0
    phase = np.exp(-2j * np.pi * tau[:, :, None] * f[None, None, :])  # (n_rx, K, F)
    h = np.einsum("rijk,rkf->rijf", resp.a.astype(np.complex128), phase, optimize=True)
    return h.astype(np.complex64), f


def store_sample_rate_hz(ds) -> float:
    """The store's ``channel.sample_rate_hz`` [Hz] (400 MHz when ``ds`` records none)."""
    try:
        return float(ds.attrs["config"]["build"]["channel"]["sample_rate_hz"])
    except (TypeError, KeyError, AttributeError):
        return 400e6
