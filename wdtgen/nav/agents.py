"""The hierarchical interface and the episode runner.

A :class:`GlobalPolicy` is called every ``H_l`` local steps (and early when the long-term goal is
reached or unreachable, or when the target first comes into view) with a :class:`GlobalObservation`
and returns ``(heading_rad, link_state_estimate)``. The long-term goal is placed ``ltg_far_m``
(7.5 m) along the heading when the estimate is higher-order NLOS (or outage), else ``ltg_near_m``
(2.5 m), cut short before the first mapped obstacle; a :class:`~wdtgen.nav.planning.Navigator`
turns it into local actions. The oracle (:class:`OracleAgent`) plans on the true map instead.

:func:`run_episodes` steps a batch of robots (e.g. one per seed) in one :class:`NavSim`.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from .grid import geodesic_distance
from .planning import (
    DEFAULT_PLANNER,
    GridPlanner,
    Navigator,
    PlannerConfig,
    local_action,
    long_term_goal,
)
from .scene import NLOS2, WirelessScene
from .sim import DEFAULT_NAV, FORWARD, TURN_LEFT, NavConfig, NavSim


@dataclass(frozen=True, eq=False)
class GlobalObservation:
    """What a global policy sees (never the true pose, map or link state).

    wireless        (5, 3) float32 W(p): SNR [dB], AoA [deg], AoD [deg] of the estimated paths at
                    the RX point nearest the robot (world frame azimuths), NaN invalid
    pose            (3,) float64 odometry pose estimate (x [m], y [m], heading [rad])
    map             (2, h, w) float32 estimated map: obstacle probability, explored (0/1)
    map_resolution_m, map_origin_xy_m  the map lattice (cell (r, c) at ox + c res, oy - r res)
    ranges          (n_rays,) float64 last range scan [m]; ray_angles (n_rays,) [rad] robot frame
    target_seen     the target is in the range sensor's unobstructed field of view
    target_polar    (2,) (range [m], bearing [rad] robot frame) of the target when seen, else 0
    n_actions       local actions taken so far; collided: the last action hit an obstacle
    """

    wireless: np.ndarray
    pose: np.ndarray
    map: np.ndarray
    map_resolution_m: float
    map_origin_xy_m: tuple[float, float]
    ranges: np.ndarray
    ray_angles: np.ndarray
    target_seen: bool
    target_polar: np.ndarray
    n_actions: int
    collided: bool


@runtime_checkable
class GlobalPolicy(Protocol):
    """A global policy: ``reset()`` at each episode start, ``act(obs) -> (heading [rad], link
    state estimate 0 LOS / 1 first-order NLOS / 2 higher-order NLOS / 3 outage)``."""

    def reset(self) -> None: ...

    def act(self, observation: GlobalObservation) -> tuple[float, int]: ...


def global_observation(sim: NavSim, b: int) -> GlobalObservation:
    """The :class:`GlobalObservation` of robot ``b``."""
    m = np.stack([sim.obstacle_prob(b), sim.explored[b].astype(np.float32)])
    seen = bool(sim.target_seen[b])
    return GlobalObservation(
        wireless=sim.wireless(np.array([b]))[0],
        pose=sim.est_pose[b].copy(),
        map=m,
        map_resolution_m=sim.geom.resolution_m,
        map_origin_xy_m=sim.geom.origin_xy_m,
        ranges=sim.ranges[b].copy(),
        ray_angles=sim.ray_offsets.copy(),
        target_seen=seen,
        target_polar=sim.target_polar[b].copy() if seen else np.zeros(2),
        n_actions=int(sim.n_actions[b]),
        collided=bool(sim.collided[b]),
    )


class HierarchicalAgent:
    """A :class:`GlobalPolicy` on top of a :class:`Navigator` for one robot of a sim."""

    def __init__(self, policy: GlobalPolicy, config: PlannerConfig = DEFAULT_PLANNER):
        self.policy, self.config = policy, config
        self.navigator: Navigator | None = None
        self.since_global = 0
        self.was_seen = False
        self.n_global_calls = 0

    def reset(self, sim: NavSim, b: int) -> None:
        g = sim.geom
        self.navigator = Navigator(g.shape, g.resolution_m, g.origin_xy_m, self.config)
        self.policy.reset()
        self.since_global = self.config.global_interval
        self.was_seen = False
        self.n_global_calls = 0
        self.wedged, self.escape = 0, 0

    def _call_global(self, sim: NavSim, b: int) -> None:
        obs = global_observation(sim, b)
        heading, link = self.policy.act(obs)
        cfg = self.config
        dist = cfg.ltg_far_m if int(link) >= NLOS2 else cfg.ltg_near_m
        nav = self.navigator
        passable = ~nav.obstacles(sim.logodds[b])
        goal = long_term_goal(
            passable,
            sim.geom.resolution_m,
            sim.geom.origin_xy_m,
            obs.pose[:2],
            float(heading),
            dist,
        )
        nav.set_goal(goal)
        self.since_global = 0
        self.n_global_calls += 1

    def action(self, sim: NavSim, b: int) -> int:
        seen = bool(sim.target_seen[b])
        if self.since_global >= self.config.global_interval or (seen and not self.was_seen):
            self._call_global(sim, b)
        self.was_seen = seen
        pose, lo, hit = sim.est_pose[b], sim.logodds[b], bool(sim.collided[b])
        self.wedged = self.wedged + 1 if hit and sim.last_step_m[b] < 1e-6 else 0
        if self.wedged >= 2:  # pushing against a wall without moving: turn away, replan
            self.wedged = 0
            self.escape = 3
        if self.escape > 0:
            self.escape -= 1
            self.since_global += 1
            return TURN_LEFT
        a = self.navigator.act(pose, lo, hit)
        if a is None:  # goal reached or unreachable: ask again once, else turn on the spot
            self._call_global(sim, b)
            a = self.navigator.act(pose, lo, False)
        self.since_global += 1
        return TURN_LEFT if a is None else int(a)


_ORACLE_CACHE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def oracle_planner(sim: NavSim, target: int) -> tuple[GridPlanner, GridPlanner]:
    """(planner, exact) fast-marching fields on the true floorplan toward target ``target``'s
    success disc: ``planner`` keeps 5 cm extra clearance for smooth driving, ``exact`` is the
    robot's configuration space (its value at the start is the SPL shortest length)."""
    sc, cfg = sim.scene, sim.config
    key = (target, cfg.robot_radius_m, cfg.success_radius_m)
    cache = _ORACLE_CACHE.setdefault(sc, {})
    if key in cache:
        return cache[key]
    allowed = sim.allowed[1:-1, 1:-1]
    rows, cols = np.indices(sc.shape)
    xy = sc.cell_to_world(rows, cols)
    tgt = sc.tx_position[target, :2]
    near = np.hypot(xy[..., 0] - tgt[0], xy[..., 1] - tgt[1]) <= cfg.success_radius_m - 0.02
    out = []
    for extra in (0.05, 0.0):
        passable = allowed & (sc.clearance_m >= cfg.robot_radius_m + 0.5 * sc.resolution_m + extra)
        p = GridPlanner(sc.shape, sc.resolution_m, sc.origin_xy_m)
        p.plan(passable, near, hard=allowed)
        out.append(p)
    start = sc.start_pose[:2]
    if not np.isfinite(out[0].distance(start)):
        out[0] = out[1]
    cache[key] = (out[0], out[1])
    return cache[key]


