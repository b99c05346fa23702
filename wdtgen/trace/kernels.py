"""Scalar numba versions of the interaction physics, for the diffraction hot loops.

Each function here mirrors a vectorised numpy reference of :mod:`wdtgen.trace.coefficients`
(tests compare them to rounding); the numba versions exist so that ``diffraction.py`` can
evaluate the field of millions of candidate paths in one compiled loop without temporaries.

* ``material_coefficients``: (r_te, r_tm, t_te, t_tm) of a material of the scene's material
  table: the closed-form single-layer slab (``slab_coefficients``) or the transfer matrix of a
  layer stack (``layered_coefficients``).
* ``fresnel_tail_g``: G(u) = 2j e^{ju^2} int_u^inf e^{-jt^2} dt of the UTD transition function
  F(x) = sqrt(x) G(sqrt x). For u^2 < 100, ``G(u) = sqrt(pi) e^{j pi/4} w(e^{j 3pi/4} u)`` with
  the Faddeeva function ``w(z) = e^{-z^2} erfc(-jz)`` computed by Weideman's rational expansion
  (J. A. C. Weideman, "Computation of the complex error function", SIAM J. Numer. Anal. 31(5),
  1497-1518, 1994; N = 32 terms, coefficients from an FFT at import; relative error < 1e-13 on
  this ray, tested against ``scipy.special.wofz``); above, the asymptotic series of
  ``coefficients._fresnel_tail_g``.
* ``wedge_term``: one cot(.) F(.) term of the Kouyoumjian-Pathak coefficient in the
  boundary-safe form of ``coefficients._wedge_term``, with an optional *shadow branch* (below).
* ``term_bound``: an upper bound of |wedge_term| from trigonometry only (path pruning).

Shadow branch: each reflection-boundary term D3 / D4 jumps across its boundary by the reflected
geometrical-optics ray it compensates. When that ray lies beyond ``max_reflections`` (it is never
traced), the term is taken on its shadow-side branch on both sides (``sgn = -1``), which is
continuous: the total field then has no step where the untraced ray would switch on.
"""

from __future__ import annotations

import numba as nb
import numpy as np


def _weideman(n: int = 32) -> tuple[float, np.ndarray]:
    """Weideman's L and polynomial coefficients (highest degree first) for N = n terms."""
    m = 2 * n
    k = np.arange(-m + 1, m)
    big_l = np.sqrt(n / np.sqrt(2.0))
    t = big_l * np.tan(k * np.pi / m / 2.0)
    f = np.concatenate([[0.0], np.exp(-(t**2)) * (big_l**2 + t**2)])
    a = np.real(np.fft.fft(np.fft.fftshift(f))) / (2 * m)
    return float(big_l), np.ascontiguousarray(a[1 : n + 1][::-1])


_W_L, _W_A = _weideman(32)
_SQRT_PI = np.sqrt(np.pi)
_INV_SQRT_PI = 1.0 / np.sqrt(np.pi)
_E_J_PI4 = np.exp(0.25j * np.pi)
_E_MJ_PI4 = np.exp(-0.25j * np.pi)
_E_J_3PI4 = np.exp(0.75j * np.pi)
#: Above this argument x = u^2 the asymptotic series (as ``coefficients._F_ASYMPTOTIC_X``).
_ASYMPTOTIC_X = 100.0
_ASYMPTOTIC_TERMS = 8
#: sup_x |F(x)| of the UTD transition function (|F| rises monotonically to 1,
#: |F|^2 ~ 1 - 5 / (4 x^2)); ``term_bound`` uses it (checked on a dense grid by the tests).
F_ABS_MAX = 1.0


@nb.njit(cache=True)
def faddeeva(z: complex) -> complex:
    """w(z) = e^{-z^2} erfc(-jz) for Im z >= 0 (Weideman, N = 32)."""
    den = _W_L - 1j * z
    zz = (_W_L + 1j * z) / den
    p = 0j
    for c in _W_A:
        p = p * zz + c
    return 2.0 * p / (den * den) + _INV_SQRT_PI / den


