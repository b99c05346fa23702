"""Ray casting, grid search, goal placement, replanning, the local controller, recovery."""

from __future__ import annotations

import heapq

import numpy as np
import pytest

pytest.importorskip("skfmm")

from wdtgen.lattice import Lattice  # noqa: E402
from wdtgen.nav.astar import AStar  # noqa: E402
from wdtgen.nav.goals import frontier_cells, heading_goal, local_action  # noqa: E402
from wdtgen.nav.grid import DenseRayCaster, geodesic_distance, ray_cast_reference  # noqa: E402
from wdtgen.nav.inflation import inflate, nearest_passable  # noqa: E402
from wdtgen.nav.planner_config import PlannerConfig  # noqa: E402
from wdtgen.nav.planning import Navigator  # noqa: E402
from wdtgen.nav.sim_config import FORWARD, TURN_LEFT, TURN_RIGHT  # noqa: E402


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
    assert d[a] > np.hypot(0, 60) * res + 1.0  # detour through the door (rows 45..55)
    assert np.isinf(d[~free]).all()


def _dijkstra_reference(passable, start):
    """Plain 8-connected Dijkstra (octile costs, no diagonal squeeze) from ``start``."""
    H, W = passable.shape
    dist = np.full(H * W, np.inf)
    dist[start] = 0.0
    heap = [(0.0, start)]
    while heap:
        d, cur = heapq.heappop(heap)
        if d > dist[cur]:
            continue
        r, c = divmod(cur, W)
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                rr, cc = r + dr, c + dc
                if (dr, dc) == (0, 0) or not (0 <= rr < H and 0 <= cc < W):
                    continue
                if not passable[rr, cc]:
                    continue
                if dr and dc and not passable[r, cc] and not passable[rr, c]:
                    continue
                nd = d + (np.sqrt(2.0) if dr and dc else 1.0)
                if nd < dist[rr * W + cc] - 1e-12:
                    dist[rr * W + cc] = nd
                    heapq.heappush(heap, (nd, rr * W + cc))
    return dist


def test_astar_finds_the_shortest_path_of_the_reference():
    rng = np.random.default_rng(3)
    search = AStar((30, 40))
    for _ in range(20):
        passable = rng.random((30, 40)) > 0.3
        start, goal = 0, 30 * 40 - 1
        passable.flat[[start, goal]] = True
        ref = _dijkstra_reference(passable, start)
        path, cost = search.search(passable, start, goal)
        if np.isfinite(ref[goal]):
            assert path[0] == start and path[-1] == goal
            assert cost == pytest.approx(ref[goal])
            steps = np.abs(np.diff(np.stack(np.divmod(path, 40)), axis=1)).max(axis=0)
            assert (steps == 1).all() and passable.flat[path].all()
        else:  # unreachable: the reachable cell nearest the goal instead
            reach = np.flatnonzero(np.isfinite(ref))
            rr, cc = np.divmod(reach, 40)
            best = ((rr - 29) ** 2 + (cc - 39) ** 2).min()
            er, ec = divmod(int(path[-1]), 40)
            assert (er - 29) ** 2 + (ec - 39) ** 2 == best


def test_inflation_equals_a_disk_dilation():
    from scipy.ndimage import binary_dilation

    from wdtgen.nav.inflation import disk_offsets

    rng = np.random.default_rng(0)
    obst = rng.random((50, 60)) < 0.02
    for radius in (1.0, 2.0, 3.5):
        dr, dc = disk_offsets(radius)
        k = int(radius)
        st = np.zeros((2 * k + 1,) * 2, bool)
        st[dr + k, dc + k] = True
        np.testing.assert_array_equal(inflate(obst, radius), binary_dilation(obst, st))


def test_nearest_passable_cell():
    passable = np.zeros((20, 20), bool)
    passable[15, 3] = True
    passable[2, 17] = True
    assert nearest_passable(passable, 10 * 20 + 5, 20) == 15 * 20 + 3
    assert nearest_passable(np.zeros((5, 5), bool), 12, 5) == -1


def _navigator(free=None, inflation=0.0, **cfg):
    free = _room()[0] if free is None else free
    lat = Lattice(free.shape, 0.05, (0.0, 0.0))
    return Navigator(lat, PlannerConfig(**cfg), inflation), lat


def _logodds(known_free, known_obstacle):
    lo = np.zeros(known_free.shape, np.float32)
    lo[known_free] = -2.0
    lo[known_obstacle] = 2.0
    return lo


def test_planner_treats_unknown_as_free_and_replans():
    free = _room()[0]
    nav, lat = _navigator(retract_goal=False)
    pose = np.array([0.5, -0.5, 0.0])
    lo = np.zeros(free.shape, np.float32)  # nothing explored: everything unknown
    nav.set_goal(np.array([3.5, -0.5]), pose, lo)
    straight = nav.path_xy
    assert np.abs(straight[:, 1] + 0.5).max() < 0.06  # straight through the unknown wall
    # the wall is mapped: the plan routes through the door (y = -2.25 .. -2.7)
    lo = _logodds(np.zeros_like(free), ~free)
    a = nav.act(pose, lo)
    assert a is not None and nav.path_xy[:, 1].min() < -2.2


