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


def vertical_polarisation(d: np.ndarray) -> np.ndarray:
    """(N, 3) unit polarisation vectors of a vertically polarised isotropic antenna for propagation
    directions ``d (N, 3)``: the component of z perpendicular to ``d``, normalised (x for d = +-z)."""
    v = np.zeros_like(d)
    v[:, 2] = 1.0
    v = v - d[:, 2:3] * d
    nrm = np.linalg.norm(v, axis=1, keepdims=True)
    degenerate = nrm[:, 0] < 1e-12
    v = v / np.where(degenerate[:, None], 1.0, nrm)
    v[degenerate] = (1.0, 0.0, 0.0)
    return v


def _unit_perpendicular(d: np.ndarray, n: np.ndarray) -> np.ndarray:
    """e_perp = d x n / |d x n| (the TE unit vector of ``coefficients``); any unit vector
    perpendicular to ``d`` at normal incidence (TE and TM coincide there up to the basis)."""
    e = np.cross(d, n)
    nrm = np.linalg.norm(e, axis=1, keepdims=True)
    bad = nrm[:, 0] < 1e-12
    if bad.any():
        alt = np.cross(d[bad], vertical_polarisation(d[bad]))
        e[bad] = alt
        nrm[bad] = np.linalg.norm(alt, axis=1, keepdims=True)
    return e / nrm


def jones_gain(
    geom: Geometry,
    d0: np.ndarray,
    normals: np.ndarray,
    codes: np.ndarray,
    kinds: np.ndarray,
    length_m: np.ndarray,
) -> np.ndarray:
    """Complex field transfer of specular / transmitted paths with full polarisation tracking.

    d0 (N, 3) unit departure direction; normals (N, q, 3) facet normals of the q interactions in
    path order, codes (N, q) their facets (walls >= 0, -1 floor, -2 ceiling), kinds (N, q)
    0 reflection / 2 transmission / -1 none; length_m (N,) total path length [m].

    Steps: (1) the TX radiates the vertical polarisation of ``d0``; (2) at each interaction the
    direction is mirrored (reflection) or kept (transmission), the incidence cosine is
    ``|d_in . n|``, the field splits on ``e_perp = d_in x n`` and ``e_par = e_perp x d`` (the basis
    of ``coefficients``) and each part is scaled by the slab's TE / TM coefficient (walls: the
    wall's material; floor, ceiling: theirs); (3) the RX projects the arriving field on its
    vertical polarisation; (4) times the free-space factor over the whole length. Reduces to the
    scalar TE-on-walls / TM-on-floor model for horizontal wall bounces and vertical-plane floor
    bounces; otherwise it keeps the polarisation coupling that model neglects.
    """
    from .coefficients import slab_coefficients

    n_rows, q = codes.shape
    d = d0.copy()
    e_field = vertical_polarisation(d).astype(np.complex128)
    for j in range(q):
        kind = kinds[:, j]
        active = kind >= 0
        if not active.any():
            continue
        nrm = normals[:, j]
        cos = np.abs((d * nrm).sum(axis=1))
        code = codes[:, j]
        r_s = np.ones(n_rows, dtype=np.complex128)
        r_p = np.ones(n_rows, dtype=np.complex128)
        wall = active & (code >= 0)
        if wall.any():
            w = code[wall]
            te, tm, t_te, t_tm = slab_coefficients(
                geom.wall_eta[w], geom.wall_thickness[w], geom.frequency_hz, cos[wall]
            )
            refl = kind[wall] == 0
            r_s[wall] = np.where(refl, te, t_te)
            r_p[wall] = np.where(refl, tm, t_tm)
        for fc, eta, thick in (
            (-1, geom.floor_eta, geom.floor_thickness),
            (-2, geom.ceiling_eta, geom.ceiling_thickness),
        ):
            sel = active & (code == fc)
            if sel.any():
                te, tm, _, _ = slab_coefficients(eta, thick, geom.frequency_hz, cos[sel])
                r_s[sel], r_p[sel] = te, tm
        refl = active & (kind == 0)
        d_out = np.where(refl[:, None], d - 2.0 * (d * nrm).sum(axis=1, keepdims=True) * nrm, d)
        e_s = _unit_perpendicular(d, np.where(active[:, None], nrm, 0.0) + ~active[:, None] * d)
        e_pi = np.cross(e_s, d)
        e_po = np.cross(e_s, d_out)
        a_s = (e_field * e_s).sum(axis=1)
        a_p = (e_field * e_pi).sum(axis=1)
        new = (r_s * a_s)[:, None] * e_s + (r_p * a_p)[:, None] * e_po
        e_field = np.where(active[:, None], new, e_field)
        d = d_out
    received = (e_field * vertical_polarisation(d)).sum(axis=1)
    return free_space(geom, length_m) * received
