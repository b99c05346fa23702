"""Physics tests of wdtgen.trace.coefficients (Fresnel, ITU-R P.2040 slab, UTD wedge)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.special import fresnel, jv, modfresnelm

from wdtgen.constants import SPEED_OF_LIGHT
from wdtgen.scene.materials import material
from wdtgen.trace.coefficients import (
    diffracted_field_gain,
    fresnel_halfspace,
    slab_coefficients,
    utd_distance_parameter,
    utd_spreading,
    utd_transition_function,
    utd_wedge_coefficients,
)

F_HZ = 28e9
K = 2 * np.pi * F_HZ / SPEED_OF_LIGHT
LAMBDA = 2 * np.pi / K
DRYWALL = material("layered-drywall", F_HZ)
ETA_DRYWALL = DRYWALL.complex_permittivity()
COS = np.cos(np.linspace(0.0, np.pi / 2, 91))


def _rng():
    return np.random.default_rng(20261214)


# ------------------------------------------------------------------------------------ Fresnel --


def test_drywall_permittivity_from_material():
    sigma_term = 0.1226 / (8.8541878128e-12 * 2 * np.pi * F_HZ)
    assert ETA_DRYWALL == pytest.approx(complex(2.94, -sigma_term), rel=1e-12)


@pytest.mark.parametrize("eta", [4.0, 2.94, ETA_DRYWALL, 5.24 - 0.4j, 1 - 6e6j])
def test_fresnel_normal_incidence(eta):
    r_te, r_tm = fresnel_halfspace(eta, 1.0)
    expected = (1 - np.sqrt(eta)) / (1 + np.sqrt(eta))
    assert r_te == pytest.approx(expected, abs=1e-14)
    # Basis e_par = e_perp x k for each wave: at normal incidence the TM coefficient flips sign.
    assert r_tm == pytest.approx(-expected, abs=1e-14)


@pytest.mark.parametrize("eta", [2.94, 4.0, 6.31, 80.0])
def test_brewster_angle_lossless(eta):
    cos_b = 1.0 / np.sqrt(1.0 + eta)  # tan(theta_B) = sqrt(eta)
    r_te, r_tm = fresnel_halfspace(eta, cos_b)
    assert abs(r_tm) < 1e-12
    assert abs(r_te) > 0.1
    # |r_tm| has its minimum there.
    _, r_tm_grid = fresnel_halfspace(eta, COS)
    assert np.all(np.abs(r_tm_grid) >= abs(r_tm))


@pytest.mark.parametrize("eta", [2.94, ETA_DRYWALL, 5.24 - 0.4j, 15 - 30j])
def test_grazing_incidence_total_reflection(eta):
    r_te, r_tm = fresnel_halfspace(eta, np.array([0.0, 1e-7]))
    np.testing.assert_allclose(r_te, -1.0, atol=1e-6)
    np.testing.assert_allclose(r_tm, -1.0, atol=1e-5)


def test_reflection_bounded_for_passive_media():
    rng = _rng()
    eta = rng.uniform(1, 80, 4000) - 1j * 10 ** rng.uniform(-4, 7, 4000)
    cos = rng.uniform(0, 1, 4000)
    r_te, r_tm = fresnel_halfspace(eta, cos)
    assert np.all(np.abs(r_te) <= 1 + 1e-12)
    assert np.all(np.abs(r_tm) <= 1 + 1e-12)


def test_perfect_conductor_limit_and_air():
    r_te, r_tm = fresnel_halfspace(1 - 1e14j, np.array([0.2, 0.7, 1.0]))
    np.testing.assert_allclose(r_te, -1.0, atol=1e-6)
    np.testing.assert_allclose(r_tm, 1.0, atol=1e-6)
    r_te, r_tm = fresnel_halfspace(1.0, COS)
    assert np.all(r_te == 0) and np.all(r_tm == 0)


def test_fresnel_broadcasts():
    eta = np.array([2.0, 3.0 - 0.1j, 4.0])[:, None]
    r_te, r_tm = fresnel_halfspace(eta, COS[None, :])
    assert r_te.shape == r_tm.shape == (3, COS.size)
    assert r_te.dtype == np.complex128


# --------------------------------------------------------------------------------------- Slab --


def _slab_reference(eta, d, f, cos):
    """Independent closed form: solve the 4x4 boundary-value problem of the slab directly.

    TE: E_y = e^{-jk0z z} + r e^{jk0z z} | A e^{-jk1z z} + B e^{jk1z z} | t e^{-jk0z (z-d)},
    E_y and dE_y/dz continuous. TM: the same for H_y with (1/eps) dH_y/dz continuous.
    Returns (r_te, r_tm, t_te, t_tm) with t referenced on the exit face (P.2040 eq. 43b).
    """
    eta, d, f, cos = np.broadcast_arrays(
        np.asarray(eta, complex), np.asarray(d, float), np.asarray(f, float), np.asarray(cos, float)
    )
    k = 2 * np.pi * f / SPEED_OF_LIGHT
    k0z = k * cos + 0j
    k1z = k * np.sqrt(eta - (1 - cos**2))
    k1z = np.where(k1z.imag > 0, -k1z, k1z)
    e = np.exp(-1j * k1z * d)
    out = []
    for p0, p1 in ((k0z, k1z), (k0z, k1z / eta)):
        m = np.zeros(eta.shape + (4, 4), complex)
        rhs = np.zeros(eta.shape + (4,), complex)
        # unknowns: r, A, B, t
        m[..., 0, :] = np.stack([np.ones_like(e), -np.ones_like(e), -np.ones_like(e), 0 * e], -1)
        rhs[..., 0] = -1
        m[..., 1, :] = np.stack([p0, p1, -p1, 0 * e], -1)
        rhs[..., 1] = p0
        m[..., 2, :] = np.stack([0 * e, e, 1 / e, -np.ones_like(e)], -1)
        m[..., 3, :] = np.stack([0 * e, p1 * e, -p1 / e, -p0], -1)
        sol = np.linalg.solve(m, rhs[..., None])[..., 0]
        out.append((sol[..., 0], sol[..., 3]))
    (r_te, t_te), (r_tm, t_tm) = out
    return r_te, r_tm, t_te, t_tm


def test_slab_matches_boundary_value_solution():
    cos = np.cos(np.deg2rad(np.array([0.0, 10, 30, 45, 60, 80, 89])))[:, None]
    for eta, d in [(ETA_DRYWALL, 0.1), (ETA_DRYWALL, 0.0125), (5.24 - 0.3j, 0.02), (2.0, 0.013)]:
        got = slab_coefficients(eta, d, F_HZ, cos)
        ref = _slab_reference(eta, d, F_HZ, cos)
        k = 2 * np.pi * F_HZ / SPEED_OF_LIGHT
        insertion = np.exp(1j * k * d * cos)  # exit-face reference -> free-space reference
        for g, r, phase in zip(got, ref, (1, 1, insertion, insertion), strict=True):
            np.testing.assert_allclose(g, r * phase, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("eta", [2.94, 4.0, 6.31])
@pytest.mark.parametrize("d", [0.001, 0.0125, 0.1, 0.3])
def test_lossless_slab_conserves_energy(eta, d):
    r_te, r_tm, t_te, t_tm = slab_coefficients(eta, d, F_HZ, COS)
    np.testing.assert_allclose(np.abs(r_te) ** 2 + np.abs(t_te) ** 2, 1.0, atol=1e-12)
    np.testing.assert_allclose(np.abs(r_tm) ** 2 + np.abs(t_tm) ** 2, 1.0, atol=1e-12)


def test_slab_exact_grazing_incidence():
    # Lossless slab whose grazing-incidence round trip phase is 2 pi: 0/0 in the textbook form.
    eta = 4.0
    d = LAMBDA / (2 * np.sqrt(eta - 1))
    r_te, r_tm, t_te, t_tm = slab_coefficients(eta, [d, 0.7 * d], F_HZ, 0.0)
    np.testing.assert_allclose(r_te, -1.0, atol=1e-12)
    np.testing.assert_allclose(r_tm, -1.0, atol=1e-12)
    np.testing.assert_allclose(t_te, 0.0, atol=1e-12)
    np.testing.assert_allclose(t_tm, 0.0, atol=1e-12)


def test_lossy_slab_absorbs():
    r_te, r_tm, t_te, t_tm = slab_coefficients(ETA_DRYWALL, 0.1, F_HZ, COS[1:])
    assert np.all(np.abs(r_te) ** 2 + np.abs(t_te) ** 2 < 1)
    assert np.all(np.abs(r_tm) ** 2 + np.abs(t_tm) ** 2 < 1)


def test_thick_lossy_slab_is_halfspace():
    r_te_h, r_tm_h = fresnel_halfspace(ETA_DRYWALL, COS)
    for d in (4.0, np.inf):  # exp(-alpha d) ~ 1e-24 at 4 m
        r_te, r_tm, t_te, t_tm = slab_coefficients(ETA_DRYWALL, d, F_HZ, COS)
        np.testing.assert_allclose(r_te, r_te_h, atol=1e-12)
        np.testing.assert_allclose(r_tm, r_tm_h, atol=1e-12)
        assert np.all(np.abs(t_te) < 1e-12) and np.all(np.abs(t_tm) < 1e-12)
    # Convergence with thickness: the back-face echo decays as exp(-2 alpha d).
    err = [
        np.max(np.abs(slab_coefficients(ETA_DRYWALL, d, F_HZ, COS)[0] - r_te_h))
        for d in (0.05, 0.1, 0.2, 0.4)
    ]
    assert all(b < a for a, b in zip(err, err[1:], strict=False))


def test_slab_of_air_is_transparent():
    r_te, r_tm, t_te, t_tm = slab_coefficients(1.0, 0.1, F_HZ, COS)
    np.testing.assert_allclose(r_te, 0, atol=1e-15)
    np.testing.assert_allclose(r_tm, 0, atol=1e-15)
    np.testing.assert_allclose(t_te, 1, atol=1e-12)
    np.testing.assert_allclose(t_tm, 1, atol=1e-12)


@pytest.mark.parametrize("eta", [2.94, 4.0, 6.31])
def test_half_and_quarter_wave_slabs(eta):
    lam_in = LAMBDA / np.sqrt(eta)
    r_te, r_tm, t_te, _ = slab_coefficients(eta, [lam_in / 2, lam_in], F_HZ, 1.0)
    np.testing.assert_allclose(np.abs(r_te), 0, atol=1e-12)
    np.testing.assert_allclose(np.abs(r_tm), 0, atol=1e-12)
    np.testing.assert_allclose(np.abs(t_te), 1, atol=1e-12)
    r0 = (1 - np.sqrt(eta)) / (1 + np.sqrt(eta))
    r_q = slab_coefficients(eta, lam_in / 4, F_HZ, 1.0)[0]
    assert abs(r_q) == pytest.approx(2 * abs(r0) / (1 + r0**2), rel=1e-12)
    thick = np.linspace(0.001, 3 * lam_in, 2000)
    assert np.all(np.abs(slab_coefficients(eta, thick, F_HZ, 1.0)[0]) <= abs(r_q) + 1e-12)


def test_transmission_phase_is_excess_optical_path():
    # Almost-air slab (|R'| ~ 1e-5 up to 60 deg): t ~ exp(-j k d (sqrt(eta - sin^2) - cos)), the
    # excess phase relative to the straight free-space ray.
    eta, d = 1.0 + 1e-4, 0.05
    cos = COS[:61]
    _, _, t_te, t_tm = slab_coefficients(eta, d, F_HZ, cos)
    a = np.sqrt(eta - (1 - cos**2))
    expected = np.exp(-1j * K * d * (a - cos))
    np.testing.assert_allclose(t_te, expected, atol=1e-6)
    np.testing.assert_allclose(t_tm, expected, atol=1e-6)


# ------------------------------------------------------------------------ Transition function --


def test_transition_function_against_published_values():
    # Eight-digit values tabulated in the C sources of the jmm project (github.com/sampotter/jmm,
    # UTD module), same F(x) definition and e^{jwt} convention.
    x = np.array([0.3, 0.5, 0.7, 1.0, 1.5, 2.3, 4.0, 5.5])
    ref = np.array(
        [
            0.57171324 + 0.27299155j,
            0.67676271 + 0.26823295j,
            0.74395036 + 0.25485662j,
            0.80952548 + 0.23219939j,
            0.87298908 + 0.19820824j,
            0.92400385 + 0.15765107j,
            0.96578828 + 0.10728867j,
            0.97968559 + 0.08278728j,
        ]
    )
    np.testing.assert_allclose(utd_transition_function(x), ref, atol=1e-8)


def test_transition_function_against_modified_fresnel_integral():
    x = np.logspace(-8, 4, 400)
    fm, _ = modfresnelm(np.sqrt(x))  # int_sqrt(x)^inf exp(-j t^2) dt
    ref = 2j * np.sqrt(x) * np.exp(1j * x) * fm
    # (the reference itself loses ~x * 1e-16 in the phase of exp(jx))
    np.testing.assert_allclose(utd_transition_function(x), ref, rtol=1e-11)


def test_transition_function_limits():
    x = np.logspace(-10, -4, 20)
    # [KP74] eq. 29: F(x) ~ [sqrt(pi x) - 2 x e^{j pi/4}] e^{j(pi/4 + x)}, error O(x^1.5).
    small = (np.sqrt(np.pi * x) - 2 * x * np.exp(0.25j * np.pi)) * np.exp(1j * (np.pi / 4 + x))
    np.testing.assert_allclose(utd_transition_function(x), small, rtol=1e-5)
    x = np.logspace(3, 14, 20)
    large = 1 + 0.5j / x - 0.75 / x**2 - 1.875j / x**3 + 6.5625 / x**4
    np.testing.assert_allclose(utd_transition_function(x), large, rtol=1e-12)
    assert utd_transition_function(0.0) == 0
    assert utd_transition_function(-1.0) == 0
    # Continuous where the implementation switches to the asymptotic series.
    a, b = utd_transition_function([100 * (1 - 1e-12), 100.0])
    assert abs(a - b) < 1e-12


# -------------------------------------------------------------------------------------- UTD --


def _sommerfeld_u(krho, beta):
    """Exact half-plane term: e^{j k rho cos b} e^{j pi/4}/sqrt(pi) int_-inf^{sqrt(2k rho) cos(b/2)}
    e^{-j t^2} dt (plane wave u_i = e^{j k rho cos(phi - phi')}, e^{jwt})."""
    w = np.sqrt(2 * krho) * np.cos(beta / 2)
    s, c = fresnel(w * np.sqrt(2 / np.pi))
    integral = np.sqrt(np.pi) / 2 * np.exp(-0.25j * np.pi) + np.sqrt(np.pi / 2) * (c - 1j * s)
    return np.exp(1j * krho * np.cos(beta)) * np.exp(0.25j * np.pi) / np.sqrt(np.pi) * integral


def _wedge_series(n, krho, phi_i, phi, sign):
    """Exact eigenfunction series of plane-wave diffraction by a PEC wedge (Balanis ch. 13):
    u = (1/n) sum_m eps_m j^{m/n} J_{m/n}(k rho) [cos(m (phi - phi')/n) + sign cos(m(phi + phi')/n)]
    (sign -1 soft, +1 hard; n = 1 gives incident + reflected plane wave by Jacobi-Anger)."""
    m = np.arange(0, int(n * (krho + 60)))[:, None]
    nu = m / n
    eps_m = np.where(m == 0, 1.0, 2.0)
    terms = eps_m * np.exp(0.5j * np.pi * nu) * jv(nu, krho)
    terms = terms * (np.cos(nu * (phi - phi_i)) + sign * np.cos(nu * (phi + phi_i)))
    return terms.sum(axis=0) / n


def _utd_plane_wave_total(n, krho, phi_i, phi, eta=None):
    """GO (incident + face reflections) + UTD diffracted field, plane wave of unit amplitude."""
    k, rho = 1.0, krho
    ds, dh = utd_wedge_coefficients(n, k, rho, phi_i, phi, eta_0face=eta, eta_nface=eta)
    ud = np.exp(-1j * k * rho) / np.sqrt(rho)
    inc = np.where(np.abs(phi - phi_i) < np.pi, np.exp(1j * krho * np.cos(phi - phi_i)), 0)
    ref0 = np.where(phi + phi_i < np.pi, np.exp(1j * krho * np.cos(phi + phi_i)), 0)
    refn_phase = np.exp(1j * krho * np.cos(phi + phi_i - 2 * n * np.pi))
    refn = np.where(phi + phi_i > (2 * n - 1) * np.pi, refn_phase, 0)
    return inc - ref0 - refn + ds * ud, inc + ref0 + refn + dh * ud


@pytest.mark.parametrize("phi_i", [0.3, np.pi / 3, 2.0])
@pytest.mark.parametrize("krho", [5.0, 30.0, 200.0])
def test_half_plane_matches_sommerfeld_exact_solution(phi_i, krho):
    phi = np.linspace(0.005, 2 * np.pi - 0.005, 1501)
    us, uh = _utd_plane_wave_total(2.0, krho, phi_i, phi)
    exact_s = _sommerfeld_u(krho, phi - phi_i) - _sommerfeld_u(krho, phi + phi_i)
    exact_h = _sommerfeld_u(krho, phi - phi_i) + _sommerfeld_u(krho, phi + phi_i)
    # For the half plane under plane-wave incidence the KP-UTD field is the exact solution.
    np.testing.assert_allclose(us, exact_s, atol=1e-11)
    np.testing.assert_allclose(uh, exact_h, atol=1e-11)


def test_right_angle_wedge_matches_eigenfunction_series():
    n, phi_i = 1.5, 0.4
    phi = np.linspace(0.01, n * np.pi - 0.01, 600)
    # The same geometry seen from the n-face (phi -> n pi - phi) exercises the n-face terms.
    errors = []
    for krho in (10.0, 30.0, 60.0):
        us, uh = _utd_plane_wave_total(n, krho, phi_i, phi)
        err_s = np.max(np.abs(us - _wedge_series(n, krho, phi_i, phi, -1)))
        err_h = np.max(np.abs(uh - _wedge_series(n, krho, phi_i, phi, +1)))
        errors.append(max(err_s, err_h))
    # Asymptotic: error O((k rho)^-1.5)-ish, small and shrinking.
    assert errors[0] < 5e-3 and errors[1] < 1.2e-3 and errors[2] < 5e-4
    assert errors[0] > errors[1] > errors[2]


def _half_plane_link(phi_d, phi_i=np.pi / 3, s_i=3.0, s_d=5.0):
    """Spherical source at (s_i, phi_i), receiver at (s_d, phi_d) around an edge at the origin."""
    src = s_i * np.array([np.cos(phi_i), np.sin(phi_i)])
    rx = s_d * np.stack([np.cos(phi_d), np.sin(phi_d)], -1)
    d_los = np.linalg.norm(rx - src, axis=-1)
    img = s_i * np.array([np.cos(-phi_i), np.sin(-phi_i)])  # image in the 0-face (y = 0)
    d_ref = np.linalg.norm(rx - img, axis=-1)
    big_l = utd_distance_parameter(s_i, s_d)
    ds, dh = utd_wedge_coefficients(2.0, K, big_l, phi_i, phi_d)
    a_d = [diffracted_field_gain(d, s_i, s_d, K) for d in (ds, dh)]
    a_los = np.exp(-1j * K * d_los) / (2 * K * d_los)
    a_ref = np.exp(-1j * K * d_ref) / (2 * K * d_ref)
    return a_los, a_ref, a_d


def _db(a):
    return 20 * np.log10(np.abs(a))


@pytest.mark.parametrize("offset", [1e-7, 1e-6, 1e-5])
def test_half_plane_field_continuous_across_shadow_boundary(offset):
    # offset << 1/sqrt(kL) ~ 0.03 rad (transition width), and s * offset << lambda.
    phi_i = np.pi / 3
    isb = phi_i + np.pi
    lit, shadow = isb - offset, isb + offset
    a_los, _, (a_s, a_h) = _half_plane_link(np.array([lit, shadow]), phi_i)
    for a_d in (a_s, a_h):
        total_lit = a_los[0] + a_d[0]
        total_shadow = a_d[1]
        assert abs(_db(total_lit) - _db(total_shadow)) < 0.1
        assert abs(np.angle(total_lit / total_shadow)) < 0.02
        # ... while geometrical optics alone jumps by 6 dB there.
        assert abs(_db(a_los[0]) - _db(total_shadow)) > 5.0


def test_half_plane_diffracted_field_is_half_the_incident_on_the_boundary():
    phi_i = np.pi / 3
    a_los, _, (a_s, a_h) = _half_plane_link(np.array([phi_i + np.pi]), phi_i)
    for a_d in (a_s, a_h):
        # The singular term gives exactly -1/2 (lit-side limit); the three others add O(1/sqrt(kL)).
        assert abs(a_d[0]) / abs(a_los[0]) == pytest.approx(0.5, rel=0.02)
        assert abs(a_los[0] + a_d[0]) / abs(a_los[0]) == pytest.approx(0.5, rel=0.02)
    # Just inside the shadow the diffracted field alone carries half the incident field.
    a_los, _, (a_s, _) = _half_plane_link(np.array([phi_i + np.pi + 1e-7]), phi_i)
    assert abs(a_s[0]) / abs(a_los[0]) == pytest.approx(0.5, rel=0.02)


@pytest.mark.parametrize("offset", [1e-8, 1e-7])
def test_half_plane_field_continuous_across_reflection_boundary(offset):
    # LOS and reflection interfere: the total field varies on the scale s * offset ~ lambda / 100
    # for offset = 1e-5, so continuity is checked at much smaller offsets.
    phi_i = np.pi / 3
    rsb = np.pi - phi_i
    a_los, a_ref, (a_s, a_h) = _half_plane_link(np.array([rsb - offset, rsb + offset]), phi_i)
    for a_d, r in ((a_s, -1.0), (a_h, 1.0)):
        lit = a_los[0] + r * a_ref[0] + a_d[0]
        dark = a_los[1] + a_d[1]
        assert abs(_db(lit) - _db(dark)) < 0.1
        assert abs(lit - dark) < 1e-3 * abs(lit)
        assert abs(_db(lit - a_d[0]) - _db(dark - a_d[1])) > 1.0  # GO alone jumps


def _keller(n, k, phi_i, phi, beta0=np.pi / 2):
    """Keller GTD wedge coefficient (Keller 1962; Balanis ch. 13): no transition functions."""
    pref = np.exp(-0.25j * np.pi) * np.sin(np.pi / n) / (n * np.sqrt(2 * np.pi * k) * np.sin(beta0))
    t_minus = 1 / (np.cos(np.pi / n) - np.cos((phi - phi_i) / n))
    t_plus = 1 / (np.cos(np.pi / n) - np.cos((phi + phi_i) / n))
    return pref * (t_minus - t_plus), pref * (t_minus + t_plus)


@pytest.mark.parametrize("n,phi_i,phi", [(2.0, np.pi / 4, 1.7 * np.pi), (1.5, 0.3, 1.35 * np.pi)])
@pytest.mark.parametrize("beta0", [np.pi / 2, 1.0])
def test_deep_shadow_matches_keller(n, phi_i, phi, beta0):
    big_l = 50.0  # kL ~ 3e4: every transition function is ~ 1
    ds, dh = utd_wedge_coefficients(n, K, big_l, phi_i, phi, beta0)
    ks, kh = _keller(n, K, phi_i, phi, beta0)
    assert ds == pytest.approx(ks, rel=1e-3)
    assert dh == pytest.approx(kh, rel=1e-3)


def test_reciprocity_perfect_conductor():
    rng = _rng()
    for n in (1.25, 1.5, 2.0):
        a, b = rng.uniform(0, n * np.pi, (2, 3000))
        big_l = rng.uniform(0.01, 10.0, 3000)
        beta0 = rng.uniform(0.3, np.pi / 2, 3000)
        d_ab = utd_wedge_coefficients(n, K, big_l, a, b, beta0)
        d_ba = utd_wedge_coefficients(n, K, big_l, b, a, beta0)
        for x, y in zip(d_ab, d_ba, strict=True):
            np.testing.assert_allclose(x, y, rtol=1e-9, atol=1e-12)


def test_reciprocity_lossy_with_reciprocal_face_angles():
    rng = _rng()
    n = 1.5
    a, b = rng.uniform(0, n * np.pi, (2, 3000))
    kw = dict(eta_0face=ETA_DRYWALL, eta_nface=5.24 - 0.3j, face_angle="reciprocal")
    d_ab = utd_wedge_coefficients(n, K, 2.0, a, b, **kw)
    d_ba = utd_wedge_coefficients(n, K, 2.0, b, a, **kw)
    for x, y in zip(d_ab, d_ba, strict=True):
        np.testing.assert_allclose(x, y, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("face_angle", ["luebbers", "reciprocal"])
def test_lossy_heuristic_reduces_to_perfect_conductor(face_angle):
    n = 1.5
    a, b = np.meshgrid(np.linspace(0.05, n * np.pi - 0.05, 40), np.linspace(0.05, 4.6, 40))
    pec = utd_wedge_coefficients(n, K, 1.5, a, b)
    kw = dict(eta_0face=1 - 1e14j, eta_nface=1 - 1e14j, face_angle=face_angle)
    for x, y in zip(utd_wedge_coefficients(n, K, 1.5, a, b, **kw), pec, strict=True):
        np.testing.assert_allclose(x, y, rtol=1e-3, atol=1e-4 * np.abs(y).max())
    # Real metal (sigma = 1e7 S/m) away from grazing face angles: within 1 %.
    metal = material("metal", F_HZ).complex_permittivity()
    a, b = np.array([0.6, 1.0, 2.0, 3.5]), np.array([2.5, 3.9, 0.9, 1.2])
    pec = utd_wedge_coefficients(n, K, 1.5, a, b)
    kw = dict(eta_0face=metal, eta_nface=metal, face_angle=face_angle)
    for x, y in zip(utd_wedge_coefficients(n, K, 1.5, a, b, **kw), pec, strict=True):
        np.testing.assert_allclose(x, y, rtol=1e-2, atol=1e-2 * np.abs(y).max())
    # Only one face given: the other stays a perfect conductor.
    one = utd_wedge_coefficients(n, K, 1.5, a, b, eta_0face=1 - 1e14j, face_angle=face_angle)
    for x, y in zip(one, pec, strict=True):
        np.testing.assert_allclose(x, y, rtol=1e-5)


@pytest.mark.parametrize("face_angle", ["luebbers", "reciprocal"])
def test_lossy_half_plane_continuous_across_reflection_boundary(face_angle):
    # The heuristic must cancel the jump of the Fresnel-reflected GO field at the RSB.
    phi_i, s_i, s_d = np.pi / 3, 3.0, 5.0
    rsb = np.pi - phi_i
    phi = np.array([rsb - 1e-8, rsb + 1e-8])
    a_los, a_ref, _ = _half_plane_link(phi, phi_i, s_i, s_d)
    big_l = utd_distance_parameter(s_i, s_d)
    kw = dict(eta_0face=ETA_DRYWALL, eta_nface=ETA_DRYWALL, face_angle=face_angle)
    ds, dh = utd_wedge_coefficients(2.0, K, big_l, phi_i, phi, **kw)
    r_te, r_tm = fresnel_halfspace(ETA_DRYWALL, np.sin(phi_i))
    for d, r in ((ds, r_te), (dh, r_tm)):
        a_d = diffracted_field_gain(d, s_i, s_d, K)
        lit = a_los[0] + r * a_ref[0] + a_d[0]
        dark = a_los[1] + a_d[1]
        assert abs(lit - dark) < 1e-3 * abs(lit)


def test_luebbers_and_reciprocal_agree_on_reflection_boundaries():
    # The jump of D across each face's reflection boundary (which cancels the jump of the
    # reflected GO field) is the same for both face-angle choices.
    n, phi_i, delta = 1.5, 2.5, 1e-7
    kw = dict(eta_0face=ETA_DRYWALL, eta_nface=5.24 - 0.3j)
    for rsb in (np.pi - phi_i, (2 * n - 1) * np.pi - phi_i):
        phi = np.array([rsb - delta, rsb + delta])
        jumps = []
        for face_angle in ("luebbers", "reciprocal"):
            d = utd_wedge_coefficients(n, K, 2.0, phi_i, phi, **kw, face_angle=face_angle)
            jumps.append([x[1] - x[0] for x in d])
        np.testing.assert_allclose(jumps[0], jumps[1], rtol=1e-5)
        assert np.all(np.abs(jumps[0]) > 0.1)


def test_invalid_arguments():
    with pytest.raises(ValueError, match="face_angle"):
        utd_wedge_coefficients(1.5, K, 2.0, 0.3, 1.0, eta_0face=2.0, face_angle="nope")
    with pytest.raises(ValueError, match="n must be"):
        utd_wedge_coefficients(2.5, K, 2.0, 0.3, 1.0)


def test_spreading_and_distance_parameter():
    assert utd_spreading(3.0, 5.0) == pytest.approx(np.sqrt(3 / (5 * 8)))
    assert utd_spreading(np.inf, 4.0) == pytest.approx(0.5)
    assert utd_distance_parameter(3.0, 5.0) == pytest.approx(15 / 8)
    assert utd_distance_parameter(3.0, 5.0, np.pi / 6) == pytest.approx(15 / 8 / 4)


def test_wedge_coefficients_broadcast_and_finite_everywhere():
    n = np.array([1.5, 2.0])[:, None, None]
    phi_i = np.linspace(0, 1.5 * np.pi, 61)[None, :, None]
    phi_d = np.linspace(0, 1.5 * np.pi, 61)[None, None, :]
    ds, dh = utd_wedge_coefficients(n, K, 1.0, phi_i, phi_d)
    assert ds.shape == dh.shape == (2, 61, 61)
    assert np.all(np.isfinite(ds)) and np.all(np.isfinite(dh))
