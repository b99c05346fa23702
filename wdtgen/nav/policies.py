"""Global policies that need no RL training: ``wan``, ``vslam``, ``random`` and the diagnostic
``heading-oracle``.

* :class:`WanPolicy` (wireless-assisted navigation, the study's rule, ``wan``): the link-state
  classifier labels W(p); in LOS or first-order NLOS the robot heads along the AoA of the
  strongest estimated path (2.5 m goal), otherwise it explores the nearest frontier, biased toward
  that AoA (7.5 m goal). When it is within 0.5 m of where it was at one of the last two calls
  (standing still, or back and forth) it is stuck and takes a random heading once. It sees the
  wireless measurement, the map and the pose estimate only. ``wan-aoa``
  (``aoa_in_nlos2=True``) follows the strongest path's AoA in higher-order NLOS too, with the far
  goal, and explores only when no path is estimated (W(p) empty). With W(p) empty, WAN (both
  rules) and PIRL explore by :func:`outage_heading`: the nearest frontier at least
  ``OUTAGE_FRONTIER_MIN_M`` (3 m) away.
* :class:`VslamPolicy` (vision only): frontier exploration, no wireless input; it has the
  camera-like target detector (``sensors = ("target_detector",)``) and heads straight for the
  target once the detector sees it.
* :class:`RandomPolicy`: uniform random heading and link-state estimate (a sanity floor).
* :class:`HeadingOraclePolicy` (``heading-oracle``): **a diagnostic of the navigation stack, not
  a baseline**: every global step it returns the true link state and the heading that passes the
  target, or else costs the fewest true actions to the target through the end of its straight
  drive (the class docstring): the perfect heading a global policy could give this stack
  (``privileged = True``). It must reach every target; if it does not, the stack is
  at fault.
  ``BearingOraclePolicy`` (``bearing-oracle``) returns the straight-line bearing instead (through
  walls): a harder diagnostic of how the stack copes with a heading that ignores the walls.

The oracle that drives on the true map is :class:`wdtgen.nav.agents.OracleAgent`.
"""

from __future__ import annotations

import numpy as np

from ..constants import LOS, NLOS1, NLOS2, wrap_rad
from .astar import AStar
from .classifier import LinkStateMLP
from .goals import frontier_cells
from .grid import cells, line_of_sight
from .inflation import inflate
from .observation import GlobalObservation
from .planner_config import DEFAULT_PLANNER, PlannerConfig
from .sim_config import DEFAULT_NAV, NavConfig

_SEARCH: dict[tuple[int, int], AStar] = {}


def _search(shape: tuple[int, int]) -> AStar:
    if shape not in _SEARCH:
        _SEARCH.clear()  # one map shape at a time keeps memory bounded
        _SEARCH[shape] = AStar(shape)
    return _SEARCH[shape]


def frontier_heading(
    obs: GlobalObservation,
    prefer_rad: float | None = None,
    prefer_weight_m: float = 2.0,
    min_dist_m: float = 1.0,
    inflation_m: float = 0.1,
) -> float | None:
    """Heading [rad] toward the best frontier of the estimated map, or None if there is none.

    Frontiers are known-free cells next to unexplored ones; the cost of a frontier is its path
    length on the map (unknown = free, obstacles inflated by ``inflation_m``) plus
    ``prefer_weight_m`` x (1 - cos(angle to ``prefer_rad``)) / 2 when a preferred direction is
    given; frontiers closer than ``min_dist_m`` are skipped unless no other is left. The heading
    points at the farthest cell of the path to it that is in straight view.
    """
    lo, explored = obs.logodds, obs.explored
    res, origin = obs.map_resolution_m, obs.map_origin_xy_m
    obstacles = explored & (lo > 0.0)
    front = frontier_cells(explored, explored & ~obstacles)
    passable = ~inflate(obstacles, inflation_m / res)
    h, w = passable.shape
    xy = obs.pose[:2]
    r, c = cells(np.asarray(xy, np.float64), res, origin)
    r, c = min(max(int(r), 0), h - 1), min(max(int(c), 0), w - 1)
    sl = (slice(max(r - 1, 0), r + 2), slice(max(c - 1, 0), c + 2))
    passable[sl] |= ~obstacles[sl]
    passable[r, c] = True
    front &= passable
    if not front.any():
        return None
    path = _search((h, w)).nearest_frontier(
        passable, r * w + c, front, res, prefer_rad, prefer_weight_m, min_dist_m
    )
    if path.size < 2:
        return None
    pr, pc = np.divmod(path, w)
    pts = np.stack([origin[0] + pc * res, origin[1] - pr * res], axis=1)
    vis = line_of_sight(passable, res, origin, xy, pts)
    j = len(vis) - 1 if vis.all() else max(int(np.argmin(vis)) - 1, 0)
    aim = pts[j] if np.hypot(*(pts[j] - xy)) > 1e-6 else pts[min(j + 1, len(pts) - 1)]
    return float(np.arctan2(aim[1] - xy[1], aim[0] - xy[0]))


