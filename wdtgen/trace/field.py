"""Field of a traced path between isotropic, vertically polarised antennas (shared by both engines).

``a = lambda / (4 pi s) e^{-j k s} * (polarisation transfer)`` with ``s`` the total path length,
the interaction coefficients from :mod:`wdtgen.trace.coefficients` (ITU-R P.2040 single-layer
slab of the material's thickness, evaluated at each interaction's true 3D incidence angle).

* ``jones_gain`` (default, ``polarization="jones"``): the field vector is tracked through every
  interaction in the TE/TM basis of ``coefficients`` and projected on the RX polarisation.
* ``te-tm`` (first order): the product of TE coefficients on walls (a vertically polarised wave
  travelling horizontally has E perpendicular to the horizontal plane of incidence of a vertical
  wall) and TM coefficients on the floor and ceiling (E in the vertical plane of incidence; with
  the module's basis a floor bounce between vertical dipoles is exactly ``r_tm``, PEC +1: the
  classical two-ray model). Exact for horizontal wall bounces and for floor/ceiling bounces of
  paths without wall bounces; it neglects the cross-polar coupling of inclined paths that also
  bounce on walls (of order sin(elevation) x sin(horizontal incidence angle)).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .coefficients import layered_coefficients, slab_coefficients
from .geometry import Geometry


def material_coefficients(
    geom: Geometry, mat: np.ndarray, cos_i: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(r_te, r_tm, t_te, t_tm) complex128 of materials ``mat`` (N,) of the scene's material
    table at incidence cosines ``cos_i`` (N,): the single-layer slab formula, or the transfer
    matrix of a layer stack (``coefficients.layered_coefficients``)."""
    mat = np.asarray(mat, dtype=np.int64)
    cos_i = np.broadcast_to(np.asarray(cos_i, dtype=np.float64), mat.shape)
    if mat.size and np.all(geom.mat_nl[mat] == 1):
        return slab_coefficients(geom.mat_eta[mat, 0], geom.mat_d[mat, 0], geom.frequency_hz, cos_i)
    out = [np.zeros(mat.shape, dtype=np.complex128) for _ in range(4)]
    for m in np.unique(mat):
        sel = mat == m
        n_l = geom.mat_nl[m]
        if n_l == 1:
            eta, d = geom.mat_eta[m, 0], geom.mat_d[m, 0]
            res = slab_coefficients(eta, d, geom.frequency_hz, cos_i[sel])
        else:
            res = layered_coefficients(
                geom.mat_eta[m, :n_l], geom.mat_d[m, :n_l], geom.frequency_hz, cos_i[sel]
            )
        for o, r in zip(out, res, strict=True):
            o[sel] = r
    return out[0], out[1], out[2], out[3]


def free_space(geom: Geometry, length_m: np.ndarray) -> np.ndarray:
    """lambda / (4 pi s) e^{-j k s} (complex128) for path lengths ``length_m`` [m]."""
    s = np.asarray(length_m, dtype=np.float64)
    return geom.wavelength_m / (4.0 * np.pi * s) * np.exp(-1j * geom.wavenumber * s)


def wall_reflection(geom: Geometry, walls: np.ndarray, cos_i: np.ndarray) -> np.ndarray:
    """TE slab reflection coefficients (complex128, shape of ``walls``) at incidence cosines."""
    if walls.size == 0:
        return np.ones(walls.shape, dtype=np.complex128)
    return material_coefficients(geom, geom.wall_mat[walls], cos_i)[0]


def wall_transmission(geom: Geometry, walls: np.ndarray, cos_i: np.ndarray) -> np.ndarray:
    """TE slab (insertion) transmission coefficients (complex128) at incidence cosines ``cos_i``."""
    if walls.size == 0:
        return np.ones(walls.shape, dtype=np.complex128)
    return material_coefficients(geom, geom.wall_mat[walls], cos_i)[2]


def floor_reflection(geom: Geometry, cos_i: np.ndarray) -> np.ndarray:
    """TM slab reflection coefficient of the floor (complex128) at incidence cosines ``cos_i``."""
    cos_i = np.asarray(cos_i, dtype=np.float64)
    return material_coefficients(geom, np.full(cos_i.shape, geom.floor_mat), cos_i)[1]


def ceiling_reflection(geom: Geometry, cos_i: np.ndarray) -> np.ndarray:
    """TM slab reflection coefficient of the ceiling (complex128) at incidence cosines ``cos_i``."""
    cos_i = np.asarray(cos_i, dtype=np.float64)
    return material_coefficients(geom, np.full(cos_i.shape, geom.ceiling_mat), cos_i)[1]


def product(coef: np.ndarray) -> np.ndarray:
    """Product over the last axis in a fixed left-to-right order (bitwise reproducible)."""
    out = np.ones(coef.shape[:-1], dtype=np.complex128)
    for j in range(coef.shape[-1]):
        out = out * coef[..., j]
    return out


def vertical_polarisation(d: np.ndarray) -> np.ndarray:
    """(N, 3) polarisation unit vectors of a vertically polarised isotropic antenna for the
    propagation directions ``d (N, 3)``: z minus its component along ``d``, normalised (x if
    ``d`` is vertical)."""
    v = np.zeros_like(d)
    v[:, 2] = 1.0
    v = v - d[:, 2:3] * d
    nrm = np.linalg.norm(v, axis=1, keepdims=True)
    degenerate = nrm[:, 0] < 1e-12
    v = v / np.where(degenerate[:, None], 1.0, nrm)
    v[degenerate] = (1.0, 0.0, 0.0)
    return v


