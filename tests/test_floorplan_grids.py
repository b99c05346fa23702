"""RX grid and navigation grid: anchoring, spacing, coverage."""

from __future__ import annotations

import numpy as np
import pytest

from wdtgen.errors import ConfigError
from wdtgen.floorplan import Floorplan, RxGridConfig, nav_grid, procedural_floorplan, rx_grid
from wdtgen.floorplan.model import with_border


def test_rx_grid_lattice_and_free():
    fp = procedural_floorplan("demo")
    g = rx_grid(fp)
    assert fp.is_free(g.positions[:, :2]).all()
    np.testing.assert_allclose(g.positions[:, 2], 1.5)
    # world-anchored lattice: x = col * 0.15, y = -row * 0.15
    np.testing.assert_allclose(g.positions[:, 0], g.index[:, 1] * 0.15, atol=1e-12)
    np.testing.assert_allclose(g.positions[:, 1], -g.index[:, 0] * 0.15, atol=1e-12)
    # density: one point per 0.15^2 m^2 of free floor, within a few percent
    assert abs(len(g) * 0.15**2 / fp.free_area_m2 - 1) < 0.05
    # row-major order, unique lattice points
    keys = g.index[:, 0].astype(np.int64) * 100000 + g.index[:, 1]
    assert np.all(np.diff(keys) > 0)


def test_rx_grid_independent_of_crop():
    """Padding the map (shifting the origin by whole cells) keeps the same world points."""
    free = np.zeros((60, 80), bool)
    free[5:50, 7:70] = True
    a = Floorplan(with_border(free))
    b = Floorplan(with_border(np.pad(free, ((3, 0), (7, 0)))), origin_xy_m=(-0.35, 0.15))
    np.testing.assert_allclose(rx_grid(a).positions, rx_grid(b).positions)


def test_bowlus_grid_size(bowlus):
    n = len(rx_grid(bowlus))
    assert 4800 <= n <= 5100


def test_rx_grid_config_validation():
    with pytest.raises(ConfigError, match="spacing"):
        RxGridConfig(spacing_m=0.0)
    with pytest.raises(ConfigError, match="height"):
        RxGridConfig(height_m=-1)


def test_nav_grid():
    fp = procedural_floorplan("synth-C")
    nav = nav_grid(fp)
    assert nav.resolution_m == 0.25
    assert abs(nav.free.sum() * 0.0625 - fp.free_area_m2) / fp.free_area_m2 < 0.1
    # every free nav cell centre is within one nav cell of free floor
    r, c = np.nonzero(nav.free)
    xy = np.stack([nav.origin_xy_m[0] + c * 0.25, nav.origin_xy_m[1] - r * 0.25], axis=1)
    near = np.zeros(len(xy), bool)
    for dx in (-0.1, 0, 0.1):
        for dy in (-0.1, 0, 0.1):
            near |= fp.is_free(xy + [dx, dy])
    assert near.all()


def test_rx_grid_inside_wall_polygons():
    import shapely

    from wdtgen.floorplan import free_region

    fp = procedural_floorplan("synth-D")
    region = free_region(fp)
    full, inside = rx_grid(fp), rx_grid(fp, region=region)
    assert 0 < len(full) - len(inside) < 0.03 * len(full)
    pts = inside.positions
    assert shapely.contains_xy(region, pts[:, 0], pts[:, 1]).all()