def heading_to_detection(obs: GlobalObservation) -> float:
    """World-frame heading [rad] at a detected target: the estimated heading plus the
    detector's bearing."""
    return float(obs.pose[2] + obs.detection[1])


#: A global policy whose pose estimate is within this distance [m] of where it was at one of its
#: previous two calls is stuck (no net progress: standing still, or going back and forth).
STUCK_M = 0.5


def is_stuck(pose: np.ndarray, recent_xy: list[np.ndarray]) -> tuple[bool, list[np.ndarray]]:
    """(stuck, updated history): the stuck rule shared by WAN, V-SLAM and PIRL; ``recent_xy``
    holds the positions [m] of the previous calls (at most two kept)."""
    xy = np.asarray(pose, np.float64)[:2].copy()
    stuck = any(np.hypot(*(xy - p)) < STUCK_M for p in recent_xy)
    return bool(stuck), (recent_xy + [xy])[-2:]


#: With no detected path, frontiers nearer than this [m] are skipped (unless no other is left).
#: The range sensor sees 4 m over 90 deg, so the frontiers within a few metres are mostly the
#: sides of its own field of view and the shadows of nearby obstacles; going from one to the next
#: turns the robot about in place while the signal is still absent. Chosen on the outage starts
#: of the training maps A..O (docs/navigation.md, "Exploring without a path").
OUTAGE_FRONTIER_MIN_M = 3.0


def outage_heading(obs: GlobalObservation, rng: np.random.Generator) -> float:
    """Heading [rad] when W(p) is empty (outage, or every path too weak to extract): toward the
    nearest frontier at least :data:`OUTAGE_FRONTIER_MIN_M` away (a nearer one when no other is
    left), or a random heading from ``rng`` when the map has no reachable frontier."""
    heading = frontier_heading(obs, min_dist_m=OUTAGE_FRONTIER_MIN_M)
    return float(rng.uniform(-np.pi, np.pi)) if heading is None else heading


class _Base:
    """Shared seeded randomness and stuck detection."""

    sensors: tuple[str, ...] = ()
    privileged = False

    def __init__(self, seed: int = 0):
        self.seed = int(seed)
        self.reset()

    def reset(self) -> None:
        self.rng = np.random.default_rng(np.random.SeedSequence([self.seed, 0x901]))
        self.recent_xy: list[np.ndarray] = []

    def _stuck(self, obs: GlobalObservation) -> bool:
        stuck, self.recent_xy = is_stuck(obs.pose, self.recent_xy)
        return stuck


class VslamPolicy(_Base):
    """Frontier exploration of the estimated map; straight for the target once detected."""

    sensors = ("target_detector",)

    def act(self, obs: GlobalObservation) -> tuple[float, int]:
        stuck = self._stuck(obs)
        if obs.detected:
            return heading_to_detection(obs), LOS
        heading = None if stuck else frontier_heading(obs)
        if heading is None:
            heading = float(self.rng.uniform(-np.pi, np.pi))
        return heading, NLOS2


