"""Diffraction anywhere in a chain of reflections: kernels, oracle agreement, continuity, pruning.

Continuity is tested on the complex total field along receiver lines that cross a shadow
boundary: the largest second difference of the field must stay within a small multiple of its
typical (median) second difference. A geometrical-optics ray that switches off produces a step,
i.e. a second difference of the size of the ray itself; each test also checks that the same line
*is* discontinuous without the diffracted companions, so it cannot pass vacuously.
"""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from test_trace_engines import _match

from wdtgen.scene.build import SceneConfig, scene_from_region, shoebox_scene
from wdtgen.scene.materials import material
from wdtgen.trace import DIFFRACTION, NLOS2, OUTAGE, REFLECTION, TraceConfig, Tracer, trace
from wdtgen.trace import kernels as K
from wdtgen.trace.coefficients import (
    _fresnel_tail_g,
    _wedge_term,
    layered_coefficients,
    slab_coefficients,
    utd_transition_function,
)

F = 28e9
K0 = 2 * np.pi * F / 299_792_458.0


def _l_corridor():
    return scene_from_region(shapely.union(shapely.box(0, 0, 10, 2), shapely.box(0, 0, 2, 10)))


def _total(p) -> np.ndarray:
    return np.where(p.valid, p.gain.astype(np.complex128), 0).sum(axis=1)


def _jump_ratio(field: np.ndarray) -> float:
    """max |second difference| / median |second difference| of a sampled complex field."""
    dd = np.abs(np.diff(field, 2))
    return float(dd.max() / np.median(dd))


def _line(x0, y0, x1, y1, z, n=161):
    """n receivers from (x0, y0) to (x1, y1) at height z, shifted by 0.137 steps so that no
    sample falls exactly on a boundary through the lattice of round coordinates."""
    t = (np.arange(n) + 0.137) / (n - 1)
    return np.stack([x0 + t * (x1 - x0), y0 + t * (y1 - y0), np.full(n, z)], axis=1)


# --------------------------------------------------------------------------------------------
# Kernels against their numpy references
# --------------------------------------------------------------------------------------------


def test_numba_kernels_match_numpy_references():
    c = np.linspace(0.0, 1.0, 201)
    for eta, d in ((2.94 - 0.0787j, 0.10), (5.24 - 0.402j, 0.2), (1.48 - 0.025j, 0.015)):
        ref = slab_coefficients(eta, d, F, c)
        got = np.array([K.slab(eta, d, K0, x) for x in c]).T
        for r, g in zip(ref, got, strict=True):
            np.testing.assert_allclose(g, r, atol=1e-13)
    u = np.concatenate([np.linspace(0, 30, 30001), np.logspace(1.5, 4, 200)])
    g = np.array([K.fresnel_tail_g(x) for x in u])
    np.testing.assert_allclose(g, _fresnel_tail_g(u), rtol=1e-10)
    rng = np.random.default_rng(0)
    beta, n = rng.uniform(-7, 7, 4000), rng.uniform(1, 2, 4000)
    two_kl = 10 ** rng.uniform(-3, 5, 4000)
    for sign in (1, -1):
        for shadow in (False, True):
            ref = _wedge_term(beta, sign, n, two_kl, shadow)
            got = np.array(
                [K.wedge_term(a, sign, m, t, shadow) for a, m, t in zip(beta, n, two_kl)]
            )
            np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-12)
        bound = np.array([K.term_bound(a, sign, m, t) for a, m, t in zip(beta, n, two_kl)])
        assert np.all(bound >= np.abs(_wedge_term(beta, sign, n, two_kl)) * (1 - 1e-12))
    # The bounds rest on |F| <= 1 and |G| <= sqrt(pi).
    x = np.logspace(-12, 7, 100_000)
    assert np.abs(utd_transition_function(x)).max() <= K.F_ABS_MAX
    assert np.abs(_fresnel_tail_g(np.linspace(0, 50, 100_001))).max() <= np.sqrt(np.pi) + 1e-15


