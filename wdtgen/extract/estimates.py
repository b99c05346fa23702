"""The :class:`Estimates` contract handed from ``extract`` to ``store`` and ``nav``."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class Estimates:
    """The top-E estimated paths of L links (E = 5 by default), sorted by SNR, strongest first.

    snr_db      (L, E) float32 [dB], NaN where invalid
    aoa_az_deg  (L, E) float32 [deg], world frame, (-180, 180], NaN where invalid
    aod_az_deg  (L, E) float32 [deg], world frame, (-180, 180], NaN where invalid
    delay_s     (L, E) float32 [s] relative to the strongest tap of the link, NaN where invalid
    peak_frac   (L, E) float32 [1], max / mean of the magnitude of the path's delay correlation
                (the original peakFrac), in [1, 2 h + 1]
    valid       (L, E) bool: above the noise floor (outage links: all False)
    """

    snr_db: np.ndarray
    aoa_az_deg: np.ndarray
    aod_az_deg: np.ndarray
    delay_s: np.ndarray
    peak_frac: np.ndarray
    valid: np.ndarray

    @property
    def n_links(self) -> int:
        return int(self.snr_db.shape[0])
