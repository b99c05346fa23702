"""Planning on the estimated map: fast marching, short-term goals, local controller, frontiers.

The planner (after Active Neural SLAM) works on a 2D passability grid:

1. obstacles = estimated obstacle probability > ``obstacle_threshold`` (unexplored cells count as
   free) plus cells where the robot collided, inflated by the robot radius;
2. fast marching (scikit-fmm) gives the geodesic distance to the long-term goal; a descent table
   (8-neighbour steepest descent) turns it into a cell path from any cell;
3. the path is string-pulled (the farthest path cell in straight-line view on the passability
   grid within ``lookahead_m``), and the short-term goal lies ``stg_distance_m`` (0.25 m) along it;
4. the local controller turns (10 deg actions) until the short-term goal is within
   ``turn_tolerance_deg`` (15 deg) of the heading, then steps forward.

The plan is kept while it stays valid and recomputed when the goal changes, when a newly mapped
obstacle blocks the remaining path, or after a collision.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from scipy.ndimage import binary_dilation, distance_transform_edt

from ..errors import ConfigError
from .grid import descent_table, geodesic_distance, line_of_sight
from .sim import FORWARD, TURN_LEFT, TURN_RIGHT, wrap_angle


@dataclass(frozen=True)
class PlannerConfig:
    """Hierarchical planning settings (lengths [m], angles [deg]).

    global_interval        H_l: local steps between global-policy calls (50)
    ltg_near_m / ltg_far_m long-term goal distance along the global heading when the link-state
                           estimate is LOS / first-order NLOS (2.5 m) or higher-order NLOS (7.5 m)
    stg_distance_m         short-term goal distance along the path (0.25 m)
    turn_tolerance_deg     local controller dead band (15 deg)
    obstacle_threshold     obstacle probability above which a mapped cell blocks (0.5)
    inflation_m            obstacle inflation (0.2 m, about the robot radius)
    goal_tolerance_m       the long-term goal counts as reached within this distance (0.3 m)
    lookahead_m            string-pulling horizon along the path (3 m)
    """

    global_interval: int = 50
    ltg_near_m: float = 2.5
    ltg_far_m: float = 7.5
    stg_distance_m: float = 0.25
    turn_tolerance_deg: float = 15.0
    obstacle_threshold: float = 0.5
    inflation_m: float = 0.2
    goal_tolerance_m: float = 0.3
    lookahead_m: float = 3.0

    def __post_init__(self) -> None:
        if not (isinstance(self.global_interval, int) and self.global_interval >= 1):
            raise ConfigError(
                f"global_interval must be an integer >= 1, got {self.global_interval!r}"
            )
        for name in (
            "ltg_near_m",
            "ltg_far_m",
            "stg_distance_m",
            "turn_tolerance_deg",
            "goal_tolerance_m",
            "lookahead_m",
        ):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and v > 0):
                raise ConfigError(f"planner config: {name} must be > 0, got {v!r}")
        if not 0.0 < self.obstacle_threshold < 1.0:
            raise ConfigError(
                f"obstacle_threshold must be in (0, 1), got {self.obstacle_threshold}"
            )
        if self.inflation_m < 0:
            raise ConfigError(f"inflation_m must be >= 0, got {self.inflation_m}")

    def to_dict(self) -> dict:
        return asdict(self)


#: The documented defaults.
DEFAULT_PLANNER = PlannerConfig()


def local_action(pose: np.ndarray, stg_xy: np.ndarray, tolerance_deg: float = 15.0) -> int:
    """Turn toward ``stg_xy`` until it is within ``tolerance_deg`` of the heading, then forward."""
    d = np.arctan2(stg_xy[1] - pose[1], stg_xy[0] - pose[0])
    delta = float(wrap_angle(d - pose[2]))
    if abs(delta) <= np.radians(tolerance_deg):
        return FORWARD
    return TURN_LEFT if delta > 0 else TURN_RIGHT


def disk(radius_cells: int) -> np.ndarray:
    r = int(radius_cells)
    y, x = np.mgrid[-r : r + 1, -r : r + 1]
    return x * x + y * y <= r * r + 1e-9


class GridPlanner:
    """Fast-marching planner on a grid with the floorplan cell convention.

    ``plan(passable, goal)`` computes the distance field and descent table; ``short_term_goal``
    walks the descent path from a position and string-pulls it.
    """

    def __init__(
        self, shape: tuple[int, int], resolution_m: float, origin_xy_m: tuple[float, float]
    ):
        self.shape, self.res, self.origin = tuple(shape), float(resolution_m), tuple(origin_xy_m)
        self.dist: np.ndarray | None = None
        self.next: np.ndarray | None = None
        self.passable: np.ndarray | None = None
        self.goal_mask: np.ndarray | None = None

    def cell(self, xy: np.ndarray) -> tuple[int, int]:
        c = int(np.rint((xy[0] - self.origin[0]) / self.res))
        r = int(np.rint((self.origin[1] - xy[1]) / self.res))
        return min(max(r, 0), self.shape[0] - 1), min(max(c, 0), self.shape[1] - 1)

    def centre(self, flat: np.ndarray) -> np.ndarray:
        r, c = np.divmod(np.asarray(flat), self.shape[1])
        return np.stack([self.origin[0] + c * self.res, self.origin[1] - r * self.res], axis=-1)

    def plan(self, passable: np.ndarray, goal_mask: np.ndarray, hard: np.ndarray | None = None):
        """Distance field to ``goal_mask`` through ``passable``; ``hard`` (default passable) is
        the un-inflated free space within which short-term goals may cut corners."""
        self.passable = np.asarray(passable, bool)
        self.hard = self.passable if hard is None else np.asarray(hard, bool) | self.passable
        self.goal_mask = np.asarray(goal_mask, bool) & self.passable
        self.dist = geodesic_distance(self.passable, self.goal_mask, self.res)
        self.next = descent_table(self.dist).ravel()

    def distance(self, xy: np.ndarray) -> float:
        """Geodesic distance [m] from ``xy`` to the goal (via :meth:`entry_cell`), inf if none."""
        if self.dist is None:
            return np.inf
        cell = self.entry_cell(xy)
        return np.inf if cell is None else float(self.dist.flat[cell])

    def entry_cell(self, xy: np.ndarray, radius_cells: int = 3) -> int | None:
        """Flat index of the cell of ``xy``, or when that cell is unreachable (the robot drifted
        into the inflated margin) the nearest reachable cell within ``radius_cells``."""
        r, c = self.cell(xy)
        if np.isfinite(self.dist[r, c]):
            return r * self.shape[1] + c
        H, W = self.shape
        r0, r1 = max(r - radius_cells, 0), min(r + radius_cells + 1, H)
        c0, c1 = max(c - radius_cells, 0), min(c + radius_cells + 1, W)
        win = self.dist[r0:r1, c0:c1]
        rr, cc = np.nonzero(np.isfinite(win))
        if rr.size == 0:
            return None
        k = int(np.argmin((rr + r0 - r) ** 2 + (cc + c0 - c) ** 2))
        return (rr[k] + r0) * W + (cc[k] + c0)

    def path(self, xy: np.ndarray, max_cells: int) -> np.ndarray:
        """Flat cell indices of the descent path from the cell of ``xy`` (excluding it, unless
        the robot is off the reachable set, see :meth:`entry_cell`)."""
        r, c = self.cell(xy)
        cur = self.entry_cell(xy)
        if cur is None:
            return np.zeros(0, np.int64)
        out = [cur] if cur != r * self.shape[1] + c else []
        nxt = self.next
        for _ in range(max_cells):
            n = int(nxt[cur])
            if n == cur:
                break
            out.append(n)
            cur = n
        return np.asarray(out, np.int64)

    def short_term_goal(self, xy: np.ndarray, stg_m: float, lookahead_m: float):
        """(stg (2,), path cells) or (None, path) when no path leads on from ``xy``."""
        path = self.path(xy, max(2, int(np.ceil(lookahead_m / self.res * 1.5))))
        if path.size == 0:
            return None, path
        pts = self.centre(path)
        vis = line_of_sight(self.passable, self.res, self.origin, np.asarray(xy)[:2], pts)
        j = len(vis) if vis.all() else int(np.argmin(vis))
        aim = pts[max(j - 1, 0)]
        if np.hypot(*(aim - xy[:2])) < stg_m:
            # the visible part is shorter than one step (a corner right ahead): aim at the first
            # path cell a step away, so the robot cannot orbit a goal it keeps overshooting
            # (cutting the corner only within the inflation margin: straight view on ``hard``)
            far = np.flatnonzero(np.hypot(pts[:, 0] - xy[0], pts[:, 1] - xy[1]) >= stg_m)[:8]
            ok = line_of_sight(self.hard, self.res, self.origin, np.asarray(xy)[:2], pts[far])
            if ok.any():
                aim = pts[far[int(np.argmax(ok))]]
            elif j == 0:
                aim = pts[0]
        v = aim - xy[:2]
        d = float(np.hypot(*v))
        if d <= stg_m or d < 1e-9:
            return aim, path
        return xy[:2] + v * (stg_m / d), path


class Navigator:
    """Long-term goal -> local actions on one robot's estimated map (see the module docstring).

    ``set_goal(xy)`` takes a long-term goal [m]; ``act(est_pose, logodds, collided)`` returns the
    next action, or ``None`` when the goal is reached or unreachable (the caller then asks the
    global policy again).
    """

    def __init__(self, shape, resolution_m, origin_xy_m, config: PlannerConfig = DEFAULT_PLANNER):
        self.config = config
        self.planner = GridPlanner(shape, resolution_m, origin_xy_m)
        self.collision_map = np.zeros(shape, bool)
        self.goal: np.ndarray | None = None
        self._obstacles: np.ndarray | None = None
        self._need_plan = True
        self._kernel = disk(int(np.ceil(config.inflation_m / resolution_m)))
        self.last_stg: np.ndarray | None = None
        self.last_path = np.zeros(0, np.int64)
        self.n_plans = 0

    def reset(self) -> None:
        self.collision_map[:] = False
        self.goal, self._obstacles, self._need_plan = None, None, True
        self.last_stg, self.last_path, self.n_plans = None, np.zeros(0, np.int64), 0

    def obstacles(self, logodds: np.ndarray) -> np.ndarray:
        """(h, w) bool mapped obstacles (probability > threshold) or collision cells."""
        p = self.config.obstacle_threshold
        return (logodds > np.log(p / (1 - p))) | self.collision_map

    def set_goal(self, goal_xy: np.ndarray) -> None:
        self.goal = np.asarray(goal_xy, np.float64)[:2]
        self._need_plan = True

    def note_collision(self, est_pose: np.ndarray) -> None:
        """Mark the cell just ahead of the robot as an obstacle (the bump sensor) and replan."""
        ahead = est_pose[:2] + 0.3 * np.array([np.cos(est_pose[2]), np.sin(est_pose[2])])
        r, c = self.planner.cell(ahead)
        if (r, c) != self.planner.cell(est_pose[:2]):
            self.collision_map[r, c] = True
        self._need_plan = True

    def _blocks_path(self, changed: np.ndarray) -> bool:
        """A newly mapped obstacle lies within the inflation radius of the remaining path."""
        w = self.planner.shape[1]
        r, c = np.divmod(self.last_path, w)
        kr, kc = np.nonzero(self._kernel)
        k = self._kernel.shape[0] // 2
        rr = np.clip(r[:, None] + (kr - k)[None, :], 0, changed.shape[0] - 1)
        cc = np.clip(c[:, None] + (kc - k)[None, :], 0, w - 1)
        return bool(changed[rr, cc].any())

    def _passable(self, obstacles: np.ndarray, xy: np.ndarray, inflate: bool) -> np.ndarray:
        blocked = binary_dilation(obstacles, self._kernel) if inflate else obstacles.copy()
        r, c = self.planner.cell(xy)
        blocked[max(r - 1, 0) : r + 2, max(c - 1, 0) : c + 2] &= obstacles[
            max(r - 1, 0) : r + 2, max(c - 1, 0) : c + 2
        ]
        blocked[r, c] = False
        return ~blocked

    def _goal_mask(self, passable: np.ndarray) -> np.ndarray:
        r, c = self.planner.cell(self.goal)
        if not passable[r, c]:  # move the goal to the nearest passable cell
            _, (ir, ic) = distance_transform_edt(~passable, return_indices=True)
            r, c = int(ir[r, c]), int(ic[r, c])
        mask = np.zeros(passable.shape, bool)
        mask[r, c] = True
        return mask

    def _replan(self, obstacles: np.ndarray, xy: np.ndarray) -> bool:
        self.n_plans += 1
        for inflate in (True, False):
            passable = self._passable(obstacles, xy, inflate)
            self.planner.plan(passable, self._goal_mask(passable), hard=~obstacles)
            if np.isfinite(self.planner.distance(xy)):
                self._obstacles = obstacles
                self._need_plan = False
                return True
        self._obstacles = obstacles
        self._need_plan = False
        return False

    def act(self, est_pose: np.ndarray, logodds: np.ndarray, collided: bool = False) -> int | None:
        if self.goal is None:
            return None
        cfg = self.config
        xy = est_pose[:2]
        if np.hypot(*(self.goal - xy)) <= cfg.goal_tolerance_m:
            return None
        if collided:
            self.note_collision(est_pose)
        obstacles = self.obstacles(logodds)
        if not self._need_plan and self.last_path.size:
            changed = obstacles & ~self._obstacles
            if changed.any() and self._blocks_path(changed):
                self._need_plan = True
        if self._need_plan and not self._replan(obstacles, xy):
            return None
        stg, path = self.planner.short_term_goal(est_pose, cfg.stg_distance_m, cfg.lookahead_m)
        if stg is None:  # the plan ran out (e.g. map changed under us): replan once
            if not self._replan(obstacles, xy):
                return None
            stg, path = self.planner.short_term_goal(est_pose, cfg.stg_distance_m, cfg.lookahead_m)
            if stg is None:
                return None
        self.last_stg, self.last_path = stg, path
        return local_action(est_pose, stg, cfg.turn_tolerance_deg)


def frontier_cells(explored: np.ndarray, free_known: np.ndarray) -> np.ndarray:
    """(h, w) bool known-free cells 4-adjacent to unexplored cells."""
    unknown = ~explored
    nb = np.zeros_like(unknown)
    nb[1:] |= unknown[:-1]
    nb[:-1] |= unknown[1:]
    nb[:, 1:] |= unknown[:, :-1]
    nb[:, :-1] |= unknown[:, 1:]
    return free_known & nb


def long_term_goal(
    passable: np.ndarray,
    res: float,
    origin: tuple[float, float],
    xy: np.ndarray,
    heading_rad: float,
    distance_m: float,
) -> np.ndarray:
    """The point ``distance_m`` along ``heading_rad`` from ``xy``, cut short before the first
    non-passable cell (and the map edge) on the way. (2,) [m]."""
    step = 0.5 * res
    t = np.arange(step, distance_m + 1e-9, step)
    pts = xy[None, :2] + t[:, None] * np.array([np.cos(heading_rad), np.sin(heading_rad)])
    r = np.rint((origin[1] - pts[:, 1]) / res).astype(np.int64)
    c = np.rint((pts[:, 0] - origin[0]) / res).astype(np.int64)
    H, W = passable.shape
    ok = (r >= 0) & (r < H) & (c >= 0) & (c < W)
    ok[ok] = passable[r[ok], c[ok]]
    if ok.all():
        return pts[-1]
    j = int(np.argmin(ok))
    return pts[j - 1] if j > 0 else np.asarray(xy[:2], np.float64)