def test_coefficient_table_and_envelope_bound_the_exact_coefficients():
    from wdtgen.trace.diffraction_bounds import reflection_envelope
    from wdtgen.trace.field import material_coefficients
    from wdtgen.trace.geometry import Geometry

    scene = shoebox_scene(config=SceneConfig(wall_material="stud-partition"))
    geom = Geometry.from_scene(scene)
    table = K.coefficient_table(geom)
    env = reflection_envelope(geom)
    env_tm = reflection_envelope(geom, tm_only=True)
    c = np.random.default_rng(1).uniform(0, 1, 20_000)
    for m in range(len(geom.mat_nl)):
        r_te, r_tm, _, _ = material_coefficients(geom, np.full(c.shape, m), c)
        got = np.array([K.table_reflection(table, m, x) for x in c]).T
        np.testing.assert_allclose(got[0], r_te, atol=1e-9)
        np.testing.assert_allclose(got[1], r_tm, atol=1e-9)
        g = env.shape[1] - 1
        i = np.minimum((c * g).astype(int), g - 1)
        bound = np.maximum(env[m, i], env[m, i + 1])
        assert np.all(bound >= np.maximum(np.abs(r_te), np.abs(r_tm)))
        assert np.all(np.maximum(env_tm[m, i], env_tm[m, i + 1]) >= np.abs(r_tm))


# --------------------------------------------------------------------------------------------
# Layered partition (transfer matrix)
# --------------------------------------------------------------------------------------------


def test_layered_partition_transfer_matrix():
    c = np.linspace(0.0, 1.0, 101)
    eta = 2.94 - 0.0787j
    one = layered_coefficients([eta], [0.1], F, c)
    for a, b in zip(one, slab_coefficients(eta, 0.1, F, c), strict=True):
        np.testing.assert_allclose(a, b, atol=1e-11)  # (exact grazing is approached at 1e-12)
    # Two adjacent layers of one material are one slab of the summed thickness.
    two = layered_coefficients([eta, eta], [0.04, 0.06], F, c)
    for a, b in zip(two, one, strict=True):
        np.testing.assert_allclose(a, b, atol=1e-11)
    # Lossless stack conserves energy, a lossy one absorbs.
    r_te, r_tm, t_te, t_tm = layered_coefficients([2.0, 1.0, 3.0], [0.01, 0.05, 0.02], F, c)
    np.testing.assert_allclose(np.abs(r_te) ** 2 + np.abs(t_te) ** 2, 1.0, atol=1e-12)
    np.testing.assert_allclose(np.abs(r_tm) ** 2 + np.abs(t_tm) ** 2, 1.0, atol=1e-12)
    stud = material("stud-partition", F)
    e, t = stud.layer_stack()
    assert stud.thickness_m == pytest.approx(0.1) and len(e) == 3 and e[1] == 1.0
    r_te, r_tm, t_te, t_tm = layered_coefficients(e, t, F, c)
    assert np.all(np.abs(r_te) ** 2 + np.abs(t_te) ** 2 < 1.0 + 1e-12)
    # About 5 dB insertion loss at normal incidence, against 12.3 dB for the 10 cm slab.
    loss = -20 * np.log10(abs(t_te[-1]))
    assert 4.0 < loss < 6.5
    slab_loss = -20 * np.log10(abs(slab_coefficients(eta, 0.1, F, 1.0)[2]))
    assert slab_loss == pytest.approx(12.28, abs=0.01)


def test_transmission_through_stud_partitions_matches_reference():
    region = shapely.box(0, 0, 8, 4).difference(shapely.box(3.95, 0.0, 4.05, 3.0))
    scene = scene_from_region(region, SceneConfig(wall_material="stud-partition"))
    tx = np.array([1.5, 1.2, 1.5])
    rx = np.array([[6.5, 1.0, 1.4], [6.0, 2.5, 1.0], [2.0, 3.0, 2.0]])
    on = TraceConfig(max_reflections=1, diffraction=False, transmission=True)
    _match(
        trace(scene, tx, rx, on),
        trace(scene, tx, rx, TraceConfig(**{**on.to_dict(), "engine": "reference"})),
    )


# --------------------------------------------------------------------------------------------
# The Embree engine against the exhaustive oracle on the new path families
# --------------------------------------------------------------------------------------------


def _points(region, n, seed):
    rng = np.random.default_rng(seed)
    x0, y0, x1, y1 = region.bounds
    pts = []
    while len(pts) < n:
        p = rng.uniform([x0, y0], [x1, y1])
        if region.contains(shapely.Point(p)) and region.boundary.distance(shapely.Point(p)) > 0.05:
            pts.append([*p, rng.uniform(0.3, 2.7)])
    return np.array(pts)


