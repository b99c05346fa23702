"""The global-step environment: :class:`HierarchicalNav`, batched over robots.

A global policy (:class:`GlobalPolicy`) chooses, for one robot, a world-frame heading and a
link-state estimate from a :class:`GlobalObservation`. :class:`HierarchicalNav` turns that into a
*global step* of local actions on every robot of a batch (one :class:`~wdtgen.nav.sim.NavSim`):

1. the long-term goal is placed at the full distance along the heading: ``ltg_far_m`` (7.5 m)
   when the estimate is higher-order NLOS or outage, else ``ltg_near_m`` (2.5 m), shortened only
   to stay on the map; the :class:`~wdtgen.nav.planning.Navigator` moves a goal on a mapped
   obstacle or out of reach to the nearest reachable cell;
2. the navigator drives toward it (A* on the estimated map, unknown = free, short-term goals,
   local controller, recovery) until one of the step's ends (:attr:`StepRecord.reason`):
   ``interval`` after ``H_l = global_interval`` (25) actions, ``goal`` when the long-term goal
   is reached, ``detected`` when the target detector (if the sim has one) first sees the target,
   ``signal`` when a step decided without any estimated path (W(p) empty) reaches a point where
   the receiver estimates one (``PlannerConfig.end_on_signal``), ``los`` when a step decided
   where the strongest estimated path did not look direct reaches a position where it does
   (``PlannerConfig.end_on_los``: the wireless sighting of a robot without the camera),
   ``success`` when the true position is within the success radius, ``cap`` at ``max_actions``;
3. when the placed goal leaves the robot nothing to do (it stands on the only reachable cell),
   the robot turns on the spot (``rescan_turns`` actions: a fresh scan changes the map) before the
   step ends, so a policy is never called twice on an unchanged observation.

Robots finish their global steps at different times; :meth:`HierarchicalNav.step` advances the
batch in lockstep until at least one robot's step has ended and returns the :class:`StepRecord`
of those. The loop of an evaluation or a PPO rollout is therefore::

    obs = nav.reset(targets, seeds)                       # every robot awaits a decision
    pending = dict(enumerate(obs))
    while not nav.done.all():
        decisions = {b: policies[b].act(o) for b, o in pending.items()}
        pending = {r.robot: r.observation for r in nav.step(decisions) if not r.done}
"""

from __future__ import annotations

import numpy as np

from ..constants import category_of
from ..errors import ConfigError
from .goals import heading_goal
from .observation import GlobalObservation, has_path, looks_direct, observe
from .planner_config import DEFAULT_PLANNER, PlannerConfig
from .planning import Navigator
from .records import EpisodeRecord, StepRecord
from .scene import WirelessScene
from .sim import NavSim
from .sim_config import DEFAULT_NAV, TURN_LEFT, NavConfig


class _Robot:
    """Per-robot bookkeeping of the current global step."""

    def __init__(self, navigator: Navigator):
        self.navigator = navigator
        self.reset()

    def reset(self) -> None:
        self.navigator.reset()
        self.executing = False
        self.done = False
        self.n_global = 0
        self.collisions = 0
        self.trajectory: list[np.ndarray] = []
        self.rescan = 0
        self.rescan_step = False
        self.was_detected = False
        self.watch_signal = False
        self.watch_los = False
        self.start_est = np.zeros(2)

    def start(self, heading: float, link: int, requested: np.ndarray, goal: np.ndarray, xy):
        self.executing = True
        self.heading, self.link = float(heading), int(link)
        self.requested, self.goal = requested, goal
        self.n_step, self.step_collisions = 0, 0
        self.path = [np.asarray(xy, np.float64).copy()]
        self.n_global += 1


