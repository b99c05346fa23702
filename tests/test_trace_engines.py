"""Embree engine vs reference engine, strict invariants on procedural maps, determinism, config."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from wdtgen.errors import ConfigError
from wdtgen.floorplan import procedural_floorplan, rx_grid
from wdtgen.scene.build import SceneConfig, build_scene, scene_from_region
from wdtgen.trace import TRANSMISSION, StrictCheckError, TraceConfig, Tracer, checks, trace

C = 299_792_458.0


def _random_room(seed: int):
    """A rectangular room with 1-3 random rectangular pillars (holes) and random points inside."""
    rng = np.random.default_rng(seed)
    w, d = rng.uniform(5, 9), rng.uniform(4, 7)
    region = shapely.box(0, 0, w, d)
    for _ in range(rng.integers(1, 4)):
        cx, cy = rng.uniform(1, w - 1), rng.uniform(1, d - 1)
        sx, sy = rng.uniform(0.2, 0.8, 2)
        region = region.difference(shapely.box(cx - sx / 2, cy - sy / 2, cx + sx / 2, cy + sy / 2))
    if region.geom_type != "Polygon":
        region = max(region.geoms, key=lambda g: g.area)
    pts = []
    while len(pts) < 41:
        p = rng.uniform([0, 0], [w, d])
        if region.contains(shapely.Point(p)) and region.boundary.distance(shapely.Point(p)) > 0.05:
            pts.append([*p, rng.uniform(0.3, 2.7)])
    pts = np.array(pts)
    return scene_from_region(region, SceneConfig()), pts[0], pts[1:]


def _order(p, i):
    """Paths of link i ordered by length, then angles of arrival (ties: mirror-symmetric paths)."""
    v = p.valid[i]
    return np.lexsort(
        (
            np.round(p.aod_az_deg[i][v], 2),
            np.round(p.aoa_az_deg[i][v], 2),
            np.round(p.aoa_el_deg[i][v], 2),
            np.round(p.delay_s[i][v] * C, 6),
        )
    )


def _match(a, b, rtol=1e-5):
    """Same set of paths per link (by length, then gain), same gains, angles, kinds and points."""
    assert a.valid.sum() == b.valid.sum() > 0
    for i in range(a.n_links):
        va, vb = a.valid[i], b.valid[i]
        assert va.sum() == vb.sum(), f"link {i}: {va.sum()} vs {vb.sum()} paths"
        if not va.any():
            continue
        oa = _order(a, i)
        ob = _order(b, i)
        np.testing.assert_allclose(a.delay_s[i][va][oa], b.delay_s[i][vb][ob], rtol=1e-12)
        ga, gb = a.gain[i][va][oa], b.gain[i][vb][ob]
        np.testing.assert_allclose(ga, gb, rtol=rtol, atol=rtol * np.abs(gb).max())
        for name in ("aoa_az_deg", "aoa_el_deg", "aod_az_deg", "aod_el_deg"):
            x, y = getattr(a, name)[i][va][oa], getattr(b, name)[i][vb][ob]
            assert np.abs((x - y + 180) % 360 - 180).max() < 1e-3, name
        np.testing.assert_array_equal(a.kinds[i][va][oa], b.kinds[i][vb][ob])
        np.testing.assert_allclose(a.points[i][va][oa], b.points[i][vb][ob], atol=1e-4)
    np.testing.assert_array_equal(a.link_state, b.link_state)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_embree_and_reference_engines_agree(seed):
    scene, tx, rx = _random_room(seed)
    for order, diffraction in ((2, True), (3, False)):
        cfg = TraceConfig(max_reflections=order, diffraction=diffraction, strict=True)
        a = trace(scene, tx, rx[:20] if order == 3 else rx, cfg)
        ref = TraceConfig(
            max_reflections=order, diffraction=diffraction, engine="reference", strict=True
        )
        b = trace(scene, tx, rx[:20] if order == 3 else rx, ref)
        _match(a, b)


def test_engines_agree_on_l_corridor_with_pillar():
    region = shapely.union(shapely.box(0, 0, 10, 2), shapely.box(0, 0, 2, 10)).difference(
        shapely.box(0.8, 5.0, 1.2, 5.6)
    )
    scene = scene_from_region(region, SceneConfig())
    rng = np.random.default_rng(7)
    pts = []
    while len(pts) < 40:
        p = rng.uniform(0, 10, 2)
        if region.contains(shapely.Point(p)) and region.boundary.distance(shapely.Point(p)) > 0.05:
            pts.append([*p, rng.uniform(0.3, 2.7)])
    tx = np.array([7.3, 1.1, 1.6])
    # (Order 3 with diffraction anywhere in the chain costs the exhaustive oracle ~25 s here; the
    # diffracted families are compared at order 2, the specular ones at order 3.)
    for order, diffraction in ((3, False), (2, True)):
        cfg = dict(max_reflections=order, diffraction=diffraction, strict=True)
        _match(
            trace(scene, tx, np.array(pts), TraceConfig(**cfg)),
            trace(scene, tx, np.array(pts), TraceConfig(**cfg, engine="reference")),
        )


def test_transmission_through_a_wall_matches_reference():
    # Two rooms separated by a 12 cm wall (two wall faces) with a door gap.
    region = shapely.box(0, 0, 8, 4).difference(shapely.box(3.94, 0.0, 4.06, 3.0))
    scene = scene_from_region(region, SceneConfig())
    tx = np.array([1.5, 1.2, 1.5])
    rx = np.array([[6.5, 1.0, 1.4], [6.0, 2.5, 1.0], [2.0, 3.0, 2.0]])
    off = trace(scene, tx, rx, TraceConfig(max_reflections=1, diffraction=False))
    on = TraceConfig(max_reflections=1, diffraction=False, transmission=True, max_transmissions=1)
    a = trace(scene, tx, rx, on)
    b = trace(scene, tx, rx, TraceConfig(**{**on.to_dict(), "engine": "reference"}))
    _match(a, b)
    los = a.valid[0] & (a.n_interactions[0] == 1) & (a.kinds[0, :, 0] == TRANSMISSION)
    assert los.sum() == 1  # the direct path through the wall, one slab
    assert not (off.valid[0] & (off.n_interactions[0] == 0)).any()
    assert a.valid[0].sum() > off.valid[0].sum()
    assert 0 < abs(a.gain[0][los][0]) < np.linalg.norm(rx[0] - tx) ** -1 * (C / 28e9) / (4 * np.pi)


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000))
def test_strict_invariants_on_procedural_maps(seed):
    fp = procedural_floorplan(f"prop-{seed}")
    scene = build_scene(fp)
    grid = rx_grid(fp).positions
    rng = np.random.default_rng(seed)
    pick = rng.choice(len(grid), size=min(len(grid), 301), replace=False)
    rx = grid[pick[1:]]
    # The TX must be in the free region (~1 % of lattice points sit just behind a wall face).
    from wdtgen.trace.geometry import Geometry

    geom = Geometry.from_scene(scene)
    ok = checks.inside_free_region(geom, grid[:, :2]) & (
        checks.distance_to_walls(geom, grid[:, :2]) > 0.05
    )
    tx = grid[rng.choice(np.flatnonzero(ok))]
    # strict=True raises StrictCheckError on any violation of reflection law / containment.
    p = trace(scene, tx, rx, TraceConfig(max_reflections=3, strict=True))
    assert p.valid.any()
    assert np.isfinite(p.gain[p.valid]).all() and (np.abs(p.gain[p.valid]) > 0).all()
    # Sorted by power, padding at the end.
    pw = np.where(p.valid, np.abs(p.gain.astype(np.complex128)), -1.0)
    # (the sort key is the float64 power before the gain is stored as complex64: ties may swap
    # at the 1e-7 relative level)
    assert (np.diff(pw, axis=1) <= 1e-6 * np.abs(pw[:, :-1])).all()


def test_strict_check_detects_a_broken_path():
    scene, tx, rx = _random_room(4)
    from wdtgen.trace.geometry import Geometry

    geom = Geometry.from_scene(scene)
    # A path TX -> point on wall 0 -> RX that does not obey the law of reflection.
    p_wall = np.r_[geom.a[0] + 0.3 * (geom.b[0] - geom.a[0]), 1.0]
    chain = np.stack([tx, p_wall, rx[0]])[None]
    with pytest.raises(StrictCheckError):
        checks.check_reflection_paths(geom, chain, np.array([[0]]), np.array([[0]]))


def test_bitwise_deterministic_across_block_sizes_and_threads():
    import numba

    fp = procedural_floorplan("synth-A")
    scene = build_scene(fp)
    grid = rx_grid(fp).positions[::5]
    tx = grid[len(grid) // 2]
    a = trace(scene, tx, grid, TraceConfig(rx_block_size=1024))
    old = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        b = trace(scene, tx, grid, TraceConfig(rx_block_size=37))
    finally:
        numba.set_num_threads(old)
    for name in (
        "gain",
        "delay_s",
        "aoa_az_deg",
        "aod_el_deg",
        "kinds",
        "points",
        "valid",
        "link_state",
        "strongest_n_interactions",
        "n_interactions",
    ):
        x, y = getattr(a, name), getattr(b, name)
        assert x.tobytes() == y.tobytes(), name


def test_paths_contract_shapes_and_padding():
    scene, tx, rx = _random_room(5)
    cfg = TraceConfig(max_reflections=2, max_paths=7)
    p = trace(scene, tx, rx, cfg)
    n = len(rx)
    assert p.gain.shape == (n, 7) and p.gain.dtype == np.complex64
    assert p.kinds.shape == (n, 7, cfg.max_depth) and p.points.shape == (n, 7, cfg.max_depth, 3)
    assert p.aoa_az_deg.dtype == np.float32 and p.points.dtype == np.float32
    assert np.isnan(p.delay_s[~p.valid]).all() and (p.n_interactions[~p.valid] == -1).all()
    assert (p.kinds[p.valid][:, :, None] == -1).any() or cfg.max_depth == 2
    k = p.n_interactions[p.valid]
    kinds = p.kinds[p.valid]
    assert ((kinds >= 0).sum(axis=1) == k).all()
    assert ((p.aoa_az_deg[p.valid] > -180) & (p.aoa_az_deg[p.valid] <= 180)).all()
    empty = trace(scene, tx, np.zeros((0, 3)), cfg)
    assert empty.gain.shape == (0, 7)


def test_tracer_reuse_and_stats():
    scene, tx, rx = _random_room(6)
    tr = Tracer(scene, TraceConfig(max_reflections=2))
    a = tr.trace(tx, rx)
    assert tr.stats["embree_rays"] > tr.stats["embree_rays_discovery"] > 0
    # The same TX again, in two receiver slices: discovery is reused, results identical.
    b1, b2 = tr.trace(tx, rx[:17]), tr.trace(tx, rx[17:])
    assert tr.stats["embree_rays_discovery"] == 0
    assert a.gain.tobytes() == np.concatenate([b1.gain, b2.gain]).tobytes()
    assert a.link_state.tobytes() == np.concatenate([b1.link_state, b2.link_state]).tobytes()
    fresh = Tracer(scene, TraceConfig(max_reflections=2)).trace(rx[3], tx[None])
    assert tr.trace(rx[3], tx[None]).gain.tobytes() == fresh.gain.tobytes()


@pytest.mark.parametrize(
    "kwargs",
    [
        {"max_reflections": 7},
        {"max_reflections": -1},
        {"max_paths": 0},
        {"engine": "optix"},
        {"diffraction": 1},
        {"n_discovery_rays": 10},
        {"outage_threshold_db": 5.0},
        {"max_transmissions": 0},
        {"rx_block_size": 0},
        {"max_reflections": 2.0},
    ],
)
def test_config_validation(kwargs):
    with pytest.raises(ConfigError):
        TraceConfig(**kwargs)


def test_config_to_dict_round_trip():
    cfg = TraceConfig(max_reflections=4, diffraction=False, strict=True)
    assert TraceConfig(**cfg.to_dict()) == cfg


def test_input_validation():
    scene, tx, rx = _random_room(8)
    with pytest.raises(ConfigError, match="between the floor"):
        trace(scene, tx, np.array([[1.0, 1.0, 3.5]]))
    with pytest.raises(ConfigError, match="tx_position"):
        trace(scene, [1.0, 2.0], rx)
    with pytest.raises(ConfigError, match="rx_positions"):
        trace(scene, tx, rx[:, :2])


@pytest.mark.parametrize("threshold_db", [-200.0, -100.0])
def test_link_states_use_every_path_not_only_the_kept_ones(threshold_db):
    from wdtgen.trace import link_states

    fp = procedural_floorplan("synth-B")
    scene = build_scene(fp)
    grid = rx_grid(fp).positions[::7]
    tx = grid[len(grid) // 3] + np.array([0.01, 0.01, 0.0])
    full = trace(scene, tx, grid, TraceConfig(max_paths=5000, outage_threshold_db=threshold_db))
    assert full.valid.sum(axis=1).max() < 5000  # nothing truncated
    state, strongest = link_states(full.gain_db, full.n_interactions, full.valid, threshold_db)
    np.testing.assert_array_equal(full.link_state, state)
    one = trace(scene, tx, grid, TraceConfig(max_paths=1, outage_threshold_db=threshold_db))
    np.testing.assert_array_equal(one.link_state, state)
    np.testing.assert_array_equal(one.strongest_n_interactions, strongest)
    assert len(set(state.tolist())) >= 3


@pytest.mark.parametrize("seed", [2, 3])
def test_engines_agree_with_transmission_through_pillars(seed):
    scene, tx, rx = _random_room(seed)
    cfg = dict(max_reflections=2, diffraction=False, transmission=True, max_transmissions=2)
    a = trace(scene, tx, rx[:25], TraceConfig(**cfg, strict=True))
    b = trace(scene, tx, rx[:25], TraceConfig(**cfg, engine="reference", strict=True))
    _match(a, b)
    assert (a.kinds == TRANSMISSION).sum(axis=2).max() >= 1
