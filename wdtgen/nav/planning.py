"""Planning on the estimated map: long-term goal placement, A* paths, short-term goals, the local
controller and recovery (after Active Neural SLAM's planner).

:class:`Navigator` turns a long-term goal into local actions on one robot's estimated map:

1. passability: mapped obstacles (obstacle probability > ``obstacle_threshold``) plus bump cells
   (where the robot collided), inflated by the planner's inflation radius; **unexplored cells are
   free**; the robot's own cell is always passable;
2. goal placement (:meth:`Navigator.set_goal`, the goal requested at the full distance along
   the policy's heading): the goal is the farthest point of the heading ray, at least
   ``min_progress_m`` out, that a path of at most ``detour_factor`` x its distance +
   ``detour_slack_m`` reaches (the robot goes as far as it can in the chosen direction without a
   long detour; a target on the ray is passed through, not driven around); beyond the first
   mapped obstacle on the ray only cells already seen free qualify (no detour toward a point
   that may lie inside the wall just mapped). When no such point
   exists (a mapped wall right ahead), the goal stays at the full distance and the path routes
   around what is mapped through unknown space: a goal on a blocked cell moves to the nearest
   passable cell; a goal in an enclosed pocket the robot is not in, or in another connected
   component, moves to the nearest cell the robot can reach (:mod:`wdtgen.nav.astar`). The goal
   therefore never collapses onto an obstacle in front of the robot;
3. an A* path (8-connected) to the placed goal; the **short-term goal** is ``stg_distance_m``
   toward the farthest path cell in straight view within ``lookahead_m`` (string pulling);
4. the **local controller** turns (10 deg actions) until the short-term goal is within
   ``turn_tolerance_deg`` of the heading, then steps forward;
5. the plan is kept while valid and recomputed when a newly mapped obstacle comes within the
   inflation radius of the remaining path, when the robot strays more than
   ``replan_deviation_m`` from it, or after a collision;
6. **recovery**: a forward action that did not move the robot (pushing into a wall) marks the
   cell ahead as a bump cell (kept for the episode, so replanning avoids it); the robot then backs
   out: it turns away from the mapped obstacles within ``escape_radius_m`` (the obstacle gradient
   of the estimated map) and steps forward ``escape_steps`` times before replanning. When the
   robot is still wedged at the same spot, the next back-out turns toward where it came from
   (its estimated position ``escape_radius_m`` back along its own track: that way was free a
   moment ago, whatever the map error), then to headings 90, 180, 270 deg from the wedged one.
"""

from __future__ import annotations

import numpy as np

from ..constants import wrap_rad
from ..lattice import Lattice
from .astar import AStar
from .goals import local_action, string_pull
from .inflation import enclosed_region, inflate, nearest_passable, soft_penalty
from .planner_config import PlannerConfig
from .sim_config import FORWARD, TURN_LEFT, TURN_RIGHT
from .visibility import new_obstacle_near


