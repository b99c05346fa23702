"""Configuration of the channel-synthesis stage."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from ..antenna.registry import DEFAULT_RX_DEVICE, DEFAULT_TX_DEVICE
from ..constants import BOLTZMANN_DBM_HZ
from ..validate import check_int, check_number

#: Sane ranges (lo, hi, unit) of the numeric settings, checked before anything is computed.
_RANGES = {
    "carrier_hz": (1e8, 1e12, "Hz"),
    "sample_rate_hz": (1e3, 1e11, "Hz"),
    "tx_power_dbm": (-60.0, 60.0, "dBm"),
    "noise_psd_dbm_hz": (-220.0, -100.0, "dBm/Hz"),
    "noise_loss_db": (0.0, 60.0, "dB"),
}


@dataclass(frozen=True)
class ChannelConfig:
    """Beam-sweep measurement model (defaults: the original study).

    carrier_hz        carrier frequency [Hz]
    sample_rate_hz    complex baseband sampling rate = noise bandwidth [Hz]
    tx_power_dbm      TX power [dBm], the same for every codeword
    noise_psd_dbm_hz  thermal noise density [dBm/Hz]
    noise_loss_db     extra loss incl. the receiver noise figure [dB]
    max_paths         strongest traced paths used per link
    half_window       delay taps kept on each side of the strongest tap (window 2 h + 1)
    rx_device, tx_device  antenna registry names (``wdtgen antennas list``)
    random_path_phase, random_array_phase, random_timing_offset, add_noise: switches for the
                      random parts (the draws are made either way, so toggling one does not
                      change the others)
    """

    carrier_hz: float = 28e9
    sample_rate_hz: float = 400e6
    tx_power_dbm: float = 23.0
    noise_psd_dbm_hz: float = BOLTZMANN_DBM_HZ
    noise_loss_db: float = 6.0
    max_paths: int = 25
    half_window: int = 5
    rx_device: str = DEFAULT_RX_DEVICE
    tx_device: str = DEFAULT_TX_DEVICE
    random_path_phase: bool = True
    random_array_phase: bool = True
    random_timing_offset: bool = True
    add_noise: bool = True

    def __post_init__(self) -> None:
        for key, (lo, hi, unit) in _RANGES.items():
            default = getattr(ChannelConfig, key)
            check_number(f"channel.{key}", getattr(self, key), lo, hi, unit, default=default)
        object.__setattr__(
            self, "max_paths", check_int("channel.max_paths", self.max_paths, 1, 1000)
        )
        object.__setattr__(
            self, "half_window", check_int("channel.half_window", self.half_window, 0, 64)
        )

    @property
    def n_delay(self) -> int:
        return 2 * self.half_window + 1

    @property
    def noise_power_w(self) -> float:
        """Noise power per complex sample [W]: kTB plus loss/noise figure."""
        dbm = self.noise_psd_dbm_hz + 10 * math.log10(self.sample_rate_hz) + self.noise_loss_db
        return 10 ** ((dbm - 30) / 10)

    @property
    def tx_power_w(self) -> float:
        return 10 ** ((self.tx_power_dbm - 30) / 10)

    def to_dict(self) -> dict:
        return asdict(self)
