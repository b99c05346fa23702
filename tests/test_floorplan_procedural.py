"""Procedural houses: deterministic by name, connected, area in range, closed walls."""

from __future__ import annotations

import numpy as np
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.ndimage import label

from wdtgen.floorplan import CATALOGUE, free_region, procedural_floorplan
from wdtgen.floorplan.procedural import AREA_RANGE_M2
from wdtgen.floorplan.walls import walls_from_region

names = st.text(alphabet="abcdefghijklmnopqrstuvwxyz0123456789-", min_size=1, max_size=12)


def ray_crossings(
    origins: np.ndarray, dirs: np.ndarray, a: np.ndarray, b: np.ndarray
) -> np.ndarray:
    """(N,) number of wall segments [a, b] each 2D ray crosses (vectorised over rays x walls)."""
    d = b - a  # (W, 2)
    o = origins[:, None, :] - a[None]  # (N, W, 2)
    den = dirs[:, None, 0] * d[None, :, 1] - dirs[:, None, 1] * d[None, :, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (o[..., 1] * d[None, :, 0] - o[..., 0] * d[None, :, 1]) / den  # along the ray
        u = (o[..., 1] * dirs[:, None, 0] - o[..., 0] * dirs[:, None, 1]) / den  # along the wall
    hit = (np.abs(den) > 1e-12) & (t > 0) & (u >= 0) & (u < 1)
    return hit.sum(axis=1)


def test_catalogue_is_the_study_protocol():
    assert len(CATALOGUE) == 22 and CATALOGUE[0] == "synth-A" and CATALOGUE[20] == "synth-U"


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(names)
def test_procedural_properties(name):
    a = procedural_floorplan(name)
    b = procedural_floorplan(name)
    np.testing.assert_array_equal(a.grid, b.grid)  # deterministic by name
    assert a.sha256 == b.sha256
    assert AREA_RANGE_M2[0] <= a.free_area_m2 <= AREA_RANGE_M2[1]
    assert label(a.free)[1] == 1  # one connected free region (4-connectivity)
    # Closed walls: every ray from a free point crosses the boundary an odd number of times.
    region = free_region(a)
    walls = walls_from_region(region)
    rng = np.random.default_rng(0)
    rows, cols = np.nonzero(a.free)
    pick = rng.choice(len(rows), 300)
    origins = a.cell_to_world(rows[pick], cols[pick])
    origins = origins[shapely.contains_xy(region, origins[:, 0], origins[:, 1])]
    assert len(origins) > 250  # the simplified walls keep almost all free cells inside
    ang = rng.uniform(0, 2 * np.pi, len(origins))
    dirs = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    crossings = ray_crossings(origins, dirs, walls.start, walls.end)
    assert (crossings % 2 == 1).all()  # no ray leaves the building through a gap


def test_catalogue_has_varied_layouts():
    maps = [procedural_floorplan(n) for n in CATALOGUE]
    assert len({m.grid.tobytes() for m in maps}) == len(CATALOGUE)
    areas = [m.free_area_m2 for m in maps]
    assert np.std(areas) > 5
    assert min(areas) >= 30 and max(areas) <= 110


def test_different_names_differ():
    assert procedural_floorplan("synth-A").shape != procedural_floorplan(
        "synth-B"
    ).shape or not np.array_equal(
        procedural_floorplan("synth-A").grid, procedural_floorplan("synth-B").grid
    )


def test_regression_narrow_split_has_no_door_crash():
    """'prop-236' once drew a door wider than its wall (ValueError in rng.uniform)."""
    fp = procedural_floorplan("prop-236")
    assert AREA_RANGE_M2[0] <= fp.free_area_m2 <= AREA_RANGE_M2[1]