@pytest.mark.parametrize(
    "name, region, max_reflections, max_diffractions",
    [
        (
            "shoebox with a pillar",
            shapely.box(0, 0, 7, 5).difference(shapely.box(3, 2, 3.6, 2.7)),
            2,
            1,
        ),
        ("L corridor", shapely.union(shapely.box(0, 0, 10, 2), shapely.box(0, 0, 2, 10)), 2, 1),
        ("T junction", shapely.union(shapely.box(0, 0, 12, 2), shapely.box(5, 0, 7, 9)), 2, 1),
        (
            "shoebox with a pillar, D-D",
            shapely.box(0, 0, 7, 5).difference(shapely.box(3, 2, 3.6, 2.7)),
            1,
            2,
        ),
        ("T junction, D-D", shapely.union(shapely.box(0, 0, 12, 2), shapely.box(5, 0, 7, 9)), 1, 2),
    ],
)
def test_engines_agree_on_diffraction_families(name, region, max_reflections, max_diffractions):
    scene = scene_from_region(region, SceneConfig())
    pts = _points(region, 13, len(name))
    cfg = dict(
        max_reflections=max_reflections,
        max_diffractions=max_diffractions,
        strict=True,
        diffraction_range_db=None,
        max_paths=5000,
    )
    a = trace(scene, pts[0], pts[1:], TraceConfig(**cfg))
    b = trace(scene, pts[0], pts[1:], TraceConfig(**cfg, engine="reference"))
    _match(a, b)
    kinds = a.kinds[a.valid]
    n_diff = (kinds == DIFFRACTION).sum(axis=1)
    n_refl = (kinds == REFLECTION).sum(axis=1)
    assert ((n_diff == 1) & (n_refl >= 1)).any()  # reflection-diffraction families are found
    if max_diffractions == 2:
        assert (n_diff == 2).any()


# --------------------------------------------------------------------------------------------
# Continuity across shadow boundaries
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("max_reflections", [1, 2])
def test_continuity_where_a_corner_cuts_a_reflected_ray(max_reflections):
    # L corridor: the reflection on the floor wall y = 0 of the TX at (4, 0.5) is cut by the
    # corner (2, 2); the boundary runs from the TX image (4, -0.5) through the corner and crosses
    # y = 4 at x = 0.4. The reflection-diffraction path takes over.
    scene = _l_corridor()
    tx = np.array([4.0, 0.5, 1.5])
    rx = _line(0.36, 4.0, 0.44, 4.0, 1.2)
    cfg = dict(max_reflections=max_reflections, strict=True)
    on = trace(scene, tx, rx, TraceConfig(**cfg))
    off = trace(scene, tx, rx, TraceConfig(**cfg, diffraction=False))
    lit = ((off.n_interactions == 1) & off.valid).any(axis=1)
    assert lit.any() and not lit.all()  # the line crosses the boundary of a reflected ray
    assert _jump_ratio(_total(off)) > 30
    assert _jump_ratio(_total(on)) < 6


@pytest.mark.parametrize("max_reflections", [1, 2])
def test_continuity_at_a_wedge_own_reflection_boundary(max_reflections):
    # The reflection of the TX on the face y = 2 (x >= 2) ends at the corner; its boundary from the
    # image (4, 3.5) through (2, 2) crosses x = 1 at y = 1.25. At max_reflections = 1 the
    # face-plus-floor ray is not traced: its diffracted companion takes the shadow branch.
    scene = _l_corridor()
    tx = np.array([4.0, 0.5, 1.5])
    rx = _line(1.0, 1.21, 1.0, 1.29, 1.1)
    cfg = dict(max_reflections=max_reflections, strict=True)
    on = trace(scene, tx, rx, TraceConfig(**cfg))
    off = trace(scene, tx, rx, TraceConfig(**cfg, diffraction=False))
    assert _jump_ratio(_total(off)) > 15
    assert _jump_ratio(_total(on)) < 6


def test_continuity_at_an_incident_shadow_boundary_with_bounces():
    # Boundary from the TX (4, 0.5) through the corner (2, 2): x = 1 at y = 2.75.
    scene = _l_corridor()
    tx = np.array([4.0, 0.5, 1.5])
    rx = _line(1.0, 2.71, 1.0, 2.79, 0.8)
    on = trace(scene, tx, rx, TraceConfig(max_reflections=2, strict=True))
    off = trace(scene, tx, rx, TraceConfig(max_reflections=2, diffraction=False))
    assert _jump_ratio(_total(off)) > 30
    assert _jump_ratio(_total(on)) < 6