def test_goal_retracts_in_front_of_a_wall_mapped_on_the_heading_ray():
    free = _room()[0]
    nav, lat = _navigator()
    pose = np.array([0.5, -0.5, 0.0])
    lo = np.zeros(free.shape, np.float32)  # nothing explored: the goal goes the full 7.5 m
    goal = nav.set_goal(heading_goal(lat, pose[:2], 0.0, 7.5), pose, lo)
    assert goal[0] > 3.5
    # the interior wall is mapped: the goal comes back onto the ray in front of it instead of
    # being reached round it through the door and the unexplored room
    lo = _logodds(np.zeros_like(free), ~free)
    a = nav.act(pose, lo)
    assert a == FORWARD
    assert 1.5 < nav.goal[0] < 2.0 and abs(nav.goal[1] + 0.5) < 0.06
    assert nav.path_xy[:, 1].min() > -0.6


def test_goal_placement_goes_as_far_as_the_heading_allows():
    free, res, _ = _room()
    left = free.copy()
    left[:, 40:] = False  # the robot has seen the left room and the wall, not the right room
    known = _logodds(left, ~free & (np.arange(82) <= 42)[None, :])
    nav, lat = _navigator()
    pose = np.array([0.5, -0.5, 0.0])
    # 7.5 m east: the interior wall (x = 2.0) is mapped and nothing beyond it was seen: the goal
    # stops in front of it, on the ray
    goal = nav.set_goal(heading_goal(lat, pose[:2], 0.0, 7.5), pose, known)
    assert 1.5 < goal[0] < 2.0 and abs(goal[1] + 0.5) < 0.06
    # a target on the ray is driven through, not around: the path stays on the ray
    assert np.abs(nav.path_xy[:, 1] + 0.5).max() < 0.06
    # right in front of the wall, the same heading: no ray point 1 m out -> the goal stays at
    # the full distance, moved off the wall into reach: through the door into the other room
    near = np.array([1.8, -0.5, 0.0])
    goal = nav.set_goal(heading_goal(lat, near[:2], 0.0, 7.5), near, known)
    assert goal[0] > 2.2 and nav.path_xy[:, 1].min() < -2.2
    assert np.hypot(*(goal - near[:2])) > 1.0  # never collapses onto the robot


def test_goal_in_an_enclosed_pocket_moves_to_reach():
    free = np.zeros((60, 60), bool)
    free[1:59, 1:59] = True
    walls = np.zeros_like(free)
    walls[20:41, 20] = walls[20:41, 40] = walls[20, 20:41] = walls[40, 20:41] = True  # a box
    nav, lat = _navigator(free)
    lo = _logodds(np.zeros_like(free), walls | ~free)
    pose = np.array([0.3, -0.3, 0.0])
    goal = nav.set_goal(lat.centre(30, 30), pose, lo)  # inside the closed box
    r, c = lat.cell(goal)
    assert not (20 < r < 40 and 20 < c < 40)  # outside the box, next to it
    assert min(abs(r - 20), abs(r - 40), abs(c - 20), abs(c - 40)) <= 2
    assert nav.path.size > 1


def test_navigator_drives_a_real_robot_through_a_door():
    """The 0.10 m robot, noise on, a 0.8 m door between two rooms: reached every time."""
    from wdtgen.nav import HierarchicalNav, NavConfig
    from wdtgen.testing.navfield import room_scene

    sc = room_scene(size_m=(6.0, 4.0), targets_xy=((5.0, 1.0),), start_xy=(1.0, 3.0))
    free = sc.free.copy()
    c = int(round(3.0 / 0.05))
    free[:, c - 1 : c + 2] = False
    free[int(round(1.0 / 0.05)) : int(round(1.8 / 0.05)), c - 1 : c + 2] = True  # the door
    import dataclasses

    sc = dataclasses.replace(sc, free=free, category=None)
    nav = HierarchicalNav(sc, NavConfig(max_actions=600), batch=4)
    nav.reset(np.zeros(4, int), np.arange(4))
    target = sc.tx_position[0, :2]
    while not nav.done.all():
        decisions = {}
        for b, r in enumerate(nav.robots):
            if not r.executing and not r.done:
                d = target - nav.sim.est_pose[b, :2]
                decisions[b] = (float(np.arctan2(d[1], d[0])), 2)
        nav.step(decisions)
    assert nav.sim.success().all()


def test_wedged_robot_backs_out_away_from_the_wall():
    free = np.zeros((60, 60), bool)
    free[1:59, 1:59] = True
    nav, lat = _navigator(free)
    lo = _logodds(free, ~free)
    pose = np.array([1.5, -0.1, np.pi / 2])  # facing the top wall, 5 cm from it
    nav.set_goal(np.array([1.5, 2.0]), pose, lo)  # a goal beyond the wall (off the map)
    a = nav.act(pose, lo, collided=True, moved_m=0.0)
    assert nav.n_escapes == 1 and nav.collision_map.any()
    heading = nav.escape_heading(pose, nav.obstacles(lo))
    assert abs(np.angle(np.exp(1j * (heading + np.pi / 2)))) < np.radians(30)  # away: south
    assert a in (TURN_LEFT, TURN_RIGHT)  # it turns round before stepping


def test_local_controller_dead_band():
    pose = np.array([0.0, 0.0, 0.0])
    assert local_action(pose, np.array([1.0, 0.1]), 15) == FORWARD
    assert local_action(pose, np.array([1.0, 1.0]), 15) == TURN_LEFT
    assert local_action(pose, np.array([1.0, -1.0]), 15) == TURN_RIGHT


def test_frontier_cells():
    explored = np.zeros((5, 5), bool)
    explored[1:4, 1:4] = True
    free_known = explored.copy()
    f = frontier_cells(explored, free_known)
    assert f[1, 1] and f[1, 2] and not f[2, 2]
