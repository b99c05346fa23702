"""The one home of wdtgen's constants and conventions.

* physics: the speed of light, the vacuum permittivity, the thermal noise density;
* angles: degrees in the data (azimuth in (-180, 180], counter-clockwise from +x), radians inside
  the navigation code (headings in (-pi, pi]); :func:`wrap_deg` / :func:`wrap_rad` are the only
  wrapping functions;
* link states: the store's codes and names (``link_state`` variable);
* navigation target categories: the study's three (a target in outage from the start counts as
  higher-order NLOS, as in the study's labelling).
"""

from __future__ import annotations

import numpy as np

#: Speed of light in vacuum [m/s].
SPEED_OF_LIGHT = 299_792_458.0
#: Vacuum permittivity [F/m].
EPS0 = 8.8541878128e-12
#: Thermal noise power spectral density kT at 290 K [dBm/Hz].
BOLTZMANN_DBM_HZ = -174.0

#: Link-state codes of the store's ``link_state (tx, rx)`` and the tracer.
LOS, NLOS1, NLOS2, OUTAGE = 0, 1, 2, 3
#: Long names of the link states (store attributes, reports).
LINK_STATE_NAMES = {
    LOS: "LOS",
    NLOS1: "first-order NLOS",
    NLOS2: "higher-order NLOS",
    OUTAGE: "outage",
}
#: Short names of the link states (tables, CSV columns).
LINK_STATE_SHORT = {LOS: "LOS", NLOS1: "NLOS1", NLOS2: "NLOS2", OUTAGE: "outage"}
#: Link-state codes that are not set yet in a store being built.
NOT_COMPUTED = -1

#: Navigation target categories (the link state of a target seen from the start, outage merged
#: into higher-order NLOS).
CATEGORIES = (LOS, NLOS1, NLOS2)
CATEGORY_NAMES = {LOS: "LOS", NLOS1: "NLOS1", NLOS2: "NLOS2"}


def category_of(link_state) -> np.ndarray:
    """Evaluation category (0 LOS, 1 NLOS1, 2 NLOS2) of link-state codes: outage -> NLOS2."""
    return np.minimum(np.asarray(link_state, np.int64), NLOS2)


def wrap_deg(angle_deg) -> np.ndarray:
    """Angles [deg] wrapped into (-180, 180] (the data convention)."""
    a = np.asarray(angle_deg, np.float64)
    return 180.0 - np.mod(180.0 - a, 360.0)


def wrap_rad(angle_rad) -> np.ndarray:
    """Angles [rad] wrapped into (-pi, pi] (the same convention in radians)."""
    a = np.asarray(angle_rad, np.float64)
    return np.pi - np.mod(np.pi - a, 2.0 * np.pi)