class HierarchicalNav:
    """``B`` robots in one scene, one global step at a time (module docstring).

    ``privileged``: observations carry :class:`Truth` (for ``heading-oracle`` only).
    """

    def __init__(
        self,
        scene: WirelessScene,
        config: NavConfig = DEFAULT_NAV,
        planner: PlannerConfig = DEFAULT_PLANNER,
        batch: int = 1,
        privileged: bool = False,
        record_trajectory: bool = True,
        rescan_turns: int = 9,
    ):
        if batch < 1:
            raise ConfigError(f"batch must be >= 1, got {batch}")
        self.scene, self.config, self.planner = scene, config, planner
        self.privileged, self.record_trajectory = bool(privileged), bool(record_trajectory)
        self.rescan_turns = int(rescan_turns)
        self.sim = NavSim(scene, config, batch=batch)
        self.B = int(batch)
        inflation = planner.inflation_for(config.robot_radius_m, config.margin_for(scene))
        self.inflation_m = inflation
        # the wireless sighting (``los``) is for robots without the camera's (``detected``)
        self._watch_los = planner.end_on_los and not config.target_detector
        self.robots = [
            _Robot(Navigator(self.sim.lattice, planner, inflation)) for _ in range(batch)
        ]
        self.seeds = np.zeros(self.B, np.int64)
        self.start_xy = np.zeros((self.B, 2))

    # --- episodes -------------------------------------------------------------------------
    def reset(
        self,
        targets,
        seeds,
        start_poses: np.ndarray | None = None,
        which: np.ndarray | None = None,
    ) -> list[GlobalObservation]:
        """Start episodes for robots ``which`` (default all) toward ``targets`` with integer
        ``seeds`` (and ``start_poses (k, 3)``, default the scene's start); returns their first
        observations (each robot then awaits a decision)."""
        which = np.arange(self.B) if which is None else np.asarray(which, np.int64)
        self.sim.reset(targets, seeds, which=which, start_poses=start_poses)
        self.seeds[which] = np.broadcast_to(np.asarray(seeds, np.int64), which.shape)
        self.start_xy[which] = self.sim.true_pose[which, :2]
        out = []
        for b in which:
            rb = self.robots[b]
            rb.reset()
            if self.record_trajectory:
                rb.trajectory = [self.sim.true_pose[b, :2].copy()]
            out.append(self.observe(int(b)))
        return out

    def observe(self, b: int) -> GlobalObservation:
        return observe(self.sim, b, self.privileged)

    @property
    def done(self) -> np.ndarray:
        """(B,) bool: the robot's episode is over."""
        return np.array([r.done for r in self.robots])

    def _end(self, b: int) -> tuple[bool, bool]:
        sim = self.sim
        success = bool(sim.success(np.array([b]))[0])
        truncated = not success and int(sim.n_actions[b]) >= self.config.max_actions
        return success, truncated

    # --- global steps ---------------------------------------------------------------------
    def step(self, decisions: dict[int, tuple[float, int]]) -> list[StepRecord]:
        """Start a global step for each ``{robot: (heading_rad, link_state)}`` (robots awaiting
        a decision), then run local actions on every executing robot until at least one step
        has ended; returns the records of the steps that ended."""
        sim = self.sim
        for b, (heading, link) in decisions.items():
            rb = self.robots[b]
            if rb.done:
                raise ConfigError(f"robot {b}'s episode is over; reset it first")
            if rb.executing:
                raise ConfigError(f"robot {b} is in the middle of a global step")
            est = sim.est_pose[b]
            dist = self.planner.goal_distance(int(link))
            requested = heading_goal(sim.lattice, est[:2], float(heading), dist)
            goal = rb.navigator.set_goal(requested, est, sim.logodds[b])
            rb.start(heading, link, requested, goal, sim.true_pose[b, :2])
            rb.was_detected = bool(sim.detected[b])
            rb.watch_signal = self.planner.end_on_signal and not self._has_signal(b)
            rb.watch_los = self._watch_los and not self._looks_direct(b)
            rb.start_est = est[:2].copy()
            # nothing to drive to (the robot stands on the only reachable cell): turn and rescan
            rb.rescan_step = bool(rb.navigator.reached(est[:2]))
            rb.rescan = self.rescan_turns if rb.rescan_step else 0
        if not any(r.executing for r in self.robots):
            return []
        records: list[StepRecord] = []
        while not records:
            idx = [b for b, r in enumerate(self.robots) if r.executing]
            acts = np.empty(len(idx), np.int64)
            ended = []
            for j, b in enumerate(idx):
                rb = self.robots[b]
                a = None
                if rb.rescan > 0:
                    rb.rescan -= 1
                    a = TURN_LEFT
                else:
                    a = rb.navigator.act(
                        sim.est_pose[b],
                        sim.logodds[b],
                        bool(sim.collided[b]),
                        float(sim.last_step_m[b]),
                    )
                if a is None:  # the goal is reached: the step ends before another action
                    ended.append((b, "goal"))
                    acts[j] = -1
                else:
                    acts[j] = a
            move = np.array([b for j, b in enumerate(idx) if acts[j] >= 0], np.int64)
            if move.size:
                sim.step(acts[acts >= 0], move)
            for b in move:
                rb = self.robots[b]
                rb.n_step += 1
                hit = bool(sim.collided[b])
                rb.step_collisions += hit
                rb.collisions += hit
                xy = sim.true_pose[b, :2].copy()
                rb.path.append(xy)
                if self.record_trajectory:
                    rb.trajectory.append(xy)
                success, truncated = self._end(b)
                newly_seen = bool(sim.detected[b]) and not rb.was_detected
                rb.was_detected = bool(sim.detected[b])
                if success:
                    ended.append((b, "success"))
                elif truncated:
                    ended.append((b, "cap"))
                elif newly_seen:
                    ended.append((b, "detected"))
                elif rb.watch_signal and self._has_signal(b):
                    ended.append((b, "signal"))
                elif rb.watch_los and self._los_sighted(b):
                    ended.append((b, "los"))
                elif rb.rescan_step and rb.rescan == 0:
                    ended.append((b, "rescan"))
                elif rb.n_step >= self.planner.global_interval:
                    ended.append((b, "interval"))
            for b, reason in ended:
                records.append(self._finish(b, reason))
        return records

    def _wireless(self, b: int) -> np.ndarray:
        """W(p) ``(5, 3)`` at robot ``b``'s true position."""
        return self.sim.wireless(np.array([b]))[0]

    def _looks_direct(self, b: int) -> bool:
        return looks_direct(self._wireless(b), self.planner.los_tolerance_deg)

    def _los_sighted(self, b: int) -> bool:
        """Robot ``b`` has moved beyond ``los_min_move_m`` from its step's start (pose
        estimate) and its strongest estimated path looks direct."""
        moved = np.hypot(*(self.sim.est_pose[b, :2] - self.robots[b].start_est))
        return bool(moved > self.planner.los_min_move_m) and self._looks_direct(b)

    def _has_signal(self, b: int) -> bool:
        """The receiver of robot ``b`` estimates at least one path (W(p) not empty)."""
        return has_path(self._wireless(b))

    def _finish(self, b: int, reason: str) -> StepRecord:
        rb = self.robots[b]
        rb.executing = False
        success, truncated = self._end(b)
        rb.done = success or truncated
        return StepRecord(
            robot=b,
            heading_rad=rb.heading,
            link_state=rb.link,
            requested_goal_xy=rb.requested,
            goal_xy=rb.goal,
            n_actions=rb.n_step,
            path_xy=np.asarray(rb.path),
            collisions=rb.step_collisions,
            reason=reason,
            success=success,
            truncated=truncated,
            done=rb.done,
            observation=self.observe(b),
        )

    # --- results --------------------------------------------------------------------------
    def episode_record(self, b: int, shortest_m: float = np.nan) -> EpisodeRecord:
        """The :class:`EpisodeRecord` of robot ``b``'s (finished) episode."""
        sim, rb = self.sim, self.robots[b]
        t = int(sim.target[b])
        return EpisodeRecord(
            map_name=self.scene.name,
            target=t,
            seed=int(self.seeds[b]),
            category=int(category_of(self.scene.category[t])),
            success=bool(sim.success(np.array([b]))[0]),
            n_actions=int(sim.n_actions[b]),
            path_length_m=float(sim.path_length_m[b]),
            shortest_m=float(shortest_m),
            pose_error_m=float(sim.pose_error(np.array([b]))[0]),
            n_global=rb.n_global,
            collisions=rb.collisions,
            trajectory=np.asarray(rb.trajectory) if self.record_trajectory else None,
        )