def test_reflection_boundary_jump_is_the_te_reflected_ray():
    # Horizontal paths (TX and RX at one height, no bounce: order 1 without floor variants is
    # max_reflections=1 with k = 0 only for these paths), vertical polarisation: the wedge face
    # reflects TE and the soft coefficient's reflection-boundary term must carry exactly the jump
    # of that ray. With the hard coefficient in its place the jump would be the TM ray's.
    scene = _l_corridor()
    tx = np.array([4.0, 0.5, 1.5])
    y_b = 1.25
    rx = np.array([[1.0, y_b - 1e-6, 1.5], [1.0, y_b + 1e-6, 1.5]])
    p = trace(scene, tx, rx, TraceConfig(max_reflections=1, max_paths=1000))
    flat = p.valid & np.all(
        np.isnan(p.points[..., 2]) | (np.abs(p.points[..., 2] - 1.5) < 1e-4), axis=2
    )
    diff = flat & (p.kinds == DIFFRACTION).any(axis=2) & (p.n_interactions == 1)
    face = flat & (p.n_interactions == 1) & (p.kinds[:, :, 0] == REFLECTION)
    face &= np.abs(p.points[:, :, 0, 1] - 2.0) < 1e-5
    assert face[0].sum() + face[1].sum() == 1  # the face ray exists on one side only
    side = 0 if face[0].any() else 1
    g_face = p.gain[side][face[side]][0].astype(np.complex128)
    g_d = [np.where(diff[i], p.gain[i].astype(np.complex128), 0).sum() for i in range(2)]
    jump = g_d[side] - g_d[1 - side]  # diffracted field on the lit side minus the shadow side
    assert abs(jump + g_face) < 0.02 * abs(g_face)  # GO + D continuous: D jumps by -GO
    # The hard-polarisation reflection coefficient of that face differs: a swap would show.
    from wdtgen.trace.field import material_coefficients
    from wdtgen.trace.geometry import Geometry

    geom = Geometry.from_scene(scene)
    cos = abs(np.cos(np.arctan2(1.5, 2.0 + 0.5)))
    r_te, r_tm, _, _ = material_coefficients(geom, np.array([0]), np.array([cos]))
    assert abs(abs(r_te[0]) - abs(r_tm[0])) > 0.1


# --------------------------------------------------------------------------------------------
# Link states, pruning exactness, reciprocity
# --------------------------------------------------------------------------------------------


def test_rooms_behind_a_corner_of_a_corridor_are_reached_as_higher_order_nlos():
    # A side room off the vertical arm of an L: from the TX in the horizontal arm no single
    # interaction reaches it, reflection-diffraction and diffraction-reflection paths do.
    region = shapely.union_all(
        [shapely.box(0, 0, 10, 2), shapely.box(0, 0, 2, 10), shapely.box(2, 7, 6, 10)]
    )
    scene = scene_from_region(region, SceneConfig())
    tx = np.array([8.0, 1.0, 1.5])
    rx = np.array([[4.5, 9.0, 1.5], [5.5, 8.0, 1.2]])
    p = trace(scene, tx, rx, TraceConfig(max_reflections=2, strict=True))
    assert (p.link_state == NLOS2).all()
    assert (p.strongest_n_interactions >= 2).all()
    assert not (p.valid & (p.n_interactions <= 1)).any()
    old = trace(scene, tx, rx, TraceConfig(max_reflections=2, diffraction=False))
    assert (old.link_state == OUTAGE).all()


def test_pruning_keeps_exactly_the_strongest_paths():
    scene = scene_from_region(shapely.union(shapely.box(0, 0, 12, 2), shapely.box(5, 0, 7, 9)))
    pts = _points(shapely.union(shapely.box(0, 0, 12, 2), shapely.box(5, 0, 7, 9)), 31, 3)
    full = trace(scene, pts[0], pts[1:], TraceConfig(max_paths=10000, diffraction_range_db=None))
    for k, rng in ((15, None), (40, 30.0), (10000, 20.0)):
        p = trace(scene, pts[0], pts[1:], TraceConfig(max_paths=k, diffraction_range_db=rng))
        g_full = np.where(full.valid, np.abs(full.gain.astype(np.complex128)) ** 2, 0.0)
        diffracted = (full.kinds == DIFFRACTION).any(axis=2)
        if rng is not None:
            best = g_full.max(axis=1, keepdims=True)
            g_full = np.where(~diffracted | (g_full >= best * 10 ** (-rng / 10)), g_full, 0.0)
        for i in range(p.n_links):
            want = np.sort(g_full[i][g_full[i] > 0])[::-1][:k]
            got = np.abs(p.gain[i][p.valid[i]].astype(np.complex128)) ** 2
            np.testing.assert_allclose(got, want, rtol=1e-6)
        np.testing.assert_array_equal(p.link_state, full.link_state)


