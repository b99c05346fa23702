"""The training-time task geometry: seeded random starts, true link states along a path."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("skfmm")

from wdtgen.errors import ConfigError  # noqa: E402
from wdtgen.pirl.env import TaskGeometry  # noqa: E402
from wdtgen.testing.navfield import room_scene  # noqa: E402


@pytest.fixture(scope="module")
def room():
    return room_scene(size_m=(6.0, 4.0), targets_xy=((5.0, 2.0),), start_xy=(1.0, 2.0))


def test_random_start_is_seeded_free_and_reaches_the_target(room):
    geom = TaskGeometry(room)
    radius = 0.175
    starts = [geom.random_start(0, seed, radius) for seed in range(20)]
    for pose in starts:
        r, c = room.world_to_cell(pose[:2])
        assert room.free[r, c] and room.clearance_m[r, c] >= radius
        assert geom.distance(0, pose[:2]) > 1.0  # beyond 1 m geodesic
        assert -np.pi <= pose[2] <= np.pi
    assert np.array_equal(geom.random_start(0, 7, radius), starts[7])  # same seed, same start
    assert len({tuple(s[:2]) for s in starts}) >= 15  # seeds spread the starts
    with pytest.raises(ConfigError, match="no free start cell"):
        geom.random_start(0, 0, radius_m=5.0)


def test_true_link_states_along_a_path():
    sc = room_scene(
        targets_xy=((5.0, 3.0),), link_state_fn=lambda t, xy: (xy[:, 0] > 3).astype(int)
    )
    geom = TaskGeometry(sc)
    path = np.array([[1.0, 3.0], [2.5, 3.0], [4.0, 3.0]])
    assert geom.link_states(0, path).tolist() == [0, 0, 1]
