"""Electromagnetic interaction coefficients of the ray tracer (pure, vectorised numpy).

Every function broadcasts its arguments as numpy arrays and returns arrays of the broadcast shape.
Time convention ``e^{+j omega t}``: a plane wave travels as ``e^{-j k r}`` and a lossy medium has
``eta = eta' - j sigma / (eps0 omega)`` (:meth:`wdtgen.scene.model.Material.complex_permittivity`).

Polarisation basis (the one of ITU-R P.2040-3 and Sionna RT):
    TE  ("perpendicular", "s"): E perpendicular to the plane of incidence. ``r_te`` is the ratio of
        the E components along the common unit vector ``e_perp = k_i x n / |k_i x n|``.
    TM  ("parallel", "p"): E in the plane of incidence. For each wave the parallel unit vector is
        ``e_par = e_perp x k`` (right-handed with its own direction ``k``), so ``r_tm`` is also the
        ratio of the magnetic fields. With this basis both coefficients equal
        ``(1 - sqrt(eta)) / (1 + sqrt(eta))`` in magnitude at normal incidence but
        ``r_tm = -r_te`` there, ``r_te -> -1`` and ``r_tm -> -1`` at grazing incidence, and a
        perfect conductor gives ``r_te = -1``, ``r_tm = +1``.

References:
    [P2040] Recommendation ITU-R P.2040-3 (08/2023), "Effects of building materials and structures
        on radiowave propagation above about 100 MHz", eqs. (37a,b) (air -> material Fresnel
        coefficients), (43a,b) (single-layer slab with multiple internal reflections), (44) (q).
    [KP74] R. G. Kouyoumjian, P. H. Pathak, "A uniform geometrical theory of diffraction for an edge
        in a perfectly conducting surface", Proc. IEEE 62(11), 1448-1461, 1974.
    [L84] R. J. Luebbers, "Finite conductivity uniform GTD versus knife edge diffraction in
        prediction of propagation path loss", IEEE TAP 32(1), 70-76, 1984.
    [H00] P. D. Holm, "A new heuristic UTD diffraction coefficient for nonperfectly conducting
        wedges", IEEE TAP 48(8), 1211-1219, 2000.
    [S07] D. N. Schettino et al., "Novel heuristic UTD coefficients for the characterization of
        radio channels", IEEE Trans. Magn. 43(4), 1301-1304, 2007 (reciprocal lossy heuristics).
    [Bal] C. A. Balanis, "Advanced Engineering Electromagnetics", 2nd ed., ch. 13 (wedge / Keller).
See ``docs/physics.md`` for the formulas and the numbers recorded for the product's materials.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from scipy.special import fresnel

from ..constants import SPEED_OF_LIGHT

#: Above this argument the UTD transition function uses its asymptotic series (8 terms,
#: truncation error < 1e-13 relative); below, scipy's Fresnel integrals (no cancellation there).
_F_ASYMPTOTIC_X = 100.0
_F_ASYMPTOTIC_TERMS = 8

#: Smallest incidence cosine of the transfer-matrix coefficients (grazing limit).
_GRAZING_COS = 1e-12

_SQRT_HALF_PI = np.sqrt(np.pi / 2.0)
_SQRT_2_OVER_PI = np.sqrt(2.0 / np.pi)
_E_MJ_PI4 = np.exp(-0.25j * np.pi)


# --------------------------------------------------------------------------------------------------
# Reflection and transmission
# --------------------------------------------------------------------------------------------------


def _cos_t(eta: np.ndarray, cos_theta_i: np.ndarray) -> np.ndarray:
    """sqrt(eta - sin^2 theta_i) on the branch Im <= 0 (decaying into the medium for e^{jwt})."""
    # (eta - 1) + cos^2 rather than eta - sin^2: exact for eta = 1, no cancellation near grazing.
    a = np.sqrt((eta - 1.0) + cos_theta_i**2 + 0j)
    # The principal root has Re >= 0 and sign(Im) = sign(Im(arg)) <= 0 for passive media; make the
    # branch explicit for the degenerate Im(arg) = +0 case.
    return np.where(a.imag > 0, -a, a)


def fresnel_halfspace(eta, cos_theta_i) -> tuple[np.ndarray, np.ndarray]:
    """(r_te, r_tm) complex reflection coefficients of a half space of complex permittivity ``eta``.

    eta          complex relative permittivity (``Material.complex_permittivity()``), any shape
    cos_theta_i  cosine of the incidence angle from the surface normal, in [0, 1], any shape
    Returns two complex128 arrays of the broadcast shape, in the basis of the module docstring:
    ``r_te = (cos - a) / (cos + a)``, ``r_tm = (eta cos - a) / (eta cos + a)``,
    ``a = sqrt(eta - sin^2)`` ([P2040] eqs. 37a,b). ``eta = 1`` gives 0 (also at grazing).
    """
    eta = np.asarray(eta, dtype=np.complex128)
    c = np.clip(np.asarray(cos_theta_i, dtype=np.float64), 0.0, 1.0)
    eta, c = np.broadcast_arrays(eta, c)
    a = _cos_t(eta, c)
    num_te, den_te = c - a, c + a
    num_tm, den_tm = eta * c - a, eta * c + a
    with np.errstate(invalid="ignore", divide="ignore"):
        r_te = np.where(den_te == 0, 0.0, num_te / den_te)
        r_tm = np.where(den_tm == 0, 0.0, num_tm / den_tm)
    return r_te, r_tm


def slab_coefficients(
    eta, thickness_m, frequency_hz, cos_theta_i
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(r_te, r_tm, t_te, t_tm) of a homogeneous dielectric slab in air ([P2040] eqs. 43, 44).

    eta           complex relative permittivity of the slab
    thickness_m   slab thickness d [m] (``np.inf`` allowed: no wave returns from the back face)
    frequency_hz  carrier frequency [Hz]
    cos_theta_i   cosine of the incidence angle from the slab normal, in [0, 1]
    All broadcast; returns four complex128 arrays of the broadcast shape (basis: module docstring).

    With ``R' = fresnel_halfspace(eta, cos)`` (per polarisation), ``q = k d sqrt(eta - sin^2)``:
        r = R' (1 - e^{-2jq}) / (1 - R'^2 e^{-2jq})
        t = (1 - R'^2) e^{-jq} / (1 - R'^2 e^{-2jq}) * e^{+j k d cos(theta_i)}

    Phase references:
        r  is referenced to the point where the ray meets the illuminated face (the facet the image
           method reflects on), exactly as [P2040] eq. 43a.
        t  is the *insertion* transmission coefficient: the field behind the slab divided by the
           field that would be there without the slab. [P2040] eq. 43b references the transmitted
           field on the exit face at the same transverse position as the entry point (phase
           ``e^{-jq}`` only); the extra factor ``e^{+j k d cos(theta_i)}`` removes the free-space
           phase ``k d cos(theta_i)`` that the straight-through (undeviated) ray of a plane wave
           accrues across the slab. A tracer that propagates the ray in a straight line through
           the wall with the free-space phase ``e^{-j k s}`` over the *whole* TX-RX length (wall
           included) multiplies by this ``t`` and gets the right total phase. ``eta = 1`` gives
           ``t = 1``, ``r = 0``.
    Limits: infinite thickness, or a slab so lossy that ``|e^{-2jq}| -> 0``, gives
    ``r = fresnel_halfspace(eta, cos)`` and ``t -> 0``.
    """
    eta = np.asarray(eta, dtype=np.complex128)
    d = np.asarray(thickness_m, dtype=np.float64)
    f = np.asarray(frequency_hz, dtype=np.float64)
    c = np.clip(np.asarray(cos_theta_i, dtype=np.float64), 0.0, 1.0)
    eta, d, f, c = np.broadcast_arrays(eta, d, f, c)
    k = 2.0 * np.pi * f / SPEED_OF_LIGHT
    a = _cos_t(eta, c)
    r_te_p, r_tm_p = fresnel_halfspace(eta, c)

    finite = np.isfinite(d)
    d_f = np.where(finite, d, 0.0)
    kd = k * d_f
    # e^{-2jq}; underflows harmlessly to 0 for thick lossy slabs (Im a < 0).
    e2 = np.where(finite, np.exp(-2j * kd * a), 0.0)
    # e^{-jq} e^{+j k d cos}: the insertion phase, referenced to the straight free-space ray.
    e1 = np.where(finite, np.exp(-1j * kd * (a - c)), 0.0)

    out = []
    for rp in (r_te_p, r_tm_p):
        rp2 = rp * rp
        den = 1.0 - rp2 * e2
        # den = 0 only at exact grazing incidence (R' = -1) on a lossless slab with e^{-2jq} = 1:
        # the limit there is r = R' = -1, t = 0.
        bad = den == 0
        inv = 1.0 / np.where(bad, 1.0, den)
        out.append(
            (np.where(bad, rp, rp * (1.0 - e2) * inv), np.where(bad, 0.0, (1.0 - rp2) * e1 * inv))
        )
    (r_te, t_te), (r_tm, t_tm) = out
    return r_te, r_tm, t_te, t_tm