class OracleAgent:
    """Knows the true map and target: follows the fast-marching path on the true floorplan with
    the same short-term goal and local controller as every other agent (no global policy)."""

    def __init__(self, config: PlannerConfig = DEFAULT_PLANNER):
        self.config = config
        self.planner: GridPlanner | None = None

    def reset(self, sim: NavSim, b: int) -> None:
        self.planner = oracle_planner(sim, int(sim.target[b]))[0]
        self.escaping = False

    def action(self, sim: NavSim, b: int) -> int:
        pose = sim.true_pose[b]
        if sim.collided[b] and sim.last_step_m[b] < 1e-6:
            self.escaping = True  # wedged in a corner: back away along the clearance gradient
        if self.escaping:
            r, c = sim.scene.world_to_cell(pose[:2])
            away = pose[:2] + np.array([sim._grad_x[r, c], sim._grad_y[r, c]])
            a = local_action(pose, away, self.config.turn_tolerance_deg)
            self.escaping = a != FORWARD
            return a
        stg, _ = self.planner.short_term_goal(
            pose, self.config.stg_distance_m, self.config.lookahead_m
        )
        if stg is None:
            return TURN_LEFT
        return local_action(pose, stg, self.config.turn_tolerance_deg)


@dataclass
class EpisodeRecord:
    """One finished episode: true trajectory (n + 1, 2) [m], actions, success, lengths [m]."""

    map_name: str
    target: int
    seed: int
    category: int
    success: bool
    n_actions: int
    path_length_m: float
    shortest_m: float
    trajectory: np.ndarray = field(repr=False)


