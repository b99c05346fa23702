"""The oracle: the noise-free shortest drive that defines NPL's denominator.

:class:`OracleAgent` knows the true floorplan and target. It follows the fast-marching path on the
robot's configuration space (plus 5 cm of clearance for smooth driving) toward the target's
success disc with the same short-term goals and local controller as every other agent, one local
action at a time (no global policy). :func:`oracle_actions` runs it noise-free for every target of
a scene: its action count is NPL's denominator and the configuration-space geodesic length at the
start is SPL's shortest length.
"""

from __future__ import annotations

import weakref

import numpy as np

from ..lattice import Lattice
from .goals import local_action
from .grid_planner import GridPlanner
from .planner_config import DEFAULT_PLANNER, PlannerConfig
from .records import EpisodeRecord
from .scene import WirelessScene
from .sim import NavSim
from .sim_config import DEFAULT_NAV, FORWARD, TURN_LEFT, NavConfig

_ORACLE_CACHE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def oracle_planner(sim: NavSim, target: int) -> tuple[GridPlanner, GridPlanner]:
    """(planner, exact) fast-marching fields on the true floorplan toward target ``target``'s
    success disc: ``planner`` keeps 5 cm extra clearance for smooth driving, ``exact`` is the
    robot's configuration space (its value at the start is the SPL shortest length)."""
    sc, cfg = sim.scene, sim.config
    key = (target, round(sim.required_clearance_m, 9), cfg.success_radius_m)
    cache = _ORACLE_CACHE.setdefault(sc, {})
    if key in cache:
        return cache[key]
    allowed = sim.allowed[1:-1, 1:-1]
    rows, cols = np.indices(sc.shape)
    xy = sc.cell_to_world(rows, cols)
    tgt = sc.tx_position[target, :2]
    near = np.hypot(xy[..., 0] - tgt[0], xy[..., 1] - tgt[1]) <= cfg.success_radius_m - 0.02
    lattice = Lattice(sc.shape, sc.resolution_m, sc.origin_xy_m)
    out = []
    for extra in (0.05, 0.0):
        passable = allowed & (sc.clearance_m >= sim.required_clearance_m + extra - 1e-9)
        p = GridPlanner(lattice)
        p.plan(passable, near, hard=allowed)
        out.append(p)
    if not np.isfinite(out[0].distance(sc.start_pose[:2])):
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


def run_oracle(
    scene: WirelessScene,
    targets: np.ndarray,
    seeds: np.ndarray,
    config: NavConfig = DEFAULT_NAV,
    planner: PlannerConfig = DEFAULT_PLANNER,
    record_trajectory: bool = True,
) -> list[EpisodeRecord]:
    """Oracle episodes, one robot per (target, seed) in a batched :class:`NavSim`."""
    targets = np.asarray(targets, np.int64)
    seeds = np.broadcast_to(np.asarray(seeds, np.int64), targets.shape)
    B = len(targets)
    sim = NavSim(scene, config, batch=B, mapping=False)
    sim.reset(targets, seeds)
    agents = [OracleAgent(planner) for _ in range(B)]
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
        out.append(
            EpisodeRecord(
                map_name=scene.name,
                target=t,
                seed=int(seeds[b]),
                category=int(scene.category[t]),
                success=bool(sim.success(np.array([b]))[0]),
                n_actions=int(sim.n_actions[b]),
                path_length_m=float(sim.path_length_m[b]),
                shortest_m=float(oracle_planner(sim, t)[1].distance(scene.start_pose[:2])),
                pose_error_m=float(sim.pose_error(np.array([b]))[0]),
                trajectory=np.asarray(traj[b]) if record_trajectory else None,
            )
        )
    return out


def oracle_actions(
    scene: WirelessScene, config: NavConfig = DEFAULT_NAV, planner: PlannerConfig = DEFAULT_PLANNER
) -> list[EpisodeRecord]:
    """The noise-free oracle episode of every target of ``scene`` (defines NPL's denominator)."""
    n = scene.n_tx
    return run_oracle(scene, np.arange(n), np.zeros(n, np.int64), config.noise_free(), planner)
