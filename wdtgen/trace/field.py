"""Field of a traced path between isotropic, vertically polarised antennas (shared by both engines).

``a = lambda / (4 pi s) e^{-j k s} * prod(coefficients)`` with ``s`` the total path length (for
specular and transmitted paths), the coefficient of each interaction taken from
:mod:`wdtgen.trace.coefficients` (ITU-R P.2040 single-layer slab of the material's thickness):

* wall reflection / transmission: TE (``r_te``, ``t_te``). A vertically polarised wave travelling
  horizontally has E perpendicular to the (horizontal) plane of incidence of a vertical wall.
* floor / ceiling reflection: TM (``r_tm``): E lies in the (vertical) plane of incidence; with the
  module's basis a floor bounce between vertical dipoles is exactly ``r_tm`` (PEC: +1, the image
  dipole), which is the classical two-ray model.
* Approximation (first order in the elevation of the path): the TE/TM split above is exact for
  horizontal legs at walls and for every floor/ceiling bounce of a path without wall bounces; for
  a path that is both inclined and bounces on walls the cross-polar coupling (of order the sine of
  the elevation times the sine of the horizontal incidence angle) is neglected. Each coefficient is
  evaluated at the bounce's true 3D incidence angle.
"""

from __future__ import annotations

import numpy as np

from .coefficients import slab_coefficients
from .geometry import Geometry


def free_space(geom: Geometry, length_m: np.ndarray) -> np.ndarray:
    """lambda / (4 pi s) e^{-j k s} (complex128) for path lengths ``length_m`` [m]."""
    s = np.asarray(length_m, dtype=np.float64)
    return geom.wavelength_m / (4.0 * np.pi * s) * np.exp(-1j * geom.wavenumber * s)


def wall_reflection(geom: Geometry, walls: np.ndarray, cos_i: np.ndarray) -> np.ndarray:
    """TE slab reflection coefficients (complex128, shape of ``walls``) at incidence cosines."""
    if walls.size == 0:
        return np.ones(walls.shape, dtype=np.complex128)
    return slab_coefficients(
        geom.wall_eta[walls], geom.wall_thickness[walls], geom.frequency_hz, cos_i
    )[0]


def wall_transmission(geom: Geometry, walls: np.ndarray, cos_i: np.ndarray) -> np.ndarray:
    """TE slab (insertion) transmission coefficients (complex128) at incidence cosines ``cos_i``."""
    if walls.size == 0:
        return np.ones(walls.shape, dtype=np.complex128)
    return slab_coefficients(
        geom.wall_eta[walls], geom.wall_thickness[walls], geom.frequency_hz, cos_i
    )[2]


def floor_reflection(geom: Geometry, cos_i: np.ndarray) -> np.ndarray:
    """TM slab reflection coefficient of the floor (complex128) at incidence cosines ``cos_i``."""
    return slab_coefficients(geom.floor_eta, geom.floor_thickness, geom.frequency_hz, cos_i)[1]


def ceiling_reflection(geom: Geometry, cos_i: np.ndarray) -> np.ndarray:
    """TM slab reflection coefficient of the ceiling (complex128) at incidence cosines ``cos_i``."""
    return slab_coefficients(geom.ceiling_eta, geom.ceiling_thickness, geom.frequency_hz, cos_i)[1]


def product(coef: np.ndarray) -> np.ndarray:
    """Product over the last axis in a fixed left-to-right order (bitwise reproducible)."""
    out = np.ones(coef.shape[:-1], dtype=np.complex128)
    for j in range(coef.shape[-1]):
        out = out * coef[..., j]
    return out
