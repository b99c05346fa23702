"""Top-E path estimates from beam-sweep measurements (CP default, SVD reference).

Per link (batched over links):

1. Decompose the (RX channel x delay x codeword) tensor into ``rank`` rank-1 components:
   ``cp``  - batched, ridge-regularised CP/PARAFAC (:mod:`wdtgen.extract.cp`), unit factors
   (a_r, b_r, c_r), energy |<X, a_r o b_r o c_r>|^2;
   ``svd`` - the study's estimator: SVD of the RX-channel unfolding, component r = (sigma_r, u_r,
   v_r); its strongest codeword c* (largest energy in v_r) gives the AoD and v_r[:, c*] the
   delay profile.
2. Scan the factors (:mod:`wdtgen.extract.scan`): AoA from the RX factor, AoD from the codeword
   factor (``svd``: the codeword direction), delay from the delay factor.
3. Model energy: the component energy times the scan scores (its part explained by the array and
   pulse models). Valid when model energy / N >= ``noise_floor_db`` and the SNR of step 4 is at
   least ``min_snr_db``.
   3b. (``cp``) Links with no valid component (their HOSVD start is noise-dominated, typically
   below ~17 dB beamformed SNR): structured matched-filter scan of the raw tensor
   (:mod:`wdtgen.extract.detect`); where its peak reaches ``detect_db`` above N, the rank-1 fit
   started at the peak (``n_full_iter`` full-tensor ALS sweeps) replaces the first component and
   is the link's only valid one (the detection threshold replaces ``noise_floor_db`` and
   ``min_snr_db`` for it). Outage links are not scanned.
4. SNR = model energy x (best RX array share of the RX signature energy) x (best codeword share)
   / (pulse energy in the window) / N: the beamformed SNR of one path with the best RX array and
   the best codeword, the same definition as :func:`wdtgen.channel.path_snr_db`.
5. Peak fraction, the original study's ``peakFrac``: the delay correlation of the component,
   y(d) = sum_{m, c} conj(a_m) X[m, d, c] conj(c_c) (``svd``: the RX factor and the strongest
   codeword), and peak_frac = max_d |y(d)| / mean_d |y(d)| over the 2 h + 1 measured taps
   (1 for a flat profile, 2 h + 1 for all energy in one tap).
6. Duplicates: in decreasing SNR, a valid component whose AoA, AoD and delay all lie within
   one resolution cell (``merge_aoa_deg``, ``merge_aod_deg``, ``merge_delay_samples``) of a
   stronger valid component is a copy of it (a rank-R fit splitting one path when the link has
   fewer than R resolvable paths) and becomes invalid; one that shares two of the three cells
   and is more than ``leakage_db`` weaker is leakage of it (residual in a sidelobe) and becomes
   invalid too.
7. Sort by SNR, keep E; invalid and outage entries are NaN.
"""

from __future__ import annotations

import numpy as np

from ..antenna.device import Device
from ..channel.synthesize import Measurement
from ..errors import ConfigError
from .config import ExtractConfig
from .cp import als_full, cp_batched, normalise
from .detect import DetectTables, detect, detect_tables
from .estimates import Estimates
from .scan import ScanTables, scan_aoa, scan_aod, scan_delay, scan_tables

_TABLES: dict[tuple, tuple[Device, Device, ScanTables]] = {}
_DETECT: dict[tuple, tuple[Device, Device, DetectTables]] = {}


def _tables(rx: Device, tx: Device, half_window: int, cfg: ExtractConfig) -> ScanTables:
    """Scan tables per (devices, window, grids); the cache holds the devices, so ids stay valid."""
    key = (id(rx), id(tx), half_window, cfg.aoa_grid_deg, cfg.aod_grid_deg, cfg.delay_grid_samples)
    hit = _TABLES.get(key)
    if hit is None or hit[0] is not rx or hit[1] is not tx:
        if len(_TABLES) > 16:
            _TABLES.clear()
        tables = scan_tables(
            rx, tx, half_window, cfg.aoa_grid_deg, cfg.aod_grid_deg, cfg.delay_grid_samples
        )
        hit = _TABLES[key] = (rx, tx, tables)
    return hit[2]