def run_episodes(
    scene: WirelessScene,
    agents: list,
    targets: np.ndarray,
    seeds: np.ndarray,
    config: NavConfig = DEFAULT_NAV,
    record_trajectory: bool = True,
) -> list[EpisodeRecord]:
    """Run one episode per agent in a batched :class:`NavSim` (agent ``i`` drives robot ``i`` with
    target ``targets[i]`` and seed ``seeds[i]``) until success or the action cap."""
    B = len(agents)
    targets = np.broadcast_to(np.asarray(targets, np.int64), (B,))
    seeds = np.broadcast_to(np.asarray(seeds, np.int64), (B,))
    sim = NavSim(scene, config, batch=B)
    sim.reset(targets, seeds)
    for b, agent in enumerate(agents):
        agent.reset(sim, b)
    traj = [[sim.true_pose[b, :2].copy()] for b in range(B)]
    active = ~sim.success()
    while active.any():
        idx = np.flatnonzero(active)
        acts = np.array([agents[b].action(sim, b) for b in idx], np.int64)
        sim.step(acts, idx)
        if record_trajectory:
            for b in idx:
                traj[b].append(sim.true_pose[b, :2].copy())
        done = sim.success(idx) | (sim.n_actions[idx] >= config.max_actions)
        active[idx[done]] = False
    out = []
    for b in range(B):
        t = int(targets[b])
        shortest = oracle_planner(sim, t)[1].distance(scene.start_pose[:2])
        out.append(
            EpisodeRecord(
                map_name=scene.name,
                target=t,
                seed=int(seeds[b]),
                category=scene.category(t),
                success=bool(sim.success(np.array([b]))[0]),
                n_actions=int(sim.n_actions[b]),
                path_length_m=float(sim.path_length_m[b]),
                shortest_m=float(shortest),
                trajectory=np.asarray(traj[b]),
            )
        )
    return out


def oracle_actions(
    scene: WirelessScene, config: NavConfig = DEFAULT_NAV, planner: PlannerConfig = DEFAULT_PLANNER
) -> list[EpisodeRecord]:
    """The noise-free oracle episode of every target of ``scene`` (defines NPL's denominator)."""
    n = scene.n_tx
    return run_episodes(
        scene,
        [OracleAgent(planner) for _ in range(n)],
        np.arange(n),
        np.zeros(n, np.int64),
        config.noise_free(),
    )


def geodesic_to_target(scene: WirelessScene, target: int) -> np.ndarray:
    """(H, W) geodesic distance [m] over free floor to the target's cell (no robot radius)."""
    r, c = scene.world_to_cell(scene.tx_position[target, :2])
    goal = np.zeros(scene.shape, bool)
    goal[int(r), int(c)] = True
    return geodesic_distance(scene.free, goal, scene.resolution_m)
