"""Ray casting, fast-marching planning, replanning, local controller, long-term goals."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("skfmm")

from wdtgen.nav.grid import DenseRayCaster, geodesic_distance, ray_cast_reference  # noqa: E402
from wdtgen.nav.planning import (  # noqa: E402
    GridPlanner,
    Navigator,
    PlannerConfig,
    frontier_cells,
    local_action,
    long_term_goal,
)
from wdtgen.nav.sim import FORWARD, TURN_LEFT, TURN_RIGHT  # noqa: E402


def _room():
    """A 4 m x 3 m room (5 cm cells) with an interior wall and a door, origin (0, 0)."""
    free = np.zeros((62, 82), bool)
    free[1:61, 1:81] = True
    free[1:61, 40:43] = False
    free[45:55, 40:43] = True  # door
    return free, 0.05, (0.0, 0.0)


def test_ray_cast_matches_dense_reference():
    free, res, origin = _room()
    rng = np.random.default_rng(0)
    r, c = np.nonzero(free)
    k = rng.integers(0, len(r), 400)
    xy = np.stack([c[k] * res, -r[k] * res], axis=1)
    ang = rng.uniform(-np.pi, np.pi, 400)
    fast = DenseRayCaster(free, res, origin, 3.0)(xy, ang)
    ref = ray_cast_reference(free, res, origin, xy, ang, 3.0)
    assert np.abs(fast - ref).max() <= 1.0 * res + 1e-9
    # a ray along +x from (0.5, -0.5) hits the interior wall at x = 1.975 m (cell 40 edge)
    d = DenseRayCaster(free, res, origin, 3.0)(np.array([[0.5, -0.5]]), np.array([0.0]))
    assert abs(d[0] - 1.475) <= 0.5 * res


def test_geodesic_distance_goes_through_the_door():
    free, res, _ = _room()
    goal = np.zeros_like(free)
    goal[10, 70] = True  # right room, top
    d = geodesic_distance(free, goal, res)
    a = (10, 10)  # left room, top: straight line blocked by the wall
    straight = np.hypot(0, 60) * res
    assert d[a] > straight + 1.0  # detour through the door (rows 45..55)
    assert np.isinf(d[~free]).all()


def _coarse(free_fine):
    """25 cm occupancy of the room (a cell is an obstacle when any fine cell is)."""
    h, w = free_fine.shape[0] // 5, free_fine.shape[1] // 5
    blocks = free_fine[: h * 5, : w * 5].reshape(h, 5, w, 5)
    return ~blocks.all(axis=(1, 3))


def test_planner_treats_unknown_as_free_and_replans():
    res, origin = 0.25, (0.0, 0.0)
    shape = (20, 20)
    nav = Navigator(shape, res, origin, PlannerConfig(inflation_m=0.0))
    logodds = np.zeros(shape, np.float32)  # nothing explored: everything unknown
    pose = np.array([0.5 * 1, -2.5, 0.0])  # cell (10, 2)
    nav.set_goal(np.array([4.5, -2.5]))  # cell (10, 18)
    a = nav.act(pose, logodds)
    assert a == FORWARD  # straight through unknown space
    assert nav.n_plans == 1
    path_cells = set(np.divmod(nav.last_path, shape[1])[1].tolist())
    assert {5, 10, 15} <= path_cells
    # a wall appears across the straight line (with a gap at the bottom) -> replan around it
    logodds[2:15, 10] = 3.0
    nav.act(pose, logodds)
    assert nav.n_plans == 2
    rows, cols = np.divmod(nav.last_path, shape[1])
    assert not (logodds.ravel()[nav.last_path] > 0).any()
    assert rows[cols == 10].min() >= 15  # goes through the gap
    # a new obstacle off the path does not trigger a replan
    logodds[0, 0] = 3.0
    nav.act(pose, logodds)
    assert nav.n_plans == 2


def test_navigator_reaches_goal_in_mapped_room():
    free, fres, _ = _room()
    obst = _coarse(free)
    logodds = np.where(obst, 3.0, -3.0).astype(np.float32)
    nav = Navigator(obst.shape, 0.25, (0.0, 0.0), PlannerConfig())
    pose = np.array([0.75, -0.75, 0.0])
    goal = np.array([3.5, -0.75])
    nav.set_goal(goal)
    lowest = pose[1]
    for _ in range(300):
        a = nav.act(pose, logodds)
        if a is None:
            break
        if a == FORWARD:
            pose[:2] += 0.25 * np.array([np.cos(pose[2]), np.sin(pose[2])])
        else:
            pose[2] += np.radians(10) * (1 if a == TURN_LEFT else -1)
        r, c = int(round(-pose[1] / fres)), int(round(pose[0] / fres))
        assert free[r, c], "the planned motion must stay on free floor"
        lowest = min(lowest, pose[1])
    assert np.hypot(*(pose[:2] - goal)) <= PlannerConfig().goal_tolerance_m
    assert lowest < -2.0  # it went down to the door (y in [-2.75, -2.25])


def test_local_controller_dead_band():
    pose = np.array([0.0, 0.0, 0.0])
    assert local_action(pose, np.array([1.0, np.tan(np.radians(14))])) == FORWARD
    assert local_action(pose, np.array([1.0, np.tan(np.radians(20))])) == TURN_LEFT
    assert local_action(pose, np.array([1.0, -np.tan(np.radians(20))])) == TURN_RIGHT
    assert local_action(pose, np.array([-1.0, -0.01])) == TURN_RIGHT


def test_long_term_goal_stops_before_obstacles():
    passable = np.ones((20, 20), bool)
    passable[:, 12] = False
    g = long_term_goal(passable, 0.25, (0.0, 0.0), np.array([1.0, -2.5]), 0.0, 7.5)
    assert 2.5 <= g[0] < 12 * 0.25 - 0.1 and g[1] == pytest.approx(-2.5)
    g = long_term_goal(passable, 0.25, (0.0, 0.0), np.array([1.0, -2.5]), np.pi / 2, 2.5)
    assert g[1] == pytest.approx(0.0 + 0.125, abs=0.13)  # clipped at the map's top edge


def test_frontier_cells():
    explored = np.zeros((5, 5), bool)
    explored[:, :3] = True
    free_known = explored.copy()
    f = frontier_cells(explored, free_known)
    assert f[:, 2].all() and not f[:, :2].any()


def test_grid_planner_entry_cell_off_reachable_set():
    passable = np.ones((10, 10), bool)
    passable[4:6, 4:6] = False
    p = GridPlanner((10, 10), 1.0, (0.0, 0.0))
    goal = np.zeros_like(passable)
    goal[0, 0] = True
    p.plan(passable, goal)
    assert np.isfinite(p.distance(np.array([4.0, -4.0])))  # inside the block: nearest entry
    stg, path = p.short_term_goal(np.array([9.0, -9.0, 0.0]), 0.25, 3.0)
    assert stg is not None and np.hypot(*(stg - [9.0, -9.0])) <= 0.25 + 1e-9
