"""The :class:`Paths` contract handed from ``trace`` to ``channel`` and ``store``.

One :class:`Paths` holds the traced paths of one transmitter to ``L`` receivers (one link per
receiver), at most ``K`` paths per link sorted by received power (strongest first), at most ``D``
interactions per path. Padding: ``valid`` is False, floats NaN, ints -1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: ``kinds`` codes, in path order from TX to RX.
REFLECTION, DIFFRACTION, TRANSMISSION = 0, 1, 2

#: ``link_state`` codes.
LOS, NLOS1, NLOS2, OUTAGE = 0, 1, 2, 3
LINK_STATE_NAMES = ("LOS", "first-order NLOS", "higher-order NLOS", "outage")


@dataclass(frozen=True, eq=False)
class Paths:
    """Traced paths of one TX to L receivers.

    tx_position      (3,) float64 [m]
    rx_position      (L, 3) float64 [m]
    gain             (L, K) complex64: field transfer a = |a| e^{j phase} between isotropic
                     vertically polarised antennas, so path gain [dB] = 20 log10 |a|
                     (free space: a = lambda / (4 pi d) e^{-j k d})
    delay_s          (L, K) float64 [s]
    aoa_az_deg, aoa_el_deg, aod_az_deg, aod_el_deg  (L, K) float32 [deg], world frame; azimuth
                     in (-180, 180] counter-clockwise from +x; AoA is the direction the wave
                     arrives *from* seen at the RX, AoD the direction it leaves the TX in
    n_interactions   (L, K) int8
    kinds            (L, K, D) int8, REFLECTION / DIFFRACTION / TRANSMISSION, -1 padding
    points           (L, K, D, 3) float32 [m] the path's vertices, one per hop (interaction) in
                     path order from the TX: wall / floor / ceiling reflection points, the
                     diffraction point on each vertical edge (at its Keller-cone height),
                     transmission points; the TX and RX themselves are ``tx_position`` and
                     ``rx_position``; NaN padding past ``n_interactions`` (hop ``h`` of path ``k``
                     of link ``l`` is ``points[l, k, h]``, kind ``kinds[l, k, h]``).
                     D = ``TraceConfig.max_depth``. The store's ``path_vertices (tx, rx, path,
                     hop, xyz)`` is this array per TX.
    valid            (L, K) bool
    link_state       (L,) int8: LOS / NLOS1 / NLOS2 / OUTAGE
    strongest_n_interactions (L,) int8: interactions of the strongest path, -1 in outage
    """

    tx_position: np.ndarray
    rx_position: np.ndarray
    gain: np.ndarray
    delay_s: np.ndarray
    aoa_az_deg: np.ndarray
    aoa_el_deg: np.ndarray
    aod_az_deg: np.ndarray
    aod_el_deg: np.ndarray
    n_interactions: np.ndarray
    kinds: np.ndarray
    points: np.ndarray
    valid: np.ndarray
    link_state: np.ndarray
    strongest_n_interactions: np.ndarray

    @property
    def n_links(self) -> int:
        return int(self.gain.shape[0])

    @property
    def max_paths(self) -> int:
        return int(self.gain.shape[1])

    @property
    def gain_db(self) -> np.ndarray:
        """(L, K) float64 path gain [dB], -inf for padding."""
        with np.errstate(divide="ignore"):
            return np.where(
                self.valid, 20.0 * np.log10(np.abs(self.gain.astype(np.complex128))), -np.inf
            )


def link_states(
    gain_db: np.ndarray, n_interactions: np.ndarray, valid: np.ndarray, threshold_db: float = -200.0
) -> tuple[np.ndarray, np.ndarray]:
    """Link state and strongest-path interaction count per link.

    gain_db (L, K), n_interactions (L, K), valid (L, K). A path counts when valid and its gain is
    above ``threshold_db``. LOS when a zero-interaction path counts; otherwise first-order NLOS
    when the strongest counting path has one interaction and higher-order NLOS when it has two or
    more (a reflection-diffraction, double diffraction, ...); OUTAGE when no path counts.
    Returns ``link_state (L,) int8`` and ``strongest_n_interactions (L,) int8`` (-1 in outage).
    """
    counts = valid & (gain_db > threshold_db)
    fewest = np.where(counts, n_interactions, np.iinfo(np.int8).max).min(axis=1, initial=127)
    masked = np.where(counts, gain_db, -np.inf)
    best = np.argmax(masked, axis=1)
    strongest = np.take_along_axis(n_interactions, best[:, None], axis=1)[:, 0].astype(np.int8)
    state = np.full(gain_db.shape[0], OUTAGE, dtype=np.int8)
    reached = fewest < 127
    state[reached & (strongest == 1)] = NLOS1
    state[reached & (strongest >= 2)] = NLOS2
    state[reached & (fewest == 0)] = LOS
    strongest[state == OUTAGE] = -1
    return state, strongest