class WanPolicy(_Base):
    """Link-state classifier + strongest-path AoA following + frontier exploration.

    ``aoa_in_nlos2``: in (estimated) higher-order NLOS follow the strongest path's AoA with the
    far goal instead of exploring (``wan-aoa``); frontiers are then explored only without an
    estimated path. The classifier still sets the goal distance (2.5 m in LOS / first-order
    NLOS, 7.5 m otherwise)."""

    def __init__(
        self,
        classifier: LinkStateMLP,
        seed: int = 0,
        prefer_weight_m: float = 2.0,
        aoa_in_nlos2: bool = False,
    ):
        self.classifier = classifier
        self.prefer_weight_m = prefer_weight_m
        self.aoa_in_nlos2 = bool(aoa_in_nlos2)
        super().__init__(seed)

    def act(self, obs: GlobalObservation) -> tuple[float, int]:
        stuck = self._stuck(obs)
        w = np.asarray(obs.wireless)
        link = int(self.classifier.predict(w[None])[0])
        aoa = np.radians(w[0, 1]) if np.isfinite(w[0, 1]) else None
        if stuck:
            return float(self.rng.uniform(-np.pi, np.pi)), NLOS2
        if aoa is None:  # no estimated path: nothing to head for, explore
            return outage_heading(obs, self.rng), NLOS2
        if link in (LOS, NLOS1):
            return float(aoa), link
        if self.aoa_in_nlos2:
            return float(aoa), NLOS2
        heading = frontier_heading(obs, prefer_rad=aoa, prefer_weight_m=self.prefer_weight_m)
        return (float(aoa) if heading is None else heading), NLOS2


class RandomPolicy(_Base):
    """Uniformly random heading and link-state estimate (0, 1 or 2)."""

    def act(self, obs: GlobalObservation) -> tuple[float, int]:
        return float(self.rng.uniform(-np.pi, np.pi)), int(self.rng.integers(0, 3))


