"""Planar arrays of identical elements and their normalised spatial signatures.

An array lies in its local y-z plane (``shape = (rows, cols)``: rows stacked along local z,
columns along local y, centred on the origin) and looks along local +x. Its boresight is
rotated to world azimuth ``boresight_az_deg`` and elevation ``boresight_el_deg``. Element order
is row-major (row 0 = lowest).

Spatial signature of a world direction u (az, el):

    b_n(u) = sqrt(g(u_local)) exp(j 2 pi p_n . u_local)      (p_n in wavelengths)
    s(u)   = R^{-1/2} b(u),   R = E_u[b(u) b(u)^H] over the unit sphere

so E_u[s s^H] = I: the angle-averaged signature power per element is 1 (the normalisation of the
original study). The phase convention makes ``s`` the response of the array to a plane wave
*arriving from* u (equally the array's radiation toward u).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import ConfigError
from ..validate import check_int, check_number
from .element import ElementPattern, sphere_grid


def direction_vectors(az_deg: np.ndarray, el_deg: np.ndarray) -> np.ndarray:
    """(..., 3) unit vectors for azimuth/elevation [deg] (broadcast)."""
    a, e = np.radians(np.asarray(az_deg, np.float64)), np.radians(np.asarray(el_deg, np.float64))
    a, e = np.broadcast_arrays(a, e)
    return np.stack([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)], axis=-1)


def wrap_deg(angle_deg: np.ndarray) -> np.ndarray:
    """Wrap angles [deg] to (-180, 180]."""
    out = np.mod(np.asarray(angle_deg, dtype=np.float64) + 180.0, 360.0) - 180.0
    return np.where(out == -180.0, 180.0, out)


@dataclass(frozen=True, eq=False)
class ArrayGeometry:
    """One planar array: name, shape (rows, cols), spacing (dz, dy) [wavelengths], boresight.

    positions_wl (N, 3) float64 element positions [wavelengths] in the local frame;
    rotation (3, 3) float64 local -> world; whitening (N, N) complex128 R^{-1/2}.
    """

    name: str
    shape: tuple[int, int]
    spacing_wl: tuple[float, float]
    boresight_az_deg: float
    boresight_el_deg: float
    element: ElementPattern
    positions_wl: np.ndarray = field(init=False, repr=False)
    rotation: np.ndarray = field(init=False, repr=False)
    whitening: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        who = f"array {self.name!r}:"
        rows, cols = (check_int(f"{who} shape (rows, cols)", n, 1) for n in self.shape)
        for spacing in self.spacing_wl:
            check_number(f"{who} spacing", spacing, 0, unit="wavelengths", lo_open=True)
        check_number(f"{who} boresight_el_deg", self.boresight_el_deg, -90, 90, "deg")
        r = (np.arange(rows) - (rows - 1) / 2) * self.spacing_wl[0]
        c = (np.arange(cols) - (cols - 1) / 2) * self.spacing_wl[1]
        rr, cc = np.meshgrid(r, c, indexing="ij")
        pos = np.stack([np.zeros(rows * cols), cc.ravel(), rr.ravel()], axis=-1)
        a, e = np.radians(self.boresight_az_deg), np.radians(self.boresight_el_deg)
        rz = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
        ry = np.array([[np.cos(e), 0, -np.sin(e)], [0, 1, 0], [np.sin(e), 0, np.cos(e)]])
        object.__setattr__(self, "positions_wl", pos)
        object.__setattr__(self, "rotation", rz @ ry)
        object.__setattr__(self, "whitening", np.eye(rows * cols, dtype=np.complex128))
        object.__setattr__(self, "whitening", _inverse_sqrt(self._covariance()))

    @property
    def n_elements(self) -> int:
        return self.shape[0] * self.shape[1]

    def local_angles(self, az_deg: np.ndarray, el_deg: np.ndarray) -> tuple[np.ndarray, ...]:
        """World (az, el) [deg] -> (local unit vectors (..., 3), local az [deg], local el [deg])."""
        u = direction_vectors(az_deg, el_deg) @ self.rotation  # row-vector form of R^T u
        az_l = np.degrees(np.arctan2(u[..., 1], u[..., 0]))
        el_l = np.degrees(np.arcsin(np.clip(u[..., 2], -1, 1)))
        return u, az_l, el_l

    def raw_signature(self, az_deg: np.ndarray, el_deg: np.ndarray) -> np.ndarray:
        """(..., N) complex128 element-weighted steering vectors b(u), not whitened."""
        u, az_l, el_l = self.local_angles(az_deg, el_deg)
        phase = 2 * np.pi * (u @ self.positions_wl.T)
        return np.sqrt(self.element.gain(az_l, el_l))[..., None] * np.exp(1j * phase)

    def signature(self, az_deg: np.ndarray, el_deg: np.ndarray) -> np.ndarray:
        """(..., N) complex128 normalised spatial signatures s(u) = R^{-1/2} b(u)."""
        return self.raw_signature(az_deg, el_deg) @ self.whitening.T

    def _covariance(self) -> np.ndarray:
        az, el, w = sphere_grid(181, 360)  # 1 deg midpoint rule: smooth integrand, ~1e-6 error
        b = self.raw_signature(az, el)
        return (b.T * w) @ b.conj()


def _inverse_sqrt(r: np.ndarray) -> np.ndarray:
    vals, vecs = np.linalg.eigh(r)
    if vals.min() <= 1e-9 * vals.max():
        raise ConfigError("array covariance is singular: element spacing or pattern degenerate")
    return (vecs / np.sqrt(vals)) @ vecs.conj().T