def layered_coefficients(
    eta_layers, thickness_layers, frequency_hz, cos_theta_i
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(r_te, r_tm, t_te, t_tm) of a stack of homogeneous layers in air (transfer matrix).

    eta_layers        (n,) complex relative permittivities, face layer first
    thickness_layers  (n,) thicknesses [m] (finite)
    frequency_hz      carrier [Hz]; cos_theta_i  incidence cosines in [0, 1], any shape
    Returns four complex128 arrays of the shape of ``cos_theta_i`` in the basis of the module
    docstring, with the phase references of :func:`slab_coefficients` (``r`` on the illuminated
    face, ``t`` the insertion coefficient referenced to the straight free-space ray through the
    whole stack, factor ``e^{+j k D cos theta_i}`` with D the total thickness).

    Characteristic (Abeles) matrices: per layer ``q = sqrt(eta - sin^2 theta)`` (branch
    Im <= 0), ``delta = k d q``, admittance ``Y = q`` (TE) or ``eta / q`` (TM),
    ``M_l = [[cos delta, j sin delta / Y], [j Y sin delta, cos delta]]``, ``M = M_1 ... M_n``.
    With air on both sides (``Y_0 = cos theta`` TE, ``1 / cos theta`` TM, scaled by cos theta so
    grazing incidence stays finite): ``B = M11 + M12 Y_0``, ``C = M21 + M22 Y_0`` and
    ``r = (Y_0 B - C) / (Y_0 B + C)``, ``t = 2 Y_0 / (Y_0 B + C)``; in this module's TM basis
    (``e_par = e_perp x k``) ``r_tm`` is the negative of the admittance-ratio coefficient.
    One layer gives :func:`slab_coefficients` to rounding (tested), every internal reflection of
    every layer included.
    """
    eta_l = np.atleast_1d(np.asarray(eta_layers, dtype=np.complex128))
    d_l = np.atleast_1d(np.asarray(thickness_layers, dtype=np.float64))
    if eta_l.shape != d_l.shape or eta_l.ndim != 1 or not np.all(np.isfinite(d_l)):
        raise ValueError("eta_layers and thickness_layers must be equal-length 1-D, finite")
    # An air layer has q = cos: at exact grazing incidence its admittance diverges; the limit
    # (r -> -1, t -> 0) is reached continuously from cos = 1e-12.
    c = np.clip(np.asarray(cos_theta_i, dtype=np.float64), _GRAZING_COS, 1.0)
    k = 2.0 * np.pi * float(frequency_hz) / SPEED_OF_LIGHT
    out = {}
    for pol in ("te", "tm"):
        m11 = np.ones(c.shape, np.complex128)
        m12 = np.zeros(c.shape, np.complex128)
        m21 = np.zeros(c.shape, np.complex128)
        m22 = np.ones(c.shape, np.complex128)
        for eta, d in zip(eta_l, d_l, strict=True):
            q = _cos_t(eta, c)
            y = q if pol == "te" else eta / q
            delta = k * d * q
            cs, sn = np.cos(delta), np.sin(delta)
            a12, a21 = 1j * sn / y, 1j * y * sn
            m11, m12, m21, m22 = (
                m11 * cs + m12 * a21,
                m11 * a12 + m12 * cs,
                m21 * cs + m22 * a21,
                m21 * a12 + m22 * cs,
            )
        if pol == "te":  # Y_0 = cos
            b, cc = m11 + m12 * c, m21 + m22 * c
            den = c * b + cc
            r, t = (c * b - cc) / den, 2.0 * c / den
        else:  # Y_0 = 1 / cos, numerator and denominator times cos
            b, cc = c * m11 + m12, c * m21 + m22
            den = b + c * cc
            r, t = (c * cc - b) / den, 2.0 * c / den
        out[pol] = (r, t * np.exp(1j * k * d_l.sum() * c))
    return out["te"][0], out["tm"][0], out["te"][1], out["tm"][1]


# --------------------------------------------------------------------------------------------------
# UTD wedge diffraction
# --------------------------------------------------------------------------------------------------


def _fresnel_tail_g(u: np.ndarray) -> np.ndarray:
    """G(u) = 2j e^{j u^2} int_u^inf e^{-j tau^2} dtau for u >= 0, so that F(x) = sqrt(x) G(sqrt x).

    G is smooth at u = 0 (G(0) = sqrt(pi) e^{j pi/4}), which lets the wedge terms be evaluated
    exactly on the shadow and reflection boundaries.
    """
    u = np.asarray(u, dtype=np.float64)
    x = u * u
    big = x >= _F_ASYMPTOTIC_X
    # Moderate arguments: int_u^inf e^{-j t^2} dt = sqrt(pi/2) [(1/2 - C(v)) - j (1/2 - S(v))],
    # v = u sqrt(2/pi), scipy convention S, C = int_0^v sin, cos(pi t^2 / 2) dt.
    u_small = np.where(big, 0.0, u)
    s, c = fresnel(u_small * _SQRT_2_OVER_PI)
    tail = _SQRT_HALF_PI * ((0.5 - c) - 1j * (0.5 - s))
    g_small = 2j * np.exp(1j * u_small * u_small) * tail
    # Large arguments: F(x) ~ sum_m (2m-1)!! (j / (2x))^m  (asymptotic expansion, [KP74]).
    x_big = np.where(big, x, _F_ASYMPTOTIC_X)
    z = 1j / (2.0 * x_big)
    term = np.ones_like(z)
    f_big = np.ones_like(z)
    for m in range(1, _F_ASYMPTOTIC_TERMS + 1):
        term = term * z * (2 * m - 1)
        f_big = f_big + term
    g_big = f_big / np.sqrt(x_big)
    return np.where(big, g_big, g_small)


def utd_transition_function(x) -> np.ndarray:
    """UTD transition function F(x) = 2j sqrt(x) e^{jx} int_{sqrt x}^inf e^{-j t^2} dt [KP74].

    x  real argument >= 0 (negative values are clipped to 0), any shape. Returns complex128.
    Accurate to ~1e-12 relative for all x >= 0: scipy Fresnel integrals for x < 100, the
    asymptotic series 1 + j/(2x) - 3/(4x^2) - ... above. Limits: F(x) ~ sqrt(pi x) e^{j(pi/4 + x)}
    for x -> 0, F(x) -> 1 for x -> inf (phase > 0 for the e^{jwt} convention).
    """
    x = np.maximum(np.asarray(x, dtype=np.float64), 0.0)
    u = np.sqrt(x)
    return u * _fresnel_tail_g(u)


def _wedge_term(
    beta: np.ndarray, sign: int, n: np.ndarray, two_kl: np.ndarray, shadow=False
) -> np.ndarray:
    """cot((pi + sign beta) / (2n)) F(kL a^sign(beta)) of [KP74], exact at the boundaries.

    With N = N^sign the integer nearest to satisfying 2 pi n N - beta = sign pi ([KP74]),
    eps = pi + sign (beta - 2 pi n N) (eps -> 0 on the shadow/reflection boundary of the term,
    eps > 0 on its lit side), cot(.) = cot(eps / 2n) and a = 2 sin^2(eps / 2), so the term equals
    sgn(eps) cos(eps/2n) [sin(|eps|/2) / sin(|eps|/2n)] sqrt(2kL) G(sqrt(2kL) sin(|eps|/2)),
    a finite expression. On the boundary itself (eps = 0) the lit-side limit is returned
    (sgn(0) = +1): the tracer must then include the geometrical-optics ray. ``shadow`` (bool,
    broadcast) takes the shadow-side branch (sgn = -1) on both sides: continuous across the
    boundary, for terms whose geometrical-optics ray the tracer does not trace.
    """
    two_pi_n = 2.0 * np.pi * n
    if sign > 0:
        big_n = np.round((beta + np.pi) / two_pi_n)
        eps = np.pi + beta - two_pi_n * big_n
    else:
        big_n = np.round((beta - np.pi) / two_pi_n)
        eps = np.pi - beta + two_pi_n * big_n
    abs_eps = np.abs(eps)
    sgn = np.where((eps >= 0.0) & ~np.asarray(shadow, dtype=bool), 1.0, -1.0)
    half = 0.5 * abs_eps
    den = np.sin(abs_eps / (2.0 * n))
    tiny = abs_eps < 1e-12
    ratio = np.where(tiny, n, np.sin(half) / np.where(tiny, 1.0, den))
    root = np.sqrt(two_kl)
    return sgn * np.cos(eps / (2.0 * n)) * ratio * root * _fresnel_tail_g(root * np.sin(half))


def utd_distance_parameter(s_i_m, s_d_m, beta0=np.pi / 2) -> np.ndarray:
    """UTD distance parameter L [m], spherical incidence: s' s sin^2(beta0) / (s' + s) ([KP74])."""
    s_i = np.asarray(s_i_m, dtype=np.float64)
    s_d = np.asarray(s_d_m, dtype=np.float64)
    return s_i * s_d * np.sin(np.asarray(beta0, dtype=np.float64)) ** 2 / (s_i + s_d)


def utd_wedge_coefficients(
    n,
    wavenumber,
    distance_param_m,
    phi_i,
    phi_d,
    beta0=np.pi / 2,
    eta_0face=None,
    eta_nface=None,
    *,
    face_angle: Literal["luebbers", "reciprocal"] = "reciprocal",
    face_reflection=None,
    shadow_reflection_terms=False,
) -> tuple[np.ndarray, np.ndarray]:
    """(d_soft, d_hard) UTD diffraction coefficients [sqrt(m)] of a wedge of exterior angle n pi.

    n                 exterior angle / pi, in [1, 2] (2 = half plane, 1.5 = right-angle corner)
    wavenumber        k = 2 pi / lambda [rad/m]
    distance_param_m  UTD distance parameter L [m] (``utd_distance_parameter`` for spherical waves;
                      the distance s for plane-wave incidence)
    phi_i, phi_d      incidence / diffraction angles [rad], measured from the 0-face, in [0, n pi]
    beta0             angle between the incident ray and the edge [rad] (Keller cone half angle)
    eta_0face, eta_nface  complex relative permittivities of the faces, or None (perfect conductor)
    face_angle        incidence angle at which the face reflection coefficients are evaluated
                      (only when a permittivity is given), see below
    All broadcast; returns two complex128 arrays of the broadcast shape.

    Perfect conductor ([KP74]):
        D_{s,h} = -e^{-j pi/4} / (2 n sqrt(2 pi k) sin beta0)
                  [D1 + D2 -/+ (D3 + D4)],
        D1,2 = cot((pi +/- (phi_d - phi_i)) / 2n) F(k L a^{+/-}(phi_d - phi_i)),
        D3,4 = cot((pi +/- (phi_d + phi_i)) / 2n) F(k L a^{+/-}(phi_d + phi_i)),
        a^{+/-}(b) = 2 cos^2((2 n pi N^{+/-} - b) / 2), N^{+/-} the integer nearest to satisfying
        2 n pi N - b = +/- pi. The terms are evaluated in a form that stays finite on the shadow and
        reflection boundaries (lit-side limit exactly on a boundary, see ``_wedge_term``).
    Polarisation: soft (Dirichlet) is the E component along beta0_hat (parallel to the edge for
    beta0 = pi/2), i.e. TE with respect to the faces; hard (Neumann) is the phi_hat component (E in
    the plane normal to the edge), i.e. TM. For a vertical wall edge and a vertically polarised
    wave travelling horizontally the soft coefficient applies.

    Lossy (impenetrable) faces, heuristic of [L84] (as used by [H00], Sionna RT):
        D = pref [D1 + D2 + R_n D3 + R_0 D4],
    R_0, R_n the Fresnel reflection coefficients (``fresnel_halfspace``: TE for soft, TM for hard,
    r_te -> -1, r_tm -> +1 for a perfect conductor, so the PEC form is recovered) of the 0-face and
    the n-face. ``face_angle="luebbers"``: R_0 at the grazing angle phi_i, R_n at n pi - phi_d
    ([L84]); cos(theta_face) = sin(beta0) |sin(grazing angle)|. This choice is *not* reciprocal
    (swapping phi_i and phi_d changes D away from the reflection boundaries).
    ``face_angle="reciprocal"``: cos(theta_0) = sin(beta0) (|sin phi_i| + |sin phi_d|) / 2 and
    cos(theta_n) = sin(beta0) (|sin(n pi - phi_i)| + |sin(n pi - phi_d)|) / 2, symmetric in
    (phi_i, phi_d) in the spirit of [S07]; it coincides with the Luebbers choice on each face's
    reflection boundary (where R D3 / R D4 dominate), so both heuristics agree where it matters.
    A face given as None is a perfect conductor.

    ``face_reflection(face, cos_theta) -> (r_te, r_tm)`` (face 0 or 1 for the 0- and n-face)
    replaces the half-space coefficients of the permittivities by any reflection coefficient, e.g.
    the slab or layer-stack coefficient the tracer gives the face's reflected ray, so the
    reflection boundary is exactly continuous. ``shadow_reflection_terms`` (bool, broadcast) takes
    D3 and D4 on their shadow branch (``_wedge_term``).
    """
    if face_angle not in ("luebbers", "reciprocal"):
        raise ValueError(f"face_angle must be 'luebbers' or 'reciprocal', got {face_angle!r}")
    n, k, big_l, phi_i, phi_d, beta0 = np.broadcast_arrays(
        *(
            np.asarray(v, dtype=np.float64)
            for v in (n, wavenumber, distance_param_m, phi_i, phi_d, beta0)
        )
    )
    if np.any((n < 1.0) | (n > 2.0)):
        raise ValueError("wedge parameter n must be in [1, 2] (exterior angle n*pi)")
    two_kl = 2.0 * k * big_l
    b_minus = phi_d - phi_i
    b_plus = phi_d + phi_i
    d1 = _wedge_term(b_minus, +1, n, two_kl)
    d2 = _wedge_term(b_minus, -1, n, two_kl)
    d3 = _wedge_term(b_plus, +1, n, two_kl, shadow_reflection_terms)
    d4 = _wedge_term(b_plus, -1, n, two_kl, shadow_reflection_terms)
    pref = -_E_MJ_PI4 / (2.0 * n * np.sqrt(2.0 * np.pi * k) * np.sin(beta0))

    if eta_0face is None and eta_nface is None and face_reflection is None:
        return pref * (d1 + d2 - (d3 + d4)), pref * (d1 + d2 + (d3 + d4))

    sin_b = np.abs(np.sin(beta0))
    if face_angle == "luebbers":
        cos_0 = sin_b * np.abs(np.sin(phi_i))
        cos_n = sin_b * np.abs(np.sin(n * np.pi - phi_d))
    else:
        cos_0 = sin_b * 0.5 * (np.abs(np.sin(phi_i)) + np.abs(np.sin(phi_d)))
        cos_n = (
            sin_b * 0.5 * (np.abs(np.sin(n * np.pi - phi_i)) + np.abs(np.sin(n * np.pi - phi_d)))
        )

    def face_r(face, eta, cos_t):
        if face_reflection is not None:
            return face_reflection(face, cos_t)
        if eta is None:
            return -np.ones_like(cos_t), np.ones_like(cos_t)
        return fresnel_halfspace(eta, cos_t)

    r0_te, r0_tm = face_r(0, eta_0face, cos_0)
    rn_te, rn_tm = face_r(1, eta_nface, cos_n)
    d_soft = pref * (d1 + d2 + rn_te * d3 + r0_te * d4)
    d_hard = pref * (d1 + d2 + rn_tm * d3 + r0_tm * d4)
    return d_soft, d_hard


def utd_spreading(s_i_m, s_d_m) -> np.ndarray:
    """Spherical-wave spreading factor A = sqrt(s' / (s (s' + s))) [1/sqrt(m)] of a diffracted ray.

    s_i_m  distance source -> diffraction point s' [m]; s_d_m  diffraction point -> observer s [m].
    ``s' = inf`` gives the plane-wave factor 1/sqrt(s).
    """
    s_i = np.asarray(s_i_m, dtype=np.float64)
    s_d = np.asarray(s_d_m, dtype=np.float64)
    with np.errstate(invalid="ignore"):
        ratio = np.where(np.isinf(s_i), 1.0, s_i / (s_i + s_d))
    return np.sqrt(ratio / s_d)


def diffracted_field_gain(d_coef, s_i_m, s_d_m, wavenumber) -> np.ndarray:
    """Complex field transfer of one edge-diffracted path between isotropic antennas.

    d_coef      diffraction coefficient [sqrt(m)] (``utd_wedge_coefficients``, the polarisation
                component the caller projects onto)
    s_i_m, s_d_m  TX -> edge point s' and edge point -> RX s [m]
    wavenumber  k [rad/m]
    Returns ``a = lambda / (4 pi s') * D * A(s', s) * e^{-j k (s' + s)}`` (complex128), the
    continuation of the free-space transfer ``a_LOS = lambda / (4 pi d) e^{-j k d}`` of
    :class:`wdtgen.trace.paths.Paths`: the incident field at the edge is lambda/(4 pi s') e^{-jks'}.
    """
    s_i = np.asarray(s_i_m, dtype=np.float64)
    s_d = np.asarray(s_d_m, dtype=np.float64)
    k = np.asarray(wavenumber, dtype=np.float64)
    return (
        (1.0 / (2.0 * k * s_i))
        * np.asarray(d_coef, dtype=np.complex128)
        * utd_spreading(s_i, s_d)
        * np.exp(-1j * k * (s_i + s_d))
    )
