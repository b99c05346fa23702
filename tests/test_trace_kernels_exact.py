"""The tracer's fast paths against the plain NumPy code they replace (bitwise)."""

from __future__ import annotations

import numpy as np
import pytest

from wdtgen.floorplan import procedural_floorplan, rx_grid
from wdtgen.scene.build import build_scene
from wdtgen.trace import TraceConfig, Tracer, discovery, engine
from wdtgen.trace.image2d import images, solve, solve_sources
from wdtgen.trace.wedges import edge_sector


@pytest.fixture(scope="module")
def tracer():
    return Tracer(build_scene(procedural_floorplan("synth-A")), TraceConfig())


@pytest.mark.parametrize("max_order", [1, 3, 4])
def test_shoot_without_transmissions_matches_the_numpy_bounces(tracer, max_order):
    geom, rays = tracer.geometry, tracer.rays
    tx = rx_grid(procedural_floorplan("synth-A")).positions[7, :2]
    az = np.linspace(0.0, 2.0 * np.pi, 3001)
    fast = discovery.shoot(rays, geom, tx, az, max_order)
    n = len(az)
    o = np.broadcast_to(tx, (n, 2)).copy()
    d = np.stack([np.cos(az), np.sin(az)], axis=1)
    ref = discovery._shoot_numpy(rays, geom, o, d, max_order, 0)
    for a, b in zip(fast, ref, strict=True):
        assert a.dtype == b.dtype and a.shape == b.shape
        assert a.tobytes() == b.tobytes()


def test_solve_sources_finds_what_solve_finds_per_sequence(tracer):
    geom = tracer.geometry
    rx = rx_grid(procedural_floorplan("synth-A")).positions[::3, :2]
    e = int(np.argmax(geom.wedge_n))
    origin, sector = edge_sector(geom, e)
    seqs = discovery.discover_sequences(tracer.rays, geom, origin, 2, 512, sector=sector)
    for seq in seqs:
        src = np.broadcast_to(origin, (len(seq), 2))
        img, ok = images(src, seq, geom.a, geom.n)
        seq, img = seq[ok], img[ok]
        s_m, r_m, p_m = solve_sources(seq, img, geom.a, geom.u, geom.n, geom.length, rx)
        for s in range(len(seq)):
            _, r_1, p_1 = solve(seq[s : s + 1], img[s : s + 1], geom.a, geom.u, geom.n,
                                geom.length, rx)  # fmt: skip
            sel = s_m == s
            order = np.argsort(r_m[sel], kind="stable")
            assert np.array_equal(r_m[sel][order], r_1)
            assert p_m[sel][order].tobytes() == p_1.tobytes()


def test_trace_restores_numpy_hugepage_setting(tracer):
    if engine._get_madvise_hugepage is None:
        pytest.skip("NumPy without the madvise switch")
    before = engine._get_madvise_hugepage()
    g = rx_grid(procedural_floorplan("synth-A")).positions
    tracer.trace(g[len(g) // 2], g[:40])
    assert engine._get_madvise_hugepage() == before
