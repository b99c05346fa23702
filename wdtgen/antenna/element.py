"""Antenna element power patterns, evaluated in the element's local frame.

Local frame: boresight along +x, +y horizontal (left of boresight), +z up. A direction is given
by local azimuth ``az`` (counter-clockwise from +x) and elevation ``el`` [deg]. Patterns return
the *power* gain (linear, isotropic = 1), normalised so that its average over the sphere is 1
when ``normalize`` is set (an energy-conserving element).

Models
------
``isotropic``     gain 1 everywhere.
``3gpp-38.901``   3GPP TR 38.901 V17.0.0 Table 7.3-1: parabolic-in-dB vertical and horizontal cuts,
                  ``A(az, el) = Gmax - min(12 (el/theta3)^2 + 12 (az/phi3)^2, Am)`` (cuts each
                  clipped at SLAv / Am).
``cavity-patch``  rectangular microstrip patch, cavity / two-slot model (Balanis, *Antenna Theory*,
                  4th ed., Sec. 14.2, eq. 14-43): two slots of width W and height h separated by
                  the effective resonant length Le over an infinite ground plane; the back half
                  space gets a constant floor ``front_back_db`` below the peak (finite ground).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from ..constants import SPEED_OF_LIGHT
from ..errors import ConfigError
from ..validate import check_choice, check_number

MODELS = ("isotropic", "3gpp-38.901", "cavity-patch")


def _sinc(x: np.ndarray) -> np.ndarray:
    """sin(x)/x (unnormalised)."""
    return np.sinc(x / np.pi)


@dataclass(frozen=True)
class ElementPattern:
    """A parametric element pattern (see module docstring for the models).

    name, model, frequency_hz [Hz]; 3GPP: hpbw_vertical_deg, hpbw_horizontal_deg,
    front_back_db (Am), side_lobe_db (SLAv), max_gain_dbi; cavity: eps_r, height_m, width_m,
    polarization ("vertical": resonant length along local z; "horizontal": along local y),
    front_back_db. ``normalize``: scale to unit average power gain over the sphere.
    """

    name: str
    model: str
    frequency_hz: float = 28e9
    hpbw_vertical_deg: float = 65.0
    hpbw_horizontal_deg: float = 65.0
    front_back_db: float = 30.0
    side_lobe_db: float = 30.0
    max_gain_dbi: float = 8.0
    eps_r: float = 2.2
    height_m: float = 0.000254
    width_m: float = 0.0
    polarization: str = "vertical"
    normalize: bool = True
    description: str = ""
    source: str = ""

    def __post_init__(self) -> None:
        if self.model not in MODELS:
            raise ConfigError(
                f"element {self.name!r}: unknown pattern model {self.model!r}; expected one of "
                f"{', '.join(MODELS)}"
            )
        who = f"element {self.name!r}:"
        check_number(f"{who} frequency_hz", self.frequency_hz, 0, unit="Hz", lo_open=True)
        for key in ("hpbw_vertical_deg", "hpbw_horizontal_deg"):
            check_number(f"{who} {key}", getattr(self, key), 0, 360, "deg", lo_open=True)
        for key in ("front_back_db", "side_lobe_db"):
            check_number(f"{who} {key}", getattr(self, key), 0, unit="dB", lo_open=True)
        if self.model == "cavity-patch":
            check_number(f"{who} eps_r", self.eps_r, 1)
            check_number(f"{who} height_m", self.height_m, 0, unit="m", lo_open=True)
            check_number(f"{who} width_m (0: Balanis' design width)", self.width_m, 0, unit="m")
            check_choice(f"{who} polarization", self.polarization, ("vertical", "horizontal"))
        object.__setattr__(self, "_scale", 1.0)
        if self.normalize:
            object.__setattr__(self, "_scale", 1.0 / sphere_average(self._raw_gain))

    def to_dict(self) -> dict:
        return asdict(self)

    # -- geometry of the cavity patch (Balanis eqs. 14-6 .. 14-7) ---------------------------------
    def patch_dimensions_m(self) -> tuple[float, float]:
        """(width W, effective length Le) [m] of the cavity patch at ``frequency_hz``."""
        lam = SPEED_OF_LIGHT / self.frequency_hz
        er, h = self.eps_r, self.height_m
        w = self.width_m or lam / 2 * np.sqrt(2 / (er + 1))
        eps_eff = (er + 1) / 2 + (er - 1) / 2 / np.sqrt(1 + 12 * h / w)
        return float(w), float(lam / (2 * np.sqrt(eps_eff)))

    def _raw_gain(self, az_deg: np.ndarray, el_deg: np.ndarray) -> np.ndarray:
        az = np.asarray(az_deg, dtype=np.float64)
        el = np.asarray(el_deg, dtype=np.float64)
        if self.model == "isotropic":
            return np.ones(np.broadcast_shapes(az.shape, el.shape))
        if self.model == "3gpp-38.901":
            az_w = (az + 180.0) % 360.0 - 180.0
            a_v = -np.minimum(12.0 * (el / self.hpbw_vertical_deg) ** 2, self.side_lobe_db)
            a_h = -np.minimum(12.0 * (az_w / self.hpbw_horizontal_deg) ** 2, self.front_back_db)
            a_db = self.max_gain_dbi - np.minimum(-(a_v + a_h), self.front_back_db)
            return 10.0 ** (a_db / 10.0)
        # cavity patch
        lam = SPEED_OF_LIGHT / self.frequency_hz
        k = 2 * np.pi / lam
        w, le = self.patch_dimensions_m()
        a, e = np.radians(az), np.radians(el)
        ux, uy, uz = np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)
        u_w, u_l = (uy, uz) if self.polarization == "vertical" else (uz, uy)
        field = (
            np.sqrt(np.clip(1 - u_w**2, 0, None))
            * _sinc(k * self.height_m / 2 * ux)
            * _sinc(k * w / 2 * u_w)
            * np.cos(k * le / 2 * u_l)
        )
        power = np.where(ux >= 0, field**2, 0.0)
        return np.maximum(power, 10 ** (-self.front_back_db / 10))

    def gain(self, az_deg: np.ndarray, el_deg: np.ndarray) -> np.ndarray:
        """Power gain [linear] at local (az, el) [deg]; broadcasts, returns float64."""
        return self._scale * self._raw_gain(az_deg, el_deg)

    @property
    def peak_gain_dbi(self) -> float:
        """Peak power gain [dBi] after normalisation (at boresight)."""
        return float(10 * np.log10(self.gain(0.0, 0.0)))


def sphere_grid(n_el: int = 181, n_az: int = 360) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Midpoint quadrature on the sphere: (az_deg, el_deg, weight), flat arrays, sum(weight)=1."""
    el = -90 + (np.arange(n_el) + 0.5) * 180.0 / n_el
    az = -180 + (np.arange(n_az) + 0.5) * 360.0 / n_az
    el_g, az_g = np.meshgrid(el, az, indexing="ij")
    w = np.cos(np.radians(el_g))
    return az_g.ravel(), el_g.ravel(), (w / w.sum()).ravel()


def sphere_average(fn, n_el: int = 361, n_az: int = 720) -> float:
    """Average of ``fn(az_deg, el_deg)`` over the unit sphere (uniform solid angle)."""
    az, el, w = sphere_grid(n_el, n_az)
    return float(np.sum(w * fn(az, el)))