def test_double_diffraction_reciprocity():
    region = shapely.union(shapely.box(0, 0, 12, 2), shapely.box(5, 0, 7, 9))
    scene = scene_from_region(region, SceneConfig())
    a, b = np.array([1.0, 1.0, 1.4]), np.array([6.2, 8.0, 1.9])
    cfg = TraceConfig(
        max_reflections=1, max_diffractions=2, max_paths=5000, diffraction_range_db=None
    )
    p, q = trace(scene, a, b[None], cfg), trace(scene, b, a[None], cfg)
    da = np.sort(np.round(p.delay_s[0][p.valid[0]] * 3e8, 6))
    db = np.sort(np.round(q.delay_s[0][q.valid[0]] * 3e8, 6))
    np.testing.assert_array_equal(da, db)
    assert ((p.kinds[0][p.valid[0]] == DIFFRACTION).sum(axis=1) == 2).any()
    ta, tb = _total(p)[0], _total(q)[0]
    assert abs(ta - tb) <= 1e-5 * abs(ta)


def test_edge_discovery_is_tx_independent_and_cached():
    scene = _l_corridor()
    tr = Tracer(scene, TraceConfig(max_reflections=2))
    rx = _line(0.5, 5.0, 1.5, 9.0, 1.4, 7)
    a = tr.trace([4.0, 0.5, 1.5], rx)
    seqs = {e: [s.copy() for s in v] for e, v in tr.edges._seq.items()}
    tr.trace([9.0, 1.5, 1.0], rx)  # another TX: same edge sequences
    for e, v in seqs.items():
        for s0, s1 in zip(v, tr.edges._seq[e], strict=True):
            np.testing.assert_array_equal(s0, s1)
    b = Tracer(scene, TraceConfig(max_reflections=2)).trace([4.0, 0.5, 1.5], rx)
    assert a.gain.tobytes() == b.gain.tobytes() and a.points.tobytes() == b.points.tobytes()


def test_head_wall_bounds_dominate_every_variant():
    """The search's pre-skips (``head_wall_bounds``): for every head and every elevation a
    variant can have (c >= c_lo), the product of its walls' envelopes is at most ``wenv``, and
    ``smax`` is the running maximum of bound * wenv to the end of each group."""
    from wdtgen.floorplan import procedural_floorplan, rx_grid
    from wdtgen.scene.build import build_scene
    from wdtgen.trace.chains import concat
    from wdtgen.trace.diffraction_bounds import (
        _env,
        head_bins,
        head_keys,
        head_wall_bounds,
        suffix_envelope,
    )

    fp = procedural_floorplan("synth-A")
    scene = build_scene(fp)
    grid = rx_grid(fp).positions
    m = 3
    tr = Tracer(scene, TraceConfig(max_reflections=m, max_diffractions=2))
    _, heads = tr._tx_work(grid[len(grid) // 2])
    h = concat(heads, m + 1)
    geom = tr.geometry
    hbin = head_bins(h, geom)
    order = np.lexsort((-h.bound, hbin, h.n_walls, h.edge))
    h, key = h.take(order), head_keys(h.take(order), hbin[order], m)
    c_lo, wenv, smax = head_wall_bounds(h, geom, key, m, suffix_envelope(tr.envelope))
    assert len(h) > 100 and (h.n_walls > 0).any() and (h.n_diff > 0).any()
    assert (wenv <= 1.0).all() and (wenv > 0.0).all()
    rng = np.random.default_rng(0)
    for i in range(len(h)):
        for c in np.r_[c_lo[i], rng.uniform(c_lo[i], 1.0, 8), 1.0]:
            p = 1.0
            for a in range(h.q):
                if h.kind[i, a] == REFLECTION:
                    p *= _env(tr.envelope, geom.wall_mat[h.ident[i, a]], h.wcos[i, a] * c)
            assert p <= wenv[i] * (1.0 + 1e-12)
    val = h.bound * wenv
    for i in range(len(h)):
        same = np.flatnonzero(key == key[i])
        assert smax[i] == val[same[same >= i]].max()
