"""Wireless observation -> network input (numpy only).

The global policy sees only the wireless measurement W(p) of the navigation observation: the 5
estimated paths, each (SNR [dB], AoA [deg], AoD [deg]) in the world frame, NaN where a path was
not detected. Each path becomes 6 numbers:

    [snr_scaled, sin(AoA), cos(AoA), sin(AoD), cos(AoD), valid]

with ``snr_scaled = clip((SNR - SNR_REF_DB) / SNR_SCALE_DB, -3, 3)``; an invalid path is all zeros
(``valid = 0``) so that missing paths are masked rather than imputed.
"""

from __future__ import annotations

import numpy as np

#: SNR offset and scale [dB] of the feature scaling (typical indoor 28 GHz values).
SNR_REF_DB = 10.0
SNR_SCALE_DB = 20.0
#: Number of estimated paths and features per path.
N_PATHS = 5
PATH_FEATURES = 6
N_FEATURES = N_PATHS * PATH_FEATURES


def wireless_array(observation) -> np.ndarray:
    """(5, 3) float32 W(p) (NaN invalid) from an observation: a
    :class:`wdtgen.nav.GlobalObservation` (attribute ``wireless``), a mapping with key
    ``"wireless"`` (then ``"wireless_valid"`` marks valid paths, as in ``wdtgen/WIN-v0``) or the
    array itself."""
    if hasattr(observation, "wireless"):
        observation = observation.wireless
    if isinstance(observation, dict):
        w = np.array(observation["wireless"], np.float32)
        if "wireless_valid" in observation:
            w[~np.asarray(observation["wireless_valid"], bool)] = np.nan
        observation = w
    w = np.asarray(observation, np.float32)
    if w.shape[-2:] != (N_PATHS, 3):
        raise ValueError(f"wireless observation must have shape (..., 5, 3), got {w.shape}")
    return w


def encode_wireless(w: np.ndarray) -> np.ndarray:
    """(..., 5, 3) W(p) (SNR [dB], AoA [deg], AoD [deg], NaN invalid) -> (..., 30) float32
    features (see the module docstring)."""
    w = np.asarray(w, np.float64)
    snr, aoa, aod = w[..., 0], np.radians(w[..., 1]), np.radians(w[..., 2])
    valid = np.isfinite(snr) & np.isfinite(aoa) & np.isfinite(aod)
    feats = np.stack(
        [
            np.clip((snr - SNR_REF_DB) / SNR_SCALE_DB, -3.0, 3.0),
            np.sin(aoa),
            np.cos(aoa),
            np.sin(aod),
            np.cos(aod),
            np.ones_like(snr),
        ],
        axis=-1,
    )
    feats = np.where(valid[..., None], feats, 0.0)
    return feats.reshape(*w.shape[:-2], N_FEATURES).astype(np.float32)


def strongest_aoa_deg(w: np.ndarray) -> np.ndarray:
    """(...,) AoA [deg] of the highest-SNR valid path of W(p) ``(..., 5, 3)``; NaN if none."""
    w = np.asarray(w, np.float64)
    snr = np.where(np.isfinite(w[..., 0]) & np.isfinite(w[..., 1]), w[..., 0], -np.inf)
    k = np.argmax(snr, axis=-1)
    aoa = np.take_along_axis(w[..., 1], k[..., None], axis=-1)[..., 0]
    return np.where(np.isfinite(np.max(snr, axis=-1)), aoa, np.nan)