def run_policy_episodes(
    scene: WirelessScene,
    policies: list,
    targets,
    seeds,
    config: NavConfig = DEFAULT_NAV,
    planner: PlannerConfig = DEFAULT_PLANNER,
    start_poses: np.ndarray | None = None,
    record_trajectory: bool = True,
) -> list[EpisodeRecord]:
    """One episode per policy, all in one batched :class:`HierarchicalNav` (policy ``i`` drives
    robot ``i`` toward ``targets[i]`` with seed ``seeds[i]``) until success or the action cap."""
    B = len(policies)
    if B == 0:
        return []
    targets = np.broadcast_to(np.asarray(targets, np.int64), (B,))
    seeds = np.broadcast_to(np.asarray(seeds, np.int64), (B,))
    privileged = any(getattr(p, "privileged", False) for p in policies)
    nav = HierarchicalNav(
        scene, config, planner, batch=B, privileged=privileged, record_trajectory=record_trajectory
    )
    obs = nav.reset(targets, seeds, start_poses=start_poses)
    for p in policies:
        p.reset()
    pending = {b: o for b, o in enumerate(obs) if not nav.sim.success(np.array([b]))[0]}
    for b in range(B):
        if b not in pending:
            nav.robots[b].done = True
    while not nav.done.all():
        decisions = {b: policies[b].act(o) for b, o in pending.items()}
        pending = {r.robot: r.observation for r in nav.step(decisions) if not r.done}
    from .agents import oracle_planner

    out = []
    for b in range(B):
        shortest = oracle_planner(nav.sim, int(targets[b]))[1].distance(nav.start_xy[b])
        out.append(nav.episode_record(b, shortest))
    return out
