"""Global policies that need no RL training: ``wan``, ``vslam`` and ``random``.

* :class:`WanPolicy` (wireless-assisted navigation): the link-state classifier labels W(p); in LOS
  or first-order NLOS the robot heads along the AoA of the strongest estimated path (2.5 m goal),
  otherwise it explores the nearest frontier, biased toward that AoA (7.5 m goal). When it has
  not moved 0.5 m since the last call it is stuck and takes a random heading once.
* :class:`VslamPolicy` (vision only): frontier exploration, no wireless input.
* Both go straight for the target once it is in the range sensor's unobstructed view (the
  stand-in for recognising the target in the camera image of the original study).
* :class:`RandomPolicy`: uniform random heading and link-state estimate (a sanity floor).

The oracle is :class:`wdtgen.nav.agents.OracleAgent` (it needs no global policy).
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import binary_dilation

from .agents import GlobalObservation
from .classifier import LinkStateMLP
from .grid import descent_table, geodesic_distance, line_of_sight
from .planning import frontier_cells
from .scene import LOS, NLOS1, NLOS2


def frontier_heading(
    obs: GlobalObservation,
    prefer_rad: float | None = None,
    prefer_weight_m: float = 2.0,
    min_dist_m: float = 1.0,
) -> float | None:
    """Heading [rad] toward the best frontier of the estimated map, or None if there is none.

    Frontiers are known-free cells next to unexplored ones; the cost of a frontier is its geodesic
    distance on the map (unknown = free, obstacles inflated by one cell) plus ``prefer_weight_m``
    x (1 - cos(angle to ``prefer_rad``)) / 2 when a preferred direction is given; frontiers
    closer than ``min_dist_m`` are skipped unless no other is left. The heading points at the
    farthest cell of the geodesic path to it that is in straight view.
    """
    prob, explored = obs.map[0], obs.map[1] > 0.5
    res, origin = obs.map_resolution_m, obs.map_origin_xy_m
    obstacles = explored & (prob > 0.5)
    free_known = explored & ~obstacles
    front = frontier_cells(explored, free_known)
    passable = ~binary_dilation(obstacles, np.ones((3, 3), bool))
    h, w = passable.shape
    xy = obs.pose[:2]
    r = min(max(int(np.rint((origin[1] - xy[1]) / res)), 0), h - 1)
    c = min(max(int(np.rint((xy[0] - origin[0]) / res)), 0), w - 1)
    passable[max(r - 1, 0) : r + 2, max(c - 1, 0) : c + 2] |= ~obstacles[
        max(r - 1, 0) : r + 2, max(c - 1, 0) : c + 2
    ]
    front &= passable
    if not front.any():
        return None
    goal = np.zeros_like(passable)
    goal[r, c] = True
    dist = geodesic_distance(passable, goal, res)
    fr, fc = np.nonzero(front & np.isfinite(dist))
    if fr.size == 0:
        return None
    cost = dist[fr, fc].copy()
    far = cost >= min_dist_m
    if far.any():
        fr, fc, cost = fr[far], fc[far], cost[far]
    if prefer_rad is not None:
        ang = np.arctan2(origin[1] - fr * res - xy[1], origin[0] + fc * res - xy[0])
        cost = cost + prefer_weight_m * 0.5 * (1.0 - np.cos(ang - prefer_rad))
    k = int(np.argmin(cost))
    # walk the geodesic from the frontier back to the robot
    nxt = descent_table(dist).ravel()
    cur = int(fr[k] * w + fc[k])
    path = [cur]
    for _ in range(h * w):
        n = int(nxt[cur])
        if n == cur:
            break
        path.append(n)
        cur = n
    pr, pc = np.divmod(np.asarray(path[::-1]), w)  # robot -> frontier
    pts = np.stack([origin[0] + pc * res, origin[1] - pr * res], axis=1)
    vis = line_of_sight(passable, res, origin, xy, pts)
    j = len(vis) - 1 if vis.all() else max(int(np.argmin(vis)) - 1, 0)
    aim = pts[j] if np.hypot(*(pts[j] - xy)) > 1e-6 else pts[min(j + 1, len(pts) - 1)]
    return float(np.arctan2(aim[1] - xy[1], aim[0] - xy[0]))


def heading_to_target(obs: GlobalObservation) -> float:
    """World-frame heading [rad] at the target when it is in view (``obs.target_seen``): the
    odometry heading plus the sensed bearing. Every hierarchical policy goes this way once it
    sees the target (the stand-in for recognising it in the camera image)."""
    return float(obs.pose[2] + obs.target_polar[1])


class _Base:
    """Shared seeded randomness, stuck detection and target-in-view behaviour."""

    stuck_m = 0.5

    def __init__(self, seed: int = 0):
        self.seed = int(seed)
        self.reset()

    def reset(self) -> None:
        self.rng = np.random.default_rng(np.random.SeedSequence([self.seed, 0x901]))
        self.last_xy: np.ndarray | None = None

    def _stuck(self, obs: GlobalObservation) -> bool:
        stuck = self.last_xy is not None and np.hypot(*(obs.pose[:2] - self.last_xy)) < self.stuck_m
        self.last_xy = obs.pose[:2].copy()
        return bool(stuck)


class VslamPolicy(_Base):
    """Frontier exploration of the estimated map; straight for the target once seen."""

    def act(self, obs: GlobalObservation) -> tuple[float, int]:
        stuck = self._stuck(obs)
        if obs.target_seen:
            return heading_to_target(obs), LOS
        heading = None if stuck else frontier_heading(obs)
        if heading is None:
            heading = float(self.rng.uniform(-np.pi, np.pi))
        return heading, NLOS2


class WanPolicy(_Base):
    """Link-state classifier + strongest-path AoA following + frontier exploration."""

    def __init__(self, classifier: LinkStateMLP, seed: int = 0, prefer_weight_m: float = 2.0):
        self.classifier = classifier
        self.prefer_weight_m = prefer_weight_m
        super().__init__(seed)

    def act(self, obs: GlobalObservation) -> tuple[float, int]:
        stuck = self._stuck(obs)
        if obs.target_seen:
            return heading_to_target(obs), LOS
        w = np.asarray(obs.wireless)
        link = int(self.classifier.predict(w[None])[0])
        aoa = np.radians(w[0, 1]) if np.isfinite(w[0, 1]) else None
        if stuck:
            return float(self.rng.uniform(-np.pi, np.pi)), NLOS2
        if link in (LOS, NLOS1) and aoa is not None:
            return float(aoa), link
        heading = frontier_heading(obs, prefer_rad=aoa, prefer_weight_m=self.prefer_weight_m)
        if heading is None:
            heading = float(aoa) if aoa is not None else float(self.rng.uniform(-np.pi, np.pi))
        return heading, NLOS2


class RandomPolicy(_Base):
    """Uniformly random heading and link-state estimate (0, 1 or 2)."""

    def act(self, obs: GlobalObservation) -> tuple[float, int]:
        return float(self.rng.uniform(-np.pi, np.pi)), int(self.rng.integers(0, 3))