@nb.njit(cache=True)
def fresnel_tail_g(u: float) -> complex:
    """G(u) = 2j e^{ju^2} int_u^inf e^{-jt^2} dt for u >= 0 (``coefficients._fresnel_tail_g``)."""
    x = u * u
    if x >= _ASYMPTOTIC_X:
        z = 1j / (2.0 * x)
        term = 1.0 + 0j
        f = 1.0 + 0j
        for m in range(1, _ASYMPTOTIC_TERMS + 1):
            term = term * z * (2 * m - 1)
            f = f + term
        return f / np.sqrt(x)
    return _SQRT_PI * _E_J_PI4 * faddeeva(_E_J_3PI4 * u)


@nb.njit(cache=True)
def _eps(beta: float, sign: int, n: float) -> float:
    two_pi_n = 2.0 * np.pi * n
    if sign > 0:
        big_n = np.round((beta + np.pi) / two_pi_n)
        return np.pi + beta - two_pi_n * big_n
    big_n = np.round((beta - np.pi) / two_pi_n)
    return np.pi - beta + two_pi_n * big_n


@nb.njit(cache=True)
def wedge_term(beta: float, sign: int, n: float, two_kl: float, shadow: bool) -> complex:
    """cot((pi + sign beta) / 2n) F(kL a^sign(beta)), as ``coefficients._wedge_term``;
    ``shadow``: the shadow-side branch on both sides of the boundary (module docstring)."""
    eps = _eps(beta, sign, n)
    abs_eps = abs(eps)
    sgn = 1.0 if eps >= 0.0 else -1.0
    if shadow:
        sgn = -1.0
    half = 0.5 * abs_eps
    if abs_eps < 1e-12:
        ratio = n
    else:
        ratio = np.sin(half) / np.sin(abs_eps / (2.0 * n))
    root = np.sqrt(two_kl)
    return sgn * np.cos(eps / (2.0 * n)) * ratio * root * fresnel_tail_g(root * np.sin(half))


@nb.njit(cache=True)
def term_bound(beta: float, sign: int, n: float, two_kl: float) -> float:
    """Upper bound of |wedge_term(beta, sign, n, two_kl, .)| without Fresnel integrals:
    ``min(sqrt(pi) |cos(eps/2n)| ratio sqrt(2kL), F_ABS_MAX |cot(eps/2n)|)`` (|G| <= sqrt(pi),
    |F| <= F_ABS_MAX), non-decreasing in L."""
    eps = _eps(beta, sign, n)
    abs_eps = abs(eps)
    half = 0.5 * abs_eps
    c = abs(np.cos(eps / (2.0 * n)))
    if abs_eps < 1e-12:
        ratio = n
    else:
        ratio = np.sin(half) / np.sin(abs_eps / (2.0 * n))
    near = _SQRT_PI * c * abs(ratio) * np.sqrt(two_kl)
    s = abs(np.sin(eps / (2.0 * n)))
    if s > 0.0:
        far = F_ABS_MAX * c / s
        if far < near:
            return far
    return near


@nb.njit(cache=True)
def _cos_t(eta: complex, c: float) -> complex:
    a = np.sqrt((eta - 1.0) + c * c + 0j)
    if a.imag > 0.0:
        return -a
    return a