class HeadingOraclePolicy(_Base):
    """DIAGNOSTIC, not a baseline: the best heading for this stack by ground truth and the true
    link state (from :attr:`GlobalObservation.truth`) every global step.

    Of 72 headings (5 deg), the one the stack turns into the shortest way on:

    * a goal within sensor range (2.5 m, LOS / first-order NLOS) is mapped on the way there and
      the planner reaches it by the shortest way: the heading minimises the true length robot ->
      goal -> target, and a heading whose straight drive passes the target (0.45 m from its
      success disc) costs 0;
    * a far goal (7.5 m, higher-order NLOS) lies in unseen space; the robot drives along the ray
      until a wall across it is mapped, and the navigator then pulls the goal back in front of
      that wall (``PlannerConfig.retract_goal``). A heading whose straight drive on the true
      floor passes within ``pass_m`` (0.3 m) of the target wins (the nearest pass); otherwise the
      one that minimises, in actions, the turns to face it + the straight drive (to where the
      true floor ends, at least the planner's ``min_progress_m``) + the true shortest way left
      from where the drive ends.

    Ties: the straightest toward the target. The goal-distance rule was chosen by measurement:
    on the six test maps' worst targets the straight-drive rule took higher-order NLOS from 2.8
    to 1.4 x the oracle's actions, but first-order NLOS from 1.2 to 2.5.

    Progress guard: when the true distance to the target has not dropped by ``progress_m``
    (0.5 m) over the last two decisions, the heading is the steepest descent of the true distance
    field within straight view (``descent_m`` = 1.5 m ahead, or as far as the robot can drive).
    Where the far goal of the best heading lands on different sides of a wall as the robot moves,
    the memoryless choice flips between two ways round and dithers until the cap (Placida,
    target 1, with H_l = 25); the descent cannot, as every such step shortens the true way."""

    privileged = True
    name = "heading-oracle"
    progress_m = 0.5
    descent_m = 1.5
    pass_m = 0.3

    def __init__(
        self, seed: int = 0, planner: PlannerConfig = DEFAULT_PLANNER, nav: NavConfig = DEFAULT_NAV
    ):
        self.planner, self.nav = planner, nav
        super().__init__(seed)

    def reset(self) -> None:
        super().reset()
        self._remaining: list[float] = []

    def _truth(self, obs: GlobalObservation):
        if obs.truth is None:
            raise RuntimeError(f"{self.name} needs a privileged HierarchicalNav (truth)")
        return obs.truth

    def act(self, obs: GlobalObservation) -> tuple[float, int]:
        t = self._truth(obs)
        link = int(t.link_state)
        dist = self.planner.goal_distance(link)
        ang = np.radians(np.arange(0.0, 360.0, 5.0))
        u = np.stack([np.cos(ang), np.sin(ang)], axis=1)
        self._remaining.append(float(t.distance_to_target(t.pose[None, :2])[0]))
        if len(self._remaining) >= 3 and (
            self._remaining[-3] - self._remaining[-1] < self.progress_m
        ):
            return self._descent(t, ang, u), link
        near = dist <= self.nav.range_m
        cost = self._near_cost(t, ang, u, dist) if near else self._far_cost(t, ang, u, dist)
        if not np.isfinite(cost).any():
            return self._descent(t, ang, u), link
        straight = np.abs(np.angle(np.exp(1j * (ang - t.bearing_rad))))
        k = int(np.lexsort((straight, np.round(cost, 2)))[0])
        return float(ang[k]), link

    def _near_cost(self, t, ang, u, dist) -> np.ndarray:
        """(72,) true length robot -> goal -> target [m]; 0 for a drive that passes the target."""
        goals = t.pose[None, :2] + dist * u
        cost = t.distance_from_robot(goals, 3.0 * dist + 2.0) + t.distance_to_target(goals)
        run = np.minimum(t.free_run(ang, dist), dist)
        frac = np.linspace(0.0, 1.0, int(np.ceil(dist / 0.1)) + 1)[1:]
        pts = t.pose[None, None, :2] + (run[:, None, None] * frac[None, :, None]) * u[:, None, :]
        passing = t.distance_to_target(pts.reshape(-1, 2)).reshape(len(ang), -1).min(axis=1)
        return np.where(passing <= 0.45, 0.0, cost)

    def _far_cost(self, t, ang, u, dist) -> np.ndarray:
        """(72,) actions through the end of the straight drive (turns + drive + true way left);
        negative for a drive that passes within ``pass_m`` of the target, inf below
        ``min_progress_m`` (the navigator places no goal there)."""
        run = np.minimum(t.free_run(ang, dist), dist)
        turns = (
            np.maximum(
                np.degrees(np.abs(wrap_rad(ang - t.pose[2]))) - self.planner.turn_tolerance_deg, 0.0
            )
            / self.nav.turn_deg
        )
        frac = np.linspace(0.0, 1.0, int(np.ceil(dist / 0.05)) + 1)
        pts = t.pose[None, None, :2] + (run[:, None, None] * frac[None, :, None]) * u[:, None, :]
        miss = np.hypot(*(pts - t.target_xy[None, None, :]).transpose(2, 0, 1)).min(axis=1)
        ends = t.pose[None, :2] + run[:, None] * u
        cost = turns + (run + t.distance_to_target(ends)) / self.nav.forward_m
        cost = np.where(run >= self.planner.min_progress_m, cost, np.inf)
        return np.where(miss <= self.pass_m, -1.0 / (1.0 + miss), cost)

    def _descent(self, t, ang: np.ndarray, u: np.ndarray) -> float:
        """The heading whose point ``descent_m`` ahead (or the end of the straight run, if
        shorter) has the smallest true distance to the target."""
        run = np.minimum(t.free_run(ang, self.descent_m), self.descent_m)
        pts = t.pose[None, :2] + run[:, None] * u
        return float(ang[int(np.argmin(t.distance_to_target(pts)))])


class BearingOraclePolicy(HeadingOraclePolicy):
    """DIAGNOSTIC, not a baseline: the straight-line bearing to the target (through walls) and
    the true link state every global step."""

    name = "bearing-oracle"

    def act(self, obs: GlobalObservation) -> tuple[float, int]:
        t = self._truth(obs)
        return t.bearing_rad, int(t.link_state)
