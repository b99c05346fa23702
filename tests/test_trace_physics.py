"""Physics of the tracer against closed forms: Friis, two-ray, shoebox images, UTD, reciprocity."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import shapely

from wdtgen.scene.build import SceneConfig, scene_from_region, shoebox_scene
from wdtgen.scene.materials import material
from wdtgen.trace import DIFFRACTION, LOS, NLOS1, REFLECTION, TraceConfig, trace
from wdtgen.trace.coefficients import fresnel_halfspace

C = 299_792_458.0
F = 28e9
LAM = C / F
K = 2 * np.pi / LAM


def _az_el(v):
    v = np.asarray(v, dtype=np.float64)
    return np.degrees(np.arctan2(v[..., 1], v[..., 0])), np.degrees(
        np.arctan2(v[..., 2], np.hypot(v[..., 0], v[..., 1]))
    )


def test_free_space_friis_delay_and_angles():
    # Walls 500 m away and order 0: the only path is the direct one.
    scene = shoebox_scene((1000.0, 1000.0), (-500.0, -500.0))
    tx = np.array([0.3, -0.2, 1.1])
    rx = np.array([[4.0, 3.0, 1.1], [-2.5, 7.0, 2.9], [0.3, -0.2 - 1e-3, 0.2], [-9.0, -0.2, 1.1]])
    p = trace(scene, tx, rx, TraceConfig(max_reflections=0, diffraction=False, strict=True))
    assert p.valid.sum(axis=1).tolist() == [1, 1, 1, 1]
    d = np.linalg.norm(rx - tx, axis=1)
    a = p.gain[:, 0].astype(np.complex128)
    np.testing.assert_allclose(np.abs(a), LAM / (4 * np.pi * d), rtol=1e-6)
    expect = LAM / (4 * np.pi * d) * np.exp(-1j * K * d)
    np.testing.assert_allclose(a, expect, rtol=2e-6, atol=0)  # complex64 storage
    np.testing.assert_allclose(p.delay_s[:, 0], d / C, rtol=1e-14)
    az, el = _az_el(rx - tx)
    az = np.where(az <= -180, az + 360, az)
    np.testing.assert_allclose(p.aod_az_deg[:, 0], az, atol=1e-4)
    np.testing.assert_allclose(p.aod_el_deg[:, 0], el, atol=1e-4)
    baz, bel = _az_el(tx - rx)
    baz = np.where(baz <= -180, baz + 360, baz)
    np.testing.assert_allclose(p.aoa_az_deg[:, 0], baz, atol=1e-4)
    np.testing.assert_allclose(p.aoa_el_deg[:, 0], bel, atol=1e-4)
    assert p.aoa_az_deg[3, 0] == pytest.approx(0.0, abs=1e-5)  # arrives from +x
    assert p.aod_az_deg[3, 0] == pytest.approx(180.0)  # (-180, 180]: -180 is written +180
    assert (p.link_state == LOS).all() and (p.strongest_n_interactions == 0).all()
    assert (p.n_interactions[:, 0] == 0).all() and (p.kinds[:, 0] == -1).all()


def test_two_ray_ground_reflection_closed_form():
    # A huge hall with a 20 m ceiling: order 1 = direct + floor + ceiling (+ far walls).
    scene = shoebox_scene((1000.0, 1000.0), (-500.0, -500.0), SceneConfig(height_m=19.5))
    tx = np.array([0.0, 0.0, 1.5])
    dist = np.array([2.0, 5.0, 11.0, 30.0])
    rx = np.stack([dist, np.zeros(4), np.full(4, 1.2)], axis=1)
    p = trace(scene, tx, rx, TraceConfig(max_reflections=1, diffraction=False, strict=True))
    eta = material("concrete", F).complex_permittivity()
    for i, x in enumerate(dist):
        d1 = np.hypot(x, 0.3)
        d2 = np.hypot(x, 2.7)  # unfolded: TX 1.5 m above, RX image 1.2 m below the floor
        v = p.valid[i]
        floor = v & (p.n_interactions[i] == 1) & (np.abs(p.points[i, :, 0, 2]) < 1e-5)
        direct = v & (p.n_interactions[i] == 0)
        assert floor.sum() == 1 and direct.sum() == 1
        _, r_tm = fresnel_halfspace(eta, 2.7 / d2)
        a_floor = LAM / (4 * np.pi * d2) * np.exp(-1j * K * d2) * r_tm
        a_direct = LAM / (4 * np.pi * d1) * np.exp(-1j * K * d1)
        got_f = p.gain[i][floor][0].astype(np.complex128)
        got_d = p.gain[i][direct][0].astype(np.complex128)
        assert abs(got_f - a_floor) <= 2e-6 * abs(a_floor)
        assert abs(got_d + got_f - (a_direct + a_floor)) <= 2e-6 * abs(a_direct)
        np.testing.assert_allclose(p.delay_s[i][floor][0], d2 / C, rtol=1e-13)
        # Floor point where the unfolded line crosses z = 0: x * 1.5 / 2.7.
        np.testing.assert_allclose(p.points[i][floor][0, 0], [x * 1.5 / 2.7, 0, 0], atol=1e-5)
        assert p.kinds[i][floor][0, 0] == REFLECTION
        assert p.aod_el_deg[i][floor][0] < 0 < p.aoa_el_deg[i][floor][0] + 90


def _shoebox_images(src, size, order):
    """Distances from ``src`` of all images of order ``order`` in a box [0, W] x [0, D] x [0, H]."""
    out = []
    rng = range(-order, order + 1)
    for n in itertools.product(rng, rng, rng):
        if sum(abs(v) for v in n) != order:
            continue
        img = [
            ni * s + (c if ni % 2 == 0 else s - c) for ni, s, c in zip(n, size, src, strict=True)
        ]
        out.append(img)
    return np.array(out)


def test_shoebox_image_counts_and_lengths():
    w, d, h = 6.0, 4.0, 3.0
    scene = shoebox_scene((w, d))
    tx = np.array([2.2, 1.55, 1.7])
    rx = np.array([[4.3, 2.9, 1.2], [1.1, 0.7, 2.0], [5.5, 3.6, 0.4]])
    p = trace(scene, tx, rx, TraceConfig(max_reflections=3, diffraction=False, strict=True))
    for i in range(len(rx)):
        v = p.valid[i]
        counts = np.bincount(p.n_interactions[i][v], minlength=4)
        assert counts.tolist() == [1, 6, 18, 38]
        for order in range(4):
            imgs = _shoebox_images(tx, (w, d, h), order)
            expect = np.sort(np.linalg.norm(imgs - rx[i], axis=1))
            got = np.sort(p.delay_s[i][v & (p.n_interactions[i] == order)] * C)
            np.testing.assert_allclose(got, expect, rtol=1e-12)
    # Order 4 (66 images) with the default tracer too.
    p4 = trace(scene, tx, rx[:1], TraceConfig(max_reflections=4, diffraction=False, strict=True))
    assert np.bincount(p4.n_interactions[0][p4.valid[0]]).tolist() == [1, 6, 18, 38, 66]


def _corner_scene():
    # An L-shaped corridor: one convex corner at (2, 2) (exterior angle 270 deg, n = 1.5).
    region = shapely.union(shapely.box(0, 0, 10, 2), shapely.box(0, 0, 2, 10))
    return scene_from_region(region, SceneConfig())


def test_diffraction_fills_shadow_continuously():
    scene = _corner_scene()
    tx = np.array([4.0, 0.5, 1.5])
    # Shadow boundary through the corner: y = 2 + 0.75 (2 - x); at x = 1 it is y = 2.75.
    y = np.arange(2.3025, 4.50, 0.005)  # never exactly on the boundary
    rx = np.stack([np.full_like(y, 1.0), y, np.full_like(y, 1.5)], axis=1)
    cfg = TraceConfig(max_reflections=0, diffraction=True, strict=True)
    p = trace(scene, tx, rx, cfg)
    lit = y < 2.75
    has_los = (p.valid & (p.n_interactions == 0)).any(axis=1)
    assert (has_los == lit).all()
    diff = p.valid & (p.kinds[:, :, 0] == DIFFRACTION)
    assert diff.any(axis=1).all()
    assert (p.link_state[~lit] == NLOS1).all() and (p.link_state[lit] == LOS).all()
    total = np.where(p.valid, p.gain.astype(np.complex128), 0).sum(axis=1)
    db = 20 * np.log10(np.abs(total))
    assert np.max(np.abs(np.diff(db))) < 1.0  # continuous at 5 mm steps, incl. the boundary
    # At the boundary the field is half the free-space field (-6 dB), deep shadow decays.
    d_b = np.hypot(1.0 - 4.0, 2.75 - 0.5)
    i_b = np.argmin(np.abs(y - 2.75))
    assert db[i_b] == pytest.approx(20 * np.log10(LAM / (4 * np.pi * d_b) / 2), abs=1.0)
    assert db[-1] < db[i_b] - 10
    # With floor/ceiling bounces on, every vertical image shares the 2D shadow boundary and has
    # its diffracted companion: still no jump across it (0.5 mm steps, RX below the TX height).
    y2 = np.arange(2.72025, 2.78, 0.0005)
    rx2 = np.stack([np.full_like(y2, 1.0), y2, np.full_like(y2, 1.2)], axis=1)
    p2 = trace(scene, tx, rx2, TraceConfig(max_reflections=2, diffraction=True, strict=True))
    geo = p2.valid & ~(p2.kinds == DIFFRACTION).any(axis=2)
    lit2 = y2 < 2.75
    go_floor = geo & (p2.n_interactions == 1) & (np.abs(p2.points[:, :, 0, 2]) < 1e-5)
    assert go_floor[lit2].any(axis=1).all() and not go_floor[~lit2].any()
    db2 = 20 * np.log10(np.abs(np.where(p2.valid, p2.gain.astype(np.complex128), 0).sum(axis=1)))
    i_b = np.flatnonzero(lit2)[-1]
    assert abs(db2[i_b + 1] - db2[i_b]) < 0.3  # 0.8 dB without the vertical companions
    assert np.max(np.abs(np.diff(db2))) < 1.0
    # The diffracted path bends at the corner's edge, at the Keller-cone height.
    pt = p.points[~lit][diff[~lit]][:, 0]
    np.testing.assert_allclose(pt, np.broadcast_to([2.0, 2.0, 1.5], pt.shape), atol=1e-5)


def test_diffraction_switch_off():
    scene = _corner_scene()
    rx = np.array([[1.0, 6.0, 1.5]])
    p = trace(scene, [4.0, 0.5, 1.5], rx, TraceConfig(max_reflections=1, diffraction=False))
    assert not (p.kinds == DIFFRACTION).any()
    p = trace(scene, [4.0, 0.5, 1.5], rx, TraceConfig(max_reflections=1, diffraction=True))
    assert (p.kinds == DIFFRACTION).any()


def test_reciprocity_swapped_tx_rx():
    region = shapely.union(shapely.box(0, 0, 10, 2), shapely.box(0, 0, 2, 10)).difference(
        shapely.box(0.8, 5.0, 1.2, 5.6)
    )
    scene = scene_from_region(region, SceneConfig())
    a = np.array([7.3, 1.1, 1.6])
    bs = np.array([[1.2, 3.3, 1.1], [0.4, 1.5, 2.2], [5.0, 0.4, 0.9]])
    cfg = TraceConfig(max_reflections=3, diffraction=True)
    fwd = trace(scene, a, bs, cfg)
    for i, b in enumerate(bs):
        back = trace(scene, b, a[None], cfg)
        va, vb = fwd.valid[i], back.valid[0]
        assert va.sum() == vb.sum() > 5
        oa = np.lexsort((np.abs(fwd.gain[i][va]), np.round(fwd.delay_s[i][va] * C, 6)))
        ob = np.lexsort((np.abs(back.gain[0][vb]), np.round(back.delay_s[0][vb] * C, 6)))
        np.testing.assert_allclose(fwd.delay_s[i][va][oa], back.delay_s[0][vb][ob], rtol=1e-12)
        ga = fwd.gain[i][va][oa].astype(np.complex128)
        gb = back.gain[0][vb][ob].astype(np.complex128)
        np.testing.assert_allclose(ga, gb, rtol=1e-5, atol=1e-5 * np.abs(ga).max())
        for x, y in (("aod", "aoa"), ("aoa", "aod")):
            for comp in ("az", "el"):
                fa = getattr(fwd, f"{x}_{comp}_deg")[i][va][oa]
                fb = getattr(back, f"{y}_{comp}_deg")[0][vb][ob]
                diff = (fa - fb + 180.0) % 360.0 - 180.0
                assert np.abs(diff).max() < 1e-3


def test_jones_matches_scalar_model_for_horizontal_wall_bounces():
    # TX and RX at the same height, no floor/ceiling bounce: E stays vertical = TE on every wall.
    scene = shoebox_scene((6.0, 4.0))
    tx, rx = np.array([2.2, 1.55, 1.4]), np.array([[4.3, 2.9, 1.4], [0.7, 3.1, 1.4]])
    kw = dict(max_reflections=3, diffraction=False)
    a = trace(scene, tx, rx, TraceConfig(**kw, polarization="jones"))
    b = trace(scene, tx, rx, TraceConfig(**kw, polarization="te-tm"))
    for i in range(len(rx)):
        ga, gb = [], []
        for p, out in ((a, ga), (b, gb)):
            z = p.points[i, :, :, 2]
            flat = p.valid[i] & np.all(np.isnan(z) | (np.abs(z - 1.4) < 1e-5), axis=1)
            assert flat.sum() == 25  # all wall-only paths of orders 0-3 (1 + 4 + 8 + 12)
            order = np.argsort(p.delay_s[i][flat])
            out.append(p.gain[i][flat][order])
        np.testing.assert_allclose(ga[0], gb[0], rtol=1e-6)


def test_jones_inclined_normal_wall_bounce_is_tm():
    # 2D-normal incidence on the wall x = 0 with an inclined path: the plane of incidence is
    # vertical, so the vertical polarisation is TM there; received field = -r_tm (basis signs).
    from wdtgen.trace.coefficients import slab_coefficients

    scene = shoebox_scene((6.0, 4.0))
    tx, rx = np.array([1.0, 2.0, 0.6]), np.array([[2.5, 2.0, 2.6]])
    p = trace(scene, tx, rx, TraceConfig(max_reflections=1, diffraction=False))
    sel = p.valid[0] & (p.n_interactions[0] == 1) & (np.abs(p.points[0, :, 0, 0]) < 1e-5)
    assert sel.sum() == 1
    l2, dz = 1.0 + 2.5, 2.0
    s = np.hypot(l2, dz)
    wall = material("layered-drywall", F)
    r_te, r_tm, _, _ = slab_coefficients(wall.complex_permittivity(), wall.thickness_m, F, l2 / s)
    expect = LAM / (4 * np.pi * s) * np.exp(-1j * K * s) * (-r_tm)
    got = p.gain[0][sel][0].astype(np.complex128)
    assert abs(got - expect) <= 1e-5 * abs(expect)
    assert abs(abs(r_te) - abs(r_tm)) > 0.05  # the scalar TE model would be visibly wrong here
    q = trace(
        scene, tx, rx, TraceConfig(max_reflections=1, diffraction=False, polarization="te-tm")
    )
    sel_q = q.valid[0] & (q.n_interactions[0] == 1) & (np.abs(q.points[0, :, 0, 0]) < 1e-5)
    got_q = q.gain[0][sel_q][0].astype(np.complex128)
    assert abs(got_q - LAM / (4 * np.pi * s) * np.exp(-1j * K * s) * r_te) <= 1e-5 * abs(expect)