@nb.njit(cache=True)
def slab(eta: complex, d: float, k: float, c: float):
    """(r_te, r_tm, t_te, t_tm) of a homogeneous slab of finite thickness ``d`` [m] in air at
    wavenumber ``k`` and incidence cosine ``c`` (``coefficients.slab_coefficients``)."""
    c = min(max(c, 0.0), 1.0)
    a = _cos_t(eta, c)
    num_te, den_te = c - a, c + a
    num_tm, den_tm = eta * c - a, eta * c + a
    rp_te = 0j if den_te == 0 else num_te / den_te
    rp_tm = 0j if den_tm == 0 else num_tm / den_tm
    kd = k * d
    e2 = np.exp(-2j * kd * a)
    e1 = np.exp(-1j * kd * (a - c))
    out_r = np.empty(2, np.complex128)
    out_t = np.empty(2, np.complex128)
    for i in range(2):
        rp = rp_te if i == 0 else rp_tm
        rp2 = rp * rp
        den = 1.0 - rp2 * e2
        if den == 0:
            out_r[i] = rp
            out_t[i] = 0j
        else:
            inv = 1.0 / den
            out_r[i] = rp * (1.0 - e2) * inv
            out_t[i] = (1.0 - rp2) * e1 * inv
    return out_r[0], out_r[1], out_t[0], out_t[1]


@nb.njit(cache=True)
def layered(eta_l, d_l, n_l: int, k: float, c: float):
    """(r_te, r_tm, t_te, t_tm) of the first ``n_l`` layers (transfer matrix,
    ``coefficients.layered_coefficients``)."""
    c = min(max(c, 1e-12), 1.0)
    res = np.empty(4, np.complex128)
    total = 0.0
    for j in range(n_l):
        total += d_l[j]
    for pol in range(2):
        m11, m12, m21, m22 = 1.0 + 0j, 0j, 0j, 1.0 + 0j
        for j in range(n_l):
            q = _cos_t(eta_l[j], c)
            y = q if pol == 0 else eta_l[j] / q
            delta = k * d_l[j] * q
            cs, sn = np.cos(delta), np.sin(delta)
            a12, a21 = 1j * sn / y, 1j * y * sn
            m11, m12, m21, m22 = (
                m11 * cs + m12 * a21,
                m11 * a12 + m12 * cs,
                m21 * cs + m22 * a21,
                m21 * a12 + m22 * cs,
            )
        if pol == 0:
            b, cc = m11 + m12 * c, m21 + m22 * c
            den = c * b + cc
            r, t = (c * b - cc) / den, 2.0 * c / den
        else:
            b, cc = c * m11 + m12, c * m21 + m22
            den = b + c * cc
            r, t = (c * cc - b) / den, 2.0 * c / den
        res[pol] = r
        res[2 + pol] = t * np.exp(1j * k * total * c)
    return res[0], res[1], res[2], res[3]


@nb.njit(cache=True)
def material_coefficients(mat: int, c: float, mat_eta, mat_d, mat_nl, k: float):
    """(r_te, r_tm, t_te, t_tm) of material ``mat`` of the tables (``Geometry.mat_*``)."""
    if mat_nl[mat] == 1:
        return slab(mat_eta[mat, 0], mat_d[mat, 0], k, c)
    return layered(mat_eta[mat], mat_d[mat], mat_nl[mat], k, c)


@nb.njit(cache=True)
def utd_bound(n: float, k: float, big_l: float, phi_i: float, phi_d: float) -> float:
    """Upper bound of |D| [sqrt(m)] of the (lossy, |R| <= 1) UTD coefficient at sin beta0 = 1:
    ``sum of term_bound over D1..D4 / (2 n sqrt(2 pi k))``, times (1 + 1e-9) against rounding."""
    two_kl = 2.0 * k * big_l
    bm, bp = phi_d - phi_i, phi_d + phi_i
    s = (
        term_bound(bm, 1, n, two_kl)
        + term_bound(bm, -1, n, two_kl)
        + term_bound(bp, 1, n, two_kl)
        + term_bound(bp, -1, n, two_kl)
    )
    return s / (2.0 * n * np.sqrt(2.0 * np.pi * k)) * (1.0 + 1e-9)


@nb.njit(cache=True)
def utd_bounds(n, k: float, big_l, phi_i, phi_d):
    """``utd_bound`` over arrays (N,)."""
    out = np.empty(len(big_l))
    for i in range(len(big_l)):
        out[i] = utd_bound(n[i], k, big_l[i], phi_i[i], phi_d[i])
    return out
