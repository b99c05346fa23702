"""Scalar numba versions of the interaction physics, for the diffraction hot loops.

Each function here mirrors a vectorised numpy reference of :mod:`wdtgen.trace.coefficients`
(tests compare them); the numba versions exist so that ``diffraction.py`` can evaluate the field
of millions of candidate paths in one compiled loop without temporaries.

* ``material_coefficients``: (r_te, r_tm, t_te, t_tm) of a material of the scene's material
  table, exactly: the closed-form single-layer slab (``slab_coefficients``) or the transfer
  matrix of a layer stack (``layered_coefficients``).
* ``coefficient_table`` / ``table_reflection``: the same reflection coefficients tabulated on
  16,384 intervals of the incidence cosine and interpolated by 4-point Lagrange polynomials
  (error < 1e-10, tested; the coefficients are analytic in cos theta): 10x faster, used by the
  diffraction walk.
* ``fresnel_tail_g``: G(u) = 2j e^{ju^2} int_u^inf e^{-jt^2} dt of the UTD transition function
  F(x) = sqrt(x) G(sqrt x): for u^2 < 400 a table of ``coefficients._fresnel_tail_g`` (scipy's
  Fresnel integrals) at spacing 1/512, 4-point Lagrange interpolation (relative error < 1e-11,
  tested); above, the asymptotic series (six terms).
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

from .coefficients import _fresnel_tail_g

#: Above this argument x = u^2 the asymptotic series F(x) = sum_m (2m-1)!! (j / 2x)^m, six terms
#: (truncation < 3e-15 relative at x = 400).
_ASYMPTOTIC_X = 400.0
#: Table of G(u), u = 0 .. 20 + 3 steps, spacing 1 / _G_PER_UNIT.
_G_PER_UNIT = 512
_G_TABLE = _fresnel_tail_g(np.arange(0, 20 * _G_PER_UNIT + 4) / _G_PER_UNIT)
#: Intervals of the tabulated reflection coefficients over cos theta in [0, 1].
TABLE_GRID = 16384
_SQRT_PI = np.sqrt(np.pi)
#: sup_x |F(x)| of the UTD transition function (|F| rises monotonically to 1,
#: |F|^2 ~ 1 - 5 / (4 x^2)); ``term_bound`` uses it (checked on a dense grid by the tests).
F_ABS_MAX = 1.0
#: A little below 2 / pi (``term_bound``'s lower bound of sin).
_TWO_OVER_PI_LO = 0.6366


@nb.njit(cache=True, inline="always")
def _weights(x, g):
    """Start node i (nodes i .. i + 3 around the fractional index x, shifted inside a table of
    g + 1 nodes) and the 4-point Lagrange weights."""
    i = int(x) - 1
    if i < 0:
        i = 0
    elif i > g - 3:
        i = g - 3
    t = x - i
    w0 = -(t - 1.0) * (t - 2.0) * (t - 3.0) / 6.0
    w1 = t * (t - 2.0) * (t - 3.0) / 2.0
    w2 = -t * (t - 1.0) * (t - 3.0) / 2.0
    w3 = t * (t - 1.0) * (t - 2.0) / 6.0
    return i, w0, w1, w2, w3


@nb.njit(cache=True)
def fresnel_tail_g(u: float) -> complex:
    """G(u) = 2j e^{ju^2} int_u^inf e^{-jt^2} dt for u >= 0 (``coefficients._fresnel_tail_g``)."""
    x = u * u
    if x >= _ASYMPTOTIC_X:
        # (j y)^m (2m-1)!!, y = 1 / 2x: real part 1 - 3 y^2 + 105 y^4 - 10395 y^6,
        # imaginary part y - 15 y^3 + 945 y^5.
        y = 0.5 / x
        y2 = y * y
        re = 1.0 + y2 * (-3.0 + y2 * (105.0 - 10395.0 * y2))
        im = y * (1.0 + y2 * (-15.0 + 945.0 * y2))
        return (re + 1j * im) / u
    i, w0, w1, w2, w3 = _weights(u * _G_PER_UNIT, len(_G_TABLE) - 1)
    tab = _G_TABLE
    return w0 * tab[i] + w1 * tab[i + 1] + w2 * tab[i + 2] + w3 * tab[i + 3]


@nb.njit(cache=True, inline="always")
def _eps(beta: float, sign: int, n: float) -> float:
    """eps = pi + sign (beta - 2 pi n N) with N the integer nearest to (beta + sign pi) / 2 pi n
    (``coefficients._wedge_term``; at an exact half integer both choices give eps = +-n pi,
    where every term vanishes)."""
    two_pi_n = 2.0 * np.pi * n
    if sign > 0:
        big_n = np.floor((beta + np.pi) / two_pi_n + 0.5)
        return np.pi + beta - two_pi_n * big_n
    big_n = np.floor((beta - np.pi) / two_pi_n + 0.5)
    return np.pi - beta + two_pi_n * big_n


@nb.njit(cache=True, inline="always")
def wedge_term(beta: float, sign: int, n: float, two_kl: float, shadow: bool) -> complex:
    """cot((pi + sign beta) / 2n) F(kL a^sign(beta)), as ``coefficients._wedge_term``;
    ``shadow``: the shadow-side branch on both sides of the boundary (module docstring). The
    walk uses its two halves, ``wedge_trig`` and ``wedge_term_from``, directly."""
    nonneg, cos_x, ratio, s_half = wedge_trig(beta, sign, n)
    return wedge_term_from(nonneg, cos_x, ratio, s_half, two_kl, shadow)


@nb.njit(cache=True, inline="always")
def wedge_trig(beta: float, sign: int, n: float):
    """The parts of ``wedge_term`` that do not depend on L or the shadow branch, as it computes
    them: (1.0 if eps >= 0 else 0.0, cos(eps / 2n), ratio, sin(|eps| / 2))."""
    eps = _eps(beta, sign, n)
    abs_eps = abs(eps)
    half = 0.5 * abs_eps
    x = eps / (2.0 * n)
    s_half = np.sin(half)
    if abs_eps < 1e-12:
        ratio = n
    else:
        ratio = s_half / abs(np.sin(x))
    return 1.0 if eps >= 0.0 else 0.0, np.cos(x), ratio, s_half


@nb.njit(cache=True, inline="always")
def wedge_term_from(
    nonneg: float, cos_x: float, ratio: float, s_half: float, two_kl: float, shadow: bool
) -> complex:
    """``wedge_term`` from its ``wedge_trig`` parts (the same operations, bitwise the same)."""
    sgn = 1.0 if nonneg > 0.0 and not shadow else -1.0
    root = np.sqrt(two_kl)
    return sgn * cos_x * ratio * root * fresnel_tail_g(root * s_half)


@nb.njit(cache=True, inline="always")
def term_bound(beta: float, sign: int, n: float, two_kl: float) -> float:
    """Upper bound of |wedge_term(beta, sign, n, two_kl, .)| without Fresnel integrals:
    ``min(sqrt(pi) |cos(eps/2n)| ratio sqrt(2kL), F_ABS_MAX |cot(eps/2n)|)`` (|G| <= sqrt(pi),
    |F| <= F_ABS_MAX), non-decreasing in L."""
    eps = _eps(beta, sign, n)
    abs_eps = abs(eps)
    x = eps / (2.0 * n)
    c = abs(np.cos(x))
    s = abs(np.sin(x))
    root = np.sqrt(two_kl)
    if s > 0.0:
        # The far bound wins without sin(|eps| / 2) when it is below a lower bound of the near
        # one: sin y >= (2 / pi) min(y, pi - y) on [0, pi] (Jordan), with a margin of 1e-6 far
        # above the rounding of either; the value returned is then the same ``far``.
        m = min(0.5 * abs_eps, np.pi - 0.5 * abs_eps)
        far = F_ABS_MAX * c / s
        if far < _SQRT_PI * c * (_TWO_OVER_PI_LO * m) / s * root * (1.0 - 1e-6):
            return far
    if abs_eps < 1e-12:
        ratio = n
    else:
        ratio = np.sin(0.5 * abs_eps) / s
    near = _SQRT_PI * c * ratio * root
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


@nb.njit(cache=True, inline="always")
def _slab_pol(rp: complex, e1: complex, e2: complex):
    rp2 = rp * rp
    den = 1.0 - rp2 * e2
    if den == 0:
        return rp, 0j
    inv = 1.0 / den
    return rp * (1.0 - e2) * inv, (1.0 - rp2) * e1 * inv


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
    r_te, t_te = _slab_pol(rp_te, e1, e2)
    r_tm, t_tm = _slab_pol(rp_tm, e1, e2)
    return r_te, r_tm, t_te, t_tm


@nb.njit(cache=True, inline="always")
def _layered_pol(eta_l, d_l, n_l: int, k: float, c: float, total: float, tm: bool):
    m11, m12, m21, m22 = 1.0 + 0j, 0j, 0j, 1.0 + 0j
    for j in range(n_l):
        q = _cos_t(eta_l[j], c)
        y = eta_l[j] / q if tm else q
        delta = k * d_l[j] * q
        cs, sn = np.cos(delta), np.sin(delta)
        a12, a21 = 1j * sn / y, 1j * y * sn
        m11, m12, m21, m22 = (
            m11 * cs + m12 * a21,
            m11 * a12 + m12 * cs,
            m21 * cs + m22 * a21,
            m21 * a12 + m22 * cs,
        )
    if tm:
        b, cc = c * m11 + m12, c * m21 + m22
        den = b + c * cc
        r, t = (c * cc - b) / den, 2.0 * c / den
    else:
        b, cc = m11 + m12 * c, m21 + m22 * c
        den = c * b + cc
        r, t = (c * b - cc) / den, 2.0 * c / den
    return r, t * np.exp(1j * k * total * c)


@nb.njit(cache=True)
def layered(eta_l, d_l, n_l: int, k: float, c: float):
    """(r_te, r_tm, t_te, t_tm) of the first ``n_l`` layers (transfer matrix,
    ``coefficients.layered_coefficients``)."""
    c = min(max(c, 1e-12), 1.0)
    total = 0.0
    for j in range(n_l):
        total += d_l[j]
    r_te, t_te = _layered_pol(eta_l, d_l, n_l, k, c, total, False)
    r_tm, t_tm = _layered_pol(eta_l, d_l, n_l, k, c, total, True)
    return r_te, r_tm, t_te, t_tm


@nb.njit(cache=True, inline="always")
def material_coefficients(mat: int, c: float, mat_eta, mat_d, mat_nl, k: float):
    """(r_te, r_tm, t_te, t_tm) of material ``mat`` of the tables (``Geometry.mat_*``)."""
    if mat_nl[mat] == 1:
        return slab(mat_eta[mat, 0], mat_d[mat, 0], k, c)
    return layered(mat_eta[mat], mat_d[mat], mat_nl[mat], k, c)


def coefficient_table(geom) -> np.ndarray:
    """(M, 2, TABLE_GRID + 1) complex128: r_te, r_tm of every material of ``geom``'s table at
    cos = i / TABLE_GRID (numpy references, ``field.material_coefficients``)."""
    from .field import material_coefficients as coef

    c = np.linspace(0.0, 1.0, TABLE_GRID + 1)
    out = np.empty((len(geom.mat_nl), 2, TABLE_GRID + 1), dtype=np.complex128)
    for m in range(len(geom.mat_nl)):
        r_te, r_tm, _, _ = coef(geom, np.full(c.shape, m), c)
        out[m, 0], out[m, 1] = r_te, r_tm
    return out.reshape(len(geom.mat_nl) * 2, TABLE_GRID + 1)


@nb.njit(cache=True, inline="always")
def table_reflection(table, mat: int, c: float):
    """(r_te, r_tm) of material ``mat`` at incidence cosine c from ``coefficient_table``."""
    g = table.shape[1] - 1
    i, w0, w1, w2, w3 = _weights(min(max(c, 0.0), 1.0) * g, g)
    a, b = 2 * mat, 2 * mat + 1
    r_te = w0 * table[a, i] + w1 * table[a, i + 1] + w2 * table[a, i + 2] + w3 * table[a, i + 3]
    r_tm = w0 * table[b, i] + w1 * table[b, i + 1] + w2 * table[b, i + 2] + w3 * table[b, i + 3]
    return r_te, r_tm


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


@nb.njit(cache=True, inline="always")
def utd_term_bounds(n: float, k: float, big_l: float, phi_i: float, phi_d: float):
    """(T12, T3, T4): bounds of |D1| + |D2|, |D3|, |D4| at sin beta0 = 1, each divided by
    2 n sqrt(2 pi k) (so |D| <= T12 + |R_n| T3 + |R_0| T4), times (1 + 1e-9)."""
    two_kl = 2.0 * k * big_l
    bm, bp = phi_d - phi_i, phi_d + phi_i
    f = (1.0 + 1e-9) / (2.0 * n * np.sqrt(2.0 * np.pi * k))
    t12 = term_bound(bm, 1, n, two_kl) + term_bound(bm, -1, n, two_kl)
    return t12 * f, term_bound(bp, 1, n, two_kl) * f, term_bound(bp, -1, n, two_kl) * f


@nb.njit(cache=True)
def utd_bounds(n, k: float, big_l, phi_i, phi_d):
    """``utd_bound`` over arrays (N,)."""
    out = np.empty(len(big_l))
    for i in range(len(big_l)):
        out[i] = utd_bound(n[i], k, big_l[i], phi_i[i], phi_d[i])
    return out


@nb.njit(cache=True, inline="always")
def _far(beta: float, sign: int, n: float) -> float:
    x = _eps(beta, sign, n) / (2.0 * n)
    sx = abs(np.sin(x))
    return np.inf if sx == 0.0 else F_ABS_MAX * abs(np.cos(x)) / sx


@nb.njit(cache=True, inline="always")
def _term_interval(lo: float, hi: float, sign: int, n: float, near_max: float) -> float:
    """max over beta in [lo, hi] of ``term_bound``: the near-boundary maximum if a pole
    (eps = 0, beta = sign (2 pi n N - pi)) lies inside, else the larger far bound at the two
    ends (|cot| is monotone between a pole and the wrap points, where it vanishes)."""
    for big_n in range(-3, 4):
        pole = sign * (2.0 * np.pi * n * big_n - np.pi)
        if lo <= pole <= hi:
            return near_max
    far = max(_far(lo, sign, n), _far(hi, sign, n))
    return min(near_max, far)


@nb.njit(cache=True)
def utd_bound_interval(
    n: float, k: float, big_l: float, phi_lo: float, phi_hi: float, phi_d: float
) -> float:
    """Upper bound of ``utd_bound(n, k, L', phi_i, phi_d)`` for every phi_i in [phi_lo, phi_hi]
    and every L' <= big_l (|R| <= 1, sin beta0 = 1)."""
    near_max = _SQRT_PI * n * np.sqrt(2.0 * k * big_l)
    s = (
        _term_interval(phi_d - phi_hi, phi_d - phi_lo, 1, n, near_max)
        + _term_interval(phi_d - phi_hi, phi_d - phi_lo, -1, n, near_max)
        + _term_interval(phi_d + phi_lo, phi_d + phi_hi, 1, n, near_max)
        + _term_interval(phi_d + phi_lo, phi_d + phi_hi, -1, n, near_max)
    )
    return s / (2.0 * n * np.sqrt(2.0 * np.pi * k)) * (1.0 + 1e-9)
