"""Privileged ground truth of a navigation episode (:class:`Truth`): true path lengths on the
configuration space and free runs along a heading, cached per scene; for rewards and
diagnostics, never for a policy's observation.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np

from .sim import NavSim


@dataclass(frozen=True, eq=False)
class Truth:
    """Privileged ground truth, only for diagnostic policies (``heading-oracle``): never given to
    a policy that is compared with the study's baselines.

    pose (3,) true pose; target_xy (2,) [m]; link_state true link state at the RX point nearest
    the true position (0..3); ``distance_to_target(xy (..., 2)) -> (...,)`` the true geodesic
    distance [m] from world points to the target's success disc through the robot's
    configuration space (points off it: from the nearest cell on it, plus the offset);
    ``free_run(angles (k,) [rad], max_m) -> (k,)`` how far [m] the robot could drive straight
    from its true position in each direction on the true floorplan;
    ``distance_from_robot(xy (k, 2), limit_m) -> (k,)`` the true path length [m] from the robot
    to world points through the configuration space (off it: snapped, plus the offset)."""

    pose: np.ndarray
    target_xy: np.ndarray
    link_state: int
    distance_to_target: object
    free_run: object
    distance_from_robot: object

    @property
    def bearing_rad(self) -> float:
        """The straight-line bearing to the target (through walls)."""
        d = self.target_xy - self.pose[:2]
        return float(np.arctan2(d[1], d[0]))


class _TrueDistance:
    """The oracle's distance field of one target (its configuration space with 5 cm of extra
    clearance), evaluated anywhere."""

    def __init__(self, sim: NavSim, target: int):
        from scipy.ndimage import distance_transform_edt

        from .agents import oracle_planner

        # the oracle's field with 5 cm of extra clearance (the exact one where that is blocked):
        # the shortest way a real robot would take, not one through a 5 cm squeeze
        planner = oracle_planner(sim, target)[0]
        self.lattice = planner.lattice
        self.dist = planner.dist
        self.passable = planner.passable
        self._search = None
        finite = np.isfinite(self.dist)
        _, (self.ir, self.ic) = distance_transform_edt(~finite, return_indices=True)

    def _snap(self, xy):
        xy = np.asarray(xy, np.float64)
        r, c = self.lattice.clipped_cell(xy)
        r2, c2 = self.ir[r, c], self.ic[r, c]
        snap = self.lattice.centre(r2, c2)
        off = np.hypot(*(snap - xy).T) if xy.ndim > 1 else float(np.hypot(*(snap - xy)))
        return r2, c2, off

    def __call__(self, xy) -> np.ndarray:
        r2, c2, off = self._snap(xy)
        return self.dist[r2, c2] + off

    def off_floor(self, xy) -> np.ndarray:
        """Distance [m] from points to the nearest cell with a finite distance."""
        return self._snap(xy)[2]

    def from_point(self, origin_xy, xy, limit_m: float) -> np.ndarray:
        """(k,) true path lengths [m] from ``origin_xy`` to the points ``xy (k, 2)`` (both
        snapped onto the configuration space, the offsets added), inf beyond ``limit_m``."""
        from .astar import AStar

        if self._search is None:
            self._search = AStar(self.lattice.shape)
        W = self.lattice.shape[1]
        r0, c0, off0 = self._snap(np.asarray(origin_xy, np.float64)[None])
        r2, c2, off = self._snap(xy)
        res = self.lattice.resolution_m
        d = self._search.distances(
            self.passable, int(r0[0] * W + c0[0]), r2 * W + c2, limit_m / res
        )
        return d * res + off + off0[0]


_TRUE_DISTANCE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


_RUN_CASTER: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def free_run(sim: NavSim, xy: np.ndarray, angles: np.ndarray, max_m: float) -> np.ndarray:
    """(k,) distance [m] the robot centre can move from ``xy`` along world ``angles`` on the
    true configuration space (privileged: diagnostics only)."""
    from .grid import DenseRayCaster

    key = (round(sim.required_clearance_m, 9), float(max_m))
    cache = _RUN_CASTER.setdefault(sim.scene, {})
    if key not in cache:
        sc = sim.scene
        cache[key] = DenseRayCaster(
            sim.allowed[1:-1, 1:-1],
            sc.resolution_m,
            sc.origin_xy_m,
            max_m,
            step_m=0.5 * sc.resolution_m,
        )
    angles = np.asarray(angles, np.float64)
    return cache[key](np.broadcast_to(np.asarray(xy, np.float64), (len(angles), 2)), angles)


def true_distance(sim: NavSim, target: int) -> _TrueDistance:
    """The cached :class:`_TrueDistance` of a target of ``sim``'s scene."""
    cache = _TRUE_DISTANCE.setdefault(sim.scene, {})
    key = (int(target), round(sim.required_clearance_m, 9), sim.config.success_radius_m)
    if key not in cache:
        cache[key] = _TrueDistance(sim, target)
    return cache[key]