@nb.njit(cache=True, inline="always")
def jones_reflect(e0, e1, e2, dx, dy, dz, nx, ny, nz, ox, oy, oz, r_s, r_p):
    """Jones update of the field (e0, e1, e2) at a facet of normal n, direction d -> o, TE/TM
    coefficients r_s, r_p (the basis of :func:`jones_gain`). Returns the new field."""
    # e_perp = d x n (any unit vector perpendicular to d at normal incidence).
    sx, sy, sz = dy * nz - dz * ny, dz * nx - dx * nz, dx * ny - dy * nx
    sn = np.sqrt(sx * sx + sy * sy + sz * sz)
    if sn < 1e-12:
        h = np.sqrt(max(1.0 - dz * dz, 0.0))
        if h > 1e-12:  # d x (vertical polarisation of d)
            vx, vy, vz = -dz * dx / h, -dz * dy / h, h
        else:
            vx, vy, vz = 1.0, 0.0, 0.0
        sx, sy, sz = dy * vz - dz * vy, dz * vx - dx * vz, dx * vy - dy * vx
        sn = np.sqrt(sx * sx + sy * sy + sz * sz)
    sx, sy, sz = sx / sn, sy / sn, sz / sn
    # e_par = e_perp x d for the incident and for the outgoing wave.
    pix, piy, piz = sy * dz - sz * dy, sz * dx - sx * dz, sx * dy - sy * dx
    pox, poy, poz = sy * oz - sz * oy, sz * ox - sx * oz, sx * oy - sy * ox
    a_s = (e0 * sx + e1 * sy + e2 * sz) * r_s
    a_p = (e0 * pix + e1 * piy + e2 * piz) * r_p
    return a_s * sx + a_p * pox, a_s * sy + a_p * poy, a_s * sz + a_p * poz


@nb.njit(cache=True)
def _jones_kernel(dirs, normals, active, r_s, r_p):
    """Received complex amplitude (N,) of the field tracked along ``dirs (N, q + 1, 3)``."""
    n_rows, q = active.shape
    out = np.empty(n_rows, dtype=np.complex128)
    e = np.empty(3, dtype=np.complex128)
    for i in range(n_rows):
        # (1) TX: vertical polarisation of the departure direction.
        dx, dy, dz = dirs[i, 0, 0], dirs[i, 0, 1], dirs[i, 0, 2]
        h = np.sqrt(max(1.0 - dz * dz, 0.0))
        if h > 1e-12:
            e[0], e[1], e[2] = -dz * dx / h, -dz * dy / h, h
        else:
            e[0], e[1], e[2] = 1.0, 0.0, 0.0
        for j in range(q):
            if not active[i, j]:
                continue
            nx, ny, nz = normals[i, j, 0], normals[i, j, 1], normals[i, j, 2]
            ox, oy, oz = dirs[i, j + 1, 0], dirs[i, j + 1, 1], dirs[i, j + 1, 2]
            # (2) TE / TM basis of the facet (e_perp = d x n), reflected or transmitted field.
            e[0], e[1], e[2] = jones_reflect(
                e[0], e[1], e[2], dx, dy, dz, nx, ny, nz, ox, oy, oz, r_s[i, j], r_p[i, j]
            )
            dx, dy, dz = ox, oy, oz
        # (3) RX: project on the vertical polarisation of the arrival direction.
        h = np.sqrt(max(1.0 - dz * dz, 0.0))
        if h > 1e-12:
            out[i] = e[0] * (-dz * dx / h) + e[1] * (-dz * dy / h) + e[2] * h
        else:
            out[i] = e[0]
    return out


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
    n_rows, q = codes.shape
    active = kinds >= 0
    dirs = np.empty((n_rows, q + 1, 3))
    dirs[:, 0] = d0
    cos = np.zeros((n_rows, q))
    for j in range(q):
        d, nrm = dirs[:, j], normals[:, j]
        dn = d[:, 0] * nrm[:, 0] + d[:, 1] * nrm[:, 1] + d[:, 2] * nrm[:, 2]
        cos[:, j] = np.abs(dn)
        refl = active[:, j] & (kinds[:, j] == 0)
        dirs[:, j + 1] = np.where(refl[:, None], d - 2.0 * dn[:, None] * nrm, d)
    r_s = np.ones((n_rows, q), dtype=np.complex128)
    r_p = np.ones((n_rows, q), dtype=np.complex128)
    wall = active & (codes >= 0)
    if wall.any():
        w = codes[wall]
        te, tm, t_te, t_tm = material_coefficients(geom, geom.wall_mat[w], cos[wall])
        refl = kinds[wall] == 0
        r_s[wall] = np.where(refl, te, t_te)
        r_p[wall] = np.where(refl, tm, t_tm)
    for fc, mat in ((-1, geom.floor_mat), (-2, geom.ceiling_mat)):
        sel = active & (codes == fc)
        if sel.any():
            te, tm, _, _ = material_coefficients(geom, np.full(int(sel.sum()), mat), cos[sel])
            r_s[sel], r_p[sel] = te, tm
    received = _jones_kernel(
        dirs, np.ascontiguousarray(normals, dtype=np.float64), active, r_s, r_p
    )
    return free_space(geom, length_m) * received