class Navigator:
    """Long-term goal -> local actions on one robot's estimated map (module docstring).

    ``set_goal(goal_xy, est_pose, logodds)`` places and plans; ``act(est_pose, logodds, collided,
    moved_m)`` returns the next action, or ``None`` when the goal is reached.
    """

    def __init__(self, lattice: Lattice, config: PlannerConfig, inflation_m: float):
        self.lattice, self.config = lattice, config
        self.res = lattice.resolution_m
        self.inflation_cells = float(inflation_m) / self.res
        self.search = AStar(lattice.shape)
        self.collision_map = np.zeros(lattice.shape, bool)
        self._inflated = np.zeros(lattice.shape, bool)
        self._logit = float(np.log(config.obstacle_threshold / (1 - config.obstacle_threshold)))
        self.reset()

    def reset(self) -> None:
        self.collision_map[:] = False
        self.requested: np.ndarray | None = None
        self.goal: np.ndarray | None = None
        self.path_xy = np.zeros((0, 2))
        self.path = np.zeros(0, np.int64)
        self.progress = 0
        self._obstacles: np.ndarray | None = None
        self._need_plan = True
        self._ray_end: np.ndarray | None = None
        self.escape: list[int] = []
        self.track: list[np.ndarray] = []
        self._wedged_at: np.ndarray | None = None
        self._attempt = 0
        self.last_stg: np.ndarray | None = None
        self.n_plans = 0
        self.n_escapes = 0

    # --- maps ---------------------------------------------------------------------------------
    def obstacles(self, logodds: np.ndarray) -> np.ndarray:
        """(h, w) bool mapped obstacles (probability > threshold) or bump cells."""
        return (logodds > self._logit) | self.collision_map

    def _passable(self, obstacles: np.ndarray, xy: np.ndarray, inflated: bool) -> np.ndarray:
        """Passable cells for a plan from ``xy``, loaded into the search with its per-cell
        penalty. With ``narrow_penalty`` the inflation zone is not blocked but costs that much
        extra per cell, so a passage narrower than the inflation is still used when every other
        way is much longer; :attr:`_inflated_passable` keeps the hard-inflated cells for string
        pulling. The robot's 3 x 3 neighbourhood is passable unless mapped."""
        cfg = self.config
        inflated_map = inflate(obstacles, self.inflation_cells, self._inflated)
        r, c = (int(v) for v in self.lattice.clipped_cell(xy))
        sl = (slice(max(r - 1, 0), r + 2), slice(max(c - 1, 0), c + 2))
        hard_inflated = inflated_map.copy()
        hard_inflated[sl] &= obstacles[sl]
        hard_inflated[r, c] = False
        self._inflated_passable = ~hard_inflated
        if cfg.soft_weight <= 0:
            zone = inflated_map if inflated else obstacles
            self.search.prepare(obstacles, zone, cfg.narrow_penalty if inflated else 0.0, (r, c))
            return self.search.passable
        soft = cfg.narrow_penalty > 0 and inflated
        blocked = (obstacles if (soft or not inflated) else inflated_map).copy()
        penalty = soft_penalty(
            inflated_map if inflated else obstacles,
            cfg.soft_zone_m / self.res + 1.0,
            cfg.soft_weight,
        )
        if soft:
            penalty[inflated_map & ~obstacles] += cfg.narrow_penalty
        blocked[sl] &= obstacles[sl]
        blocked[r, c] = False
        penalty[sl] = 0.0
        self.search.set_penalty(penalty)
        return ~blocked

    # --- goals and plans ----------------------------------------------------------------------
    def set_goal(
        self, goal_xy: np.ndarray, est_pose: np.ndarray, logodds: np.ndarray
    ) -> np.ndarray:
        """Place a long-term goal requested at ``goal_xy`` (module docstring, step 2), plan to it
        and return the placed goal (2,) [m]."""
        xy = np.asarray(est_pose, np.float64)[:2]
        obstacles = self.obstacles(logodds)
        self.n_plans += 1
        self.escape = []
        on_ray, path, passable = self._along_ray(goal_xy, xy, obstacles, logodds)
        self._ray_end = None
        if on_ray is not None:
            self.requested = on_ray
            self._ray_end = np.asarray(goal_xy, np.float64)[:2].copy()
            self._install(path, passable, obstacles)
            return self.goal
        self.requested = np.asarray(goal_xy, np.float64)[:2].copy()
        self._replan(obstacles, xy)
        return self.goal

    def _along_ray(self, goal_xy, xy, obstacles, logodds, plan: bool = True):
        """(goal (2,) or None, path, passable): the farthest qualifying point of the heading ray
        (module docstring, step 2) and the path to it."""
        cfg, lat = self.config, self.lattice
        goal = np.asarray(goal_xy, np.float64)[:2]
        passable = self._passable(obstacles, xy, True)
        length = float(np.hypot(*(goal - xy)))
        t = np.arange(0.5 * self.res, length + 1e-9, 0.5 * self.res)
        if t.size == 0:
            return None, None, passable
        cells = lat.flat(xy[None] + t[:, None] * ((goal - xy) / length)[None])
        # the first mapped obstacle itself on the ray (grazing an inflated corner is not one)
        on_ray = ~obstacles.ravel()[cells]
        first_block = len(t) if on_ray.all() else int(np.argmin(on_ray))
        ok = np.arange(len(t)) < first_block
        ok |= logodds.ravel()[cells] < -0.1  # seen free
        penalty = self.search.penalty
        self.search.set_penalty(None)  # the detour test measures length, not cost
        k, path = self.search.along_ray(
            passable,
            int(lat.flat(xy)),
            cells,
            t / self.res,
            cfg.detour_factor,
            cfg.detour_slack_m / self.res,
            cfg.min_progress_m / self.res,
            ok,
        )
        self.search.set_penalty(penalty)
        if k < 0 or path.size <= 1:
            return None, None, passable
        if plan:
            path, _ = self.search.search(passable, int(lat.flat(xy)), int(cells[k]))
        return lat.flat_centre(cells[k]), path, passable

    def _place(self, passable: np.ndarray, start: int, requested: np.ndarray) -> int:
        lat = self.lattice
        goal = int(lat.flat(requested))
        max_r = int(np.ceil(max(lat.shape) / 2))
        g = nearest_passable(passable, goal, max_r)
        if g < 0:
            return start
        pocket = enclosed_region(passable, g, limit=max(64, lat.size // 8))
        if pocket is not None and not pocket.flat[start]:
            # the goal lies in an enclosed pocket of mapped obstacles the robot is not in
            g2 = nearest_passable(passable & ~pocket, g, max_r)
            g = g2 if g2 >= 0 else g
        return g

    def _replan(self, obstacles: np.ndarray, xy: np.ndarray) -> None:
        self.n_plans += 1
        lat = self.lattice
        start = int(lat.flat(xy))
        path = np.zeros(0, np.int64)
        for inflated in (True, False):
            passable = self._passable(obstacles, xy, inflated)
            goal = self._place(passable, start, self.requested)
            path, _ = self.search.search(passable, start, goal)
            if path.size > 1 or goal == start:
                break
        if path.size == 0:
            path = np.array([start], np.int64)
        self._install(path, passable, obstacles)

    def _install(self, path: np.ndarray, passable: np.ndarray, obstacles: np.ndarray) -> None:
        self.path = path
        self.path_xy = self.lattice.flat_centre(path)
        self.goal = self.path_xy[-1].copy()
        self.progress = 0
        self._passable_map = self._inflated_passable
        self._hard = ~obstacles
        self._obstacles = obstacles
        self._need_plan = False

    def _path_blocked(self, logodds: np.ndarray) -> bool:
        """A newly mapped obstacle lies within the inflation radius (plus half a cell) of the
        remaining path (checked around the path only, not over the whole map)."""
        rest = self.path[self.progress :]
        if rest.size == 0:
            return False
        radius = int(np.ceil(self.inflation_cells + 0.5)) if self.config.replan_on_inflation else 0
        return new_obstacle_near(
            logodds, self._logit, self.collision_map, self._obstacles, rest, radius
        )

    def _retract(self, xy: np.ndarray, logodds: np.ndarray) -> bool:
        """A newly mapped obstacle blocks the path to a goal placed on the heading ray: place it
        again on the ray from here to the ray's end with the map as it is now (module
        docstring, step 5; ``retract_goal``). True when a goal was placed."""
        if not self.config.retract_goal or self._ray_end is None:
            return False
        obstacles = self.obstacles(logodds)
        on_ray, path, passable = self._along_ray(self._ray_end, xy, obstacles, logodds)
        if on_ray is None:
            return False
        self.n_plans += 1
        self.requested = on_ray
        self._install(path, passable, obstacles)
        return True

    # --- recovery -----------------------------------------------------------------------------
    def note_collision(self, est_pose: np.ndarray) -> None:
        """Mark the cell just ahead of the robot as a bump cell and replan."""
        ahead = est_pose[:2] + (0.5 * self.res + 0.1) * np.array(
            [np.cos(est_pose[2]), np.sin(est_pose[2])]
        )
        r, c = self.lattice.clipped_cell(ahead)
        if (int(r), int(c)) != tuple(int(v) for v in self.lattice.clipped_cell(est_pose[:2])):
            self.collision_map[r, c] = True
        self._need_plan = True

    def escape_heading(
        self, est_pose: np.ndarray, obstacles: np.ndarray, attempt: int = 0
    ) -> float:
        """World heading [rad] of back-out number ``attempt`` at the same spot (module
        docstring, step 6): 0 away from the mapped obstacles (and bump cells) within
        ``escape_radius_m`` (inverse-square weighted; backwards when none is mapped), 1 toward
        the estimated position ``escape_radius_m`` back along the track, then the wedged
        heading + 90, 180, 270 deg."""
        lat, R = self.lattice, self.config.escape_radius_m
        if attempt == 1:
            for p in reversed(self.track):
                d = p - est_pose[:2]
                if np.hypot(*d) >= R:
                    return float(np.arctan2(d[1], d[0]))
        if attempt >= 1:
            return float(wrap_rad(est_pose[2] + np.radians(90.0) * max(attempt - 1, 1)))
        k = int(np.ceil(R / self.res))
        r0, c0 = (int(v) for v in lat.clipped_cell(est_pose[:2]))
        sl = (slice(max(r0 - k, 0), r0 + k + 1), slice(max(c0 - k, 0), c0 + k + 1))
        rr, cc = np.nonzero(obstacles[sl])
        if rr.size:
            pts = lat.centre(rr + sl[0].start, cc + sl[1].start)
            v = est_pose[:2] - pts
            d2 = np.maximum((v * v).sum(axis=1), (0.5 * self.res) ** 2)
            keep = d2 <= R * R
            if keep.any():
                push = (v[keep] / d2[keep, None]).sum(axis=0)
                if np.hypot(*push) > 1e-9:
                    return float(np.arctan2(push[1], push[0]))
        return float(wrap_rad(est_pose[2] + np.pi))

    def _escape_actions(self, est_pose: np.ndarray, obstacles: np.ndarray) -> list[int]:
        if self._wedged_at is not None and np.hypot(*(self._wedged_at - est_pose[:2])) < 0.15:
            self._attempt += 1
        else:
            self._wedged_at, self._attempt = np.array(est_pose[:2], np.float64), 0
        heading = self.escape_heading(est_pose, obstacles, self._attempt % 5)
        delta = float(wrap_rad(heading - est_pose[2]))
        n_turn = int(round(abs(delta) / np.radians(10.0)))
        turn = TURN_LEFT if delta > 0 else TURN_RIGHT
        return [turn] * n_turn + [FORWARD] * self.config.escape_steps

    # --- acting -------------------------------------------------------------------------------
    def reached(self, xy: np.ndarray) -> bool:
        return (
            self.goal is not None
            and np.hypot(*(self.goal - xy[:2])) <= self.config.goal_tolerance_m
        )

    def act(
        self,
        est_pose: np.ndarray,
        logodds: np.ndarray,
        collided: bool = False,
        moved_m: float = 1.0,
    ) -> int | None:
        """The next local action, or None when the goal is reached (or there is none)."""
        if self.requested is None:
            return None
        xy = est_pose[:2]
        if not self.track or np.hypot(*(self.track[-1] - xy)) >= 0.05:
            self.track.append(np.array(xy, np.float64))
            del self.track[:-40]
        if collided:
            self.note_collision(est_pose)
            if moved_m < 1e-3 and not self.escape:
                self.n_escapes += 1
                self.escape = self._escape_actions(est_pose, self.obstacles(logodds))
        if self.escape:
            a = self.escape.pop(0)
            if not self.escape:
                self._need_plan = True
            return a
        if self.reached(xy):
            return None
        blocked = False
        if not self._need_plan and self._path_blocked(logodds):
            self._need_plan = blocked = True
        if not self._need_plan and self.path_xy.shape[0]:
            k0 = self.progress
            win = self.path_xy[k0 : k0 + 40]
            d = np.hypot(win[:, 0] - xy[0], win[:, 1] - xy[1])
            j = int(np.argmin(d))
            self.progress = k0 + j
            if d[j] > self.config.replan_deviation_m:
                self._need_plan = True
        if self._need_plan:
            if not (blocked and self._retract(xy, logodds)):
                self._replan(self.obstacles(logodds), xy)
            if self.reached(xy):
                return None
        cfg = self.config
        n_look = int(np.ceil(cfg.lookahead_m / self.res))
        pts = self.path_xy[self.progress + 1 : self.progress + 1 + n_look]
        if pts.shape[0] == 0:
            pts = self.goal[None]
        stg = string_pull(
            self.lattice, self._passable_map, self._hard, est_pose, pts, cfg.stg_distance_m
        )
        self.last_stg = stg
        return local_action(est_pose, stg, cfg.turn_tolerance_deg)