def _detect_tables(rx: Device, tx: Device, half_window: int) -> DetectTables:
    """Detection tables per (devices, window), cached like :func:`_tables`."""
    key = (id(rx), id(tx), half_window)
    hit = _DETECT.get(key)
    if hit is None or hit[0] is not rx or hit[1] is not tx:
        if len(_DETECT) > 16:
            _DETECT.clear()
        hit = _DETECT[key] = (rx, tx, detect_tables(rx, tx, half_window))
    return hit[2]


def estimate(
    measurement: Measurement, rx_device: Device, tx_device: Device, config: ExtractConfig
) -> Estimates:
    """Estimates of the ``config.n_paths`` strongest paths of every link of ``measurement``."""
    x = measurement.tensor
    n_links, m, d, c = x.shape
    if (
        m != rx_device.n_channels
        or tx_device.codebook is None
        or c != tx_device.codebook.n_codewords
    ):
        raise ConfigError(
            f"measurement tensor {x.shape[1:]} does not match devices {rx_device.name!r} "
            f"({rx_device.n_channels} channels) and {tx_device.name!r}"
        )
    if config.rank > min(m, c):
        raise ConfigError(f"ExtractConfig.rank {config.rank} exceeds the tensor size {x.shape[1:]}")
    tables = _tables(rx_device, tx_device, d // 2, config)
    e = config.n_paths
    out = {k: np.full((n_links, e), np.nan, np.float32) for k in ("snr", "aoa", "aod", "dly", "pf")}
    valid = np.zeros((n_links, e), bool)
    for lo in range(0, n_links, config.chunk_links):
        sl = slice(lo, min(lo + config.chunk_links, n_links))
        res = _estimate_chunk(
            x[sl], measurement, rx_device, tx_device, config, tables, measurement.link_ok[sl]
        )
        ok = measurement.link_ok[sl, None] & res["valid"]
        for k in out:
            out[k][sl] = np.where(ok, res[k], np.nan)
        valid[sl] = ok
    return Estimates(
        snr_db=out["snr"],
        aoa_az_deg=out["aoa"],
        aod_az_deg=out["aod"],
        delay_s=out["dly"],
        peak_frac=out["pf"],
        valid=valid,
    )


def _angle_diff(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.abs(np.mod(a - b + 180.0, 360.0) - 180.0)


def merge_duplicates(
    valid: np.ndarray,
    snr: np.ndarray,
    aoa: np.ndarray,
    aod: np.ndarray,
    delay: np.ndarray,
    cfg: ExtractConfig,
) -> np.ndarray:
    """Step 5: ``valid (L, R)`` with duplicates dropped. Components are visited in decreasing
    ``snr`` (ties: lower index); one whose AoA [deg], AoD [deg] and ``delay`` [samples] all lie
    within the resolution cell of a stronger component that is still valid becomes invalid, and so
    does one sharing two of the three cells and more than ``cfg.leakage_db`` weaker."""
    cells = (cfg.merge_aoa_deg, cfg.merge_aod_deg, cfg.merge_delay_samples)
    if min(cells) <= 0:
        return valid
    n, r = valid.shape
    order = np.argsort(-np.where(valid, snr, -np.inf), axis=1, kind="stable")
    take = lambda a: np.take_along_axis(a, order, axis=1)  # noqa: E731
    v, a, d, t, s = take(valid).copy(), take(aoa), take(aod), take(delay), take(snr)
    leak = 10.0 ** (cfg.leakage_db / 10.0) if cfg.leakage_db > 0 else np.inf
    for i in range(r):
        for j in range(i + 1, r):
            shared = (
                (_angle_diff(a[:, i], a[:, j]) < cells[0]).astype(np.int8)
                + (_angle_diff(d[:, i], d[:, j]) < cells[1])
                + (np.abs(t[:, i] - t[:, j]) < cells[2])
            )
            drop = (shared == 3) | ((shared == 2) & (s[:, i] > leak * s[:, j]))
            v[:, j] &= ~(v[:, i] & drop)
    out = np.empty_like(valid)
    np.put_along_axis(out, order, v, axis=1)
    return out


def _cp_scores(x, fa, fb, fc, tables, n_arrays) -> dict[str, np.ndarray]:
    """Scans and energies of CP components: x (n, M, D, C), unit factors (n, M | D | C, r).

    Returns (n r,) arrays energy [W] = |<X, a_r o b_r o c_r>|^2, aoa / aod [deg], tau [samples],
    scan scores s_rx, s_tx, s_d, shares share_rx, share_tx, window pulse energy pulse2, and the
    delay correlations corr (n, r, D).
    """
    n, m, d, c = x.shape
    r = fa.shape[2]
    # energy = |<X, a_r o b_r o c_r>|^2 (unit factors): the matched-filter energy of the
    # component's direction. Unlike w_r^2 it is not shrunk by the ridge term and stays bounded
    # for degenerate (diverging, mutually cancelling) components CP can fit to noise.
    fah = np.ascontiguousarray(fa.conj().transpose(0, 2, 1), dtype=x.dtype)
    proj = np.matmul(fah, x.reshape(n, m, d * c))
    kr = (fb[:, :, None, :] * fc[:, None, :, :]).reshape(n, d * c, r)
    energy = np.abs(np.einsum("lrk,lkr->lr", proj, kr.conj().astype(x.dtype))) ** 2
    aod, s_tx, share_tx = scan_aod(fc.transpose(0, 2, 1).reshape(n * r, c), tables)
    aoa, s_rx, share_rx = scan_aoa(fa.transpose(0, 2, 1).reshape(n * r, m), tables, n_arrays)
    tau, s_d, pulse2 = scan_delay(fb.transpose(0, 2, 1).reshape(n * r, d), tables)
    corr = np.einsum("lrdc,lcr->lrd", proj.reshape(n, r, d, c), fc.conj().astype(x.dtype))
    return {
        "energy": energy.reshape(n * r),
        "aoa": aoa,
        "aod": aod,
        "tau": tau,
        "s_rx": s_rx,
        "s_tx": s_tx,
        "s_d": s_d,
        "share_rx": share_rx,
        "share_tx": share_tx,
        "pulse2": pulse2,
        "corr": corr,
    }


def _svd_scores(x, rx, tx, tables, r) -> dict[str, np.ndarray]:
    """The study's SVD components of x (n, M, D, C), the same outputs as :func:`_cp_scores`."""
    n, m, d, c = x.shape
    x1 = x.reshape(n, m, d * c)
    g = np.matmul(x1, x1.conj().transpose(0, 2, 1)).astype(np.complex128)
    lam, u = np.linalg.eigh(g)
    lam, u = np.maximum(lam[:, ::-1][:, :r], 0.0), u[:, :, ::-1][:, :, :r]
    v = np.matmul(x1.conj().transpose(0, 2, 1), u.astype(np.complex64)).conj()  # (n, DC, r)
    v = v / np.sqrt(np.maximum(lam, 1e-300))[:, None, :].astype(np.float32)
    v = v.reshape(n, d, c, r).transpose(0, 3, 1, 2).reshape(n * r, d, c)
    e_cw = np.sum(np.abs(v) ** 2, axis=1)  # (n r, C)
    best = np.argmax(e_cw, axis=1)
    f_d = v[np.arange(n * r), :, best]
    e_best = e_cw[np.arange(n * r), best]
    f_d = f_d / np.sqrt(np.maximum(e_best, 1e-300))[:, None]
    uh = np.ascontiguousarray(u.conj().transpose(0, 2, 1)).astype(x.dtype)  # (n, r, M)
    proj = np.matmul(uh, x1).reshape(n * r, d, c)
    aoa, s_rx, share_rx = scan_aoa(u.transpose(0, 2, 1).reshape(n * r, m), tables, rx.n_arrays)
    tau, s_d, pulse2 = scan_delay(f_d, tables)
    return {
        "energy": lam.reshape(n * r) * 1.0,
        "aoa": aoa,
        "aod": tx.codebook.az_deg[best],
        "tau": tau,
        "s_rx": s_rx,
        "s_tx": e_best / np.maximum(e_cw.sum(axis=1), 1e-300),
        "s_d": s_d,
        "share_rx": share_rx,
        "share_tx": np.ones(n * r),
        "pulse2": pulse2,
        "corr": proj[np.arange(n * r), :, best].reshape(n, r, d),
    }


def _model_snr(sc: dict, noise: float) -> tuple[np.ndarray, np.ndarray]:
    """Model energy [W] (n r,) and estimated beamformed SNR [1] (n r,) of scored components."""
    model = sc["energy"] * sc["s_rx"] * sc["s_tx"] * sc["s_d"]
    snr = model * sc["share_rx"] * sc["share_tx"] / np.maximum(sc["pulse2"], 1e-12) / noise
    return model, snr


def _detect_weak(x, sc, valid, link_ok, rx, tx, cfg) -> None:
    """Step 3b, in place: links without a valid CP component get the matched-filter detection.

    Where the strongest scan cell of :func:`wdtgen.extract.detect.detect` exceeds
    ``cfg.detect_db`` the link's first component becomes the rank-1 fit started there
    (``n_full_iter`` ALS sweeps on the full tensor) and the only valid one.
    """
    n, r = valid.shape
    weak = np.flatnonzero(link_ok & ~valid.any(axis=1))
    if cfg.detect_db is None or weak.size == 0:
        return
    noise = sc["noise"]
    stat, a, b, c = detect(x[weak], _detect_tables(rx, tx, x.shape[2] // 2), noise)
    hit = stat >= 10 ** (cfg.detect_db / 10)
    if not hit.any():
        return
    rows, xh = weak[hit], x[weak[hit]]
    a, b, c = a[hit, :, None], b[hit, :, None], c[hit, :, None]
    if cfg.n_full_iter:
        a, b, c = als_full(xh, a, b, c, cfg.n_full_iter, cfg.ridge)
    _, a, b, c = normalise(a, b, c)
    one = _cp_scores(xh, a, b, c, sc["tables"], rx.n_arrays)
    for k, v in one.items():
        if k == "corr":
            sc[k][rows, 0] = v[:, 0]
        else:
            sc[k] = sc[k].copy()  # scan outputs may be read-only views
            sc[k].reshape(n, r)[rows, 0] = v
    valid[rows, 0] = True


def _estimate_chunk(x, meas, rx, tx, cfg, tables, link_ok) -> dict[str, np.ndarray]:
    n, m, d, c = x.shape
    r = cfg.rank
    noise = meas.noise_power_w
    if cfg.method == "cp":
        _, fa, fb, fc = cp_batched(x, r, cfg.max_iter, cfg.tol, cfg.ridge, cfg.n_full_iter)
        sc = _cp_scores(x, fa, fb, fc, tables, rx.n_arrays)
    else:
        sc = _svd_scores(x, rx, tx, tables, r)
    model, snr = _model_snr(sc, noise)
    valid = model >= noise * 10 ** (cfg.noise_floor_db / 10)
    valid &= snr >= 10 ** (cfg.min_snr_db / 10)
    valid = valid.reshape(n, r)
    if cfg.method == "cp":
        sc.update(noise=noise, tables=tables)
        _detect_weak(x, sc, valid, link_ok, rx, tx, cfg)
        model, snr = _model_snr(sc, noise)
    aoa, aod, tau, corr = sc["aoa"], sc["aod"], sc["tau"], sc["corr"]
    snr = snr.reshape(n, r)
    valid = merge_duplicates(
        valid, snr, aoa.reshape(n, r), aod.reshape(n, r), tau.reshape(n, r), cfg
    )
    with np.errstate(divide="ignore"):
        snr_db = np.where(valid, 10 * np.log10(np.maximum(snr, 1e-300)), -np.inf)
    order = np.argsort(-snr_db, axis=1, kind="stable")[:, : cfg.n_paths]

    def pick(a):
        return np.take_along_axis(np.asarray(a).reshape(n, r), order, axis=1)

    mag = np.abs(corr).astype(np.float64)  # (n, r, D)
    pf = mag.max(axis=2) / np.maximum(mag.mean(axis=2), 1e-300)
    return {
        "snr": pick(snr_db),
        "aoa": pick(aoa),
        "aod": pick(aod),
        "dly": pick(tau) / meas.sample_rate_hz,
        "pf": pick(pf),
        "valid": pick(valid),
    }
