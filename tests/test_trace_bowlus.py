"""The tracer on the real Bowlus map (needs the shared Gibson data; skipped when absent)."""

from __future__ import annotations

import numpy as np
import pytest

from wdtgen.floorplan import rx_grid
from wdtgen.scene.build import build_scene
from wdtgen.trace import OUTAGE, TraceConfig, Tracer


@pytest.fixture(scope="module")
def bowlus_setup(bowlus, shared_data):
    scene = build_scene(bowlus)
    rx = rx_grid(bowlus).positions
    tx = np.loadtxt(shared_data / "Bowlus_tx_pos.csv", delimiter=",", skiprows=1)[:, 1:]
    return scene, rx, tx


def _path_set(p):
    keys = set()
    for i in range(p.n_links):
        v = p.valid[i]
        for d, k in zip(np.round(p.delay_s[i][v] * 3e8, 7), p.n_interactions[i][v], strict=True):
            keys.add((i, float(d), int(k)))
    return keys


def test_discovery_is_complete_against_dense_shooting(bowlus_setup):
    # The default discovery (2^16 rays + bisection) finds every path that 16x more rays find.
    scene, rx, tx = bowlus_setup
    rx = rx[::3]
    base = dict(max_reflections=3, diffraction=False, max_paths=2000)
    a = Tracer(scene, TraceConfig(**base)).trace(tx[1], rx)
    b = Tracer(scene, TraceConfig(**base, n_discovery_rays=1 << 20)).trace(tx[1], rx)
    assert a.valid.sum() > 10_000
    assert _path_set(a) == _path_set(b)


def test_bowlus_full_grid_and_strict_subsample(bowlus_setup):
    scene, rx, tx = bowlus_setup
    tr = Tracer(scene, TraceConfig(max_reflections=3, diffraction=True))
    p = tr.trace(tx[0], rx)
    assert p.n_links == len(rx) > 4000
    # Strict invariants on a subsample (the checks are brute force).
    Tracer(scene, TraceConfig(max_reflections=3, strict=True)).trace(tx[0], rx[::9])
    assert p.valid.sum(axis=1).max() <= 250
    # Most of the grid is reached; diffraction makes first-order NLOS the common state here.
    assert (p.link_state != OUTAGE).mean() > 0.8
    assert tr.stats["embree_rays"] > 1e5


def test_reciprocity_on_random_bowlus_pairs(bowlus_setup):
    # Discovery runs from whichever end is the TX: both directions must find the same paths.
    from wdtgen.trace import checks
    from wdtgen.trace.geometry import Geometry

    scene, rx, _ = bowlus_setup
    geom = Geometry.from_scene(scene)
    ok = np.flatnonzero(
        checks.inside_free_region(geom, rx[:, :2])
        & (checks.distance_to_walls(geom, rx[:, :2]) > 0.05)
    )
    rng = np.random.default_rng(0)
    tr = Tracer(scene, TraceConfig(max_reflections=3, max_paths=5000))
    n_paths = 0
    for _ in range(12):
        a, b = rx[rng.choice(ok, 2, replace=False)]
        p, q = tr.trace(a, b[None]), tr.trace(b, a[None])
        da = np.sort(np.round(p.delay_s[0][p.valid[0]] * 3e8, 6))
        db = np.sort(np.round(q.delay_s[0][q.valid[0]] * 3e8, 6))
        np.testing.assert_array_equal(da, db)
        ta = np.where(p.valid[0], p.gain[0].astype(np.complex128), 0).sum()
        tb = np.where(q.valid[0], q.gain[0].astype(np.complex128), 0).sum()
        assert abs(ta - tb) <= 1e-6 * abs(ta)
        n_paths += len(da)
    assert n_paths > 500
