"""What a global policy sees (:class:`GlobalObservation`, built by :func:`observe`) and the
:class:`GlobalPolicy` protocol.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from .sim import NavSim
from .truth import Truth, free_run, true_distance


@dataclass(frozen=True, eq=False)
class GlobalObservation:
    """What a global policy sees (never the true pose, map or link state).

    wireless        (5, 3) float32 W(p): SNR [dB], AoA [deg], AoD [deg] of the estimated paths at
                    the RX point nearest the robot (world frame azimuths), NaN invalid
    pose            (3,) float64 pose estimate (x [m], y [m], heading [rad])
    logodds         (h, w) float32 estimated map (occupancy log-odds; see :attr:`map`)
    explored        (h, w) bool cells the range sensor has seen
    map_resolution_m, map_origin_xy_m  the map lattice (cell (r, c) at ox + c res, oy - r res)
    ranges          (n_rays,) float64 last range scan [m]; ray_angles (n_rays,) [rad] robot frame
    detected        the target detector sees the target (always False without the detector)
    detection       (2,) (range [m], bearing [rad] robot frame) of a detected target, else 0
    n_actions       local actions taken so far; collided: the last action hit an obstacle
    truth           :class:`Truth` for privileged diagnostic policies only, else None
    """

    wireless: np.ndarray
    pose: np.ndarray
    logodds: np.ndarray
    explored: np.ndarray
    map_resolution_m: float
    map_origin_xy_m: tuple[float, float]
    ranges: np.ndarray
    ray_angles: np.ndarray
    detected: bool
    detection: np.ndarray
    n_actions: int
    collided: bool
    truth: Truth | None = None

    @property
    def map(self) -> np.ndarray:
        """(2, h, w) float32: obstacle probability (0.5 where unexplored) and explored (0/1)."""
        prob = 1.0 / (1.0 + np.exp(-self.logodds.astype(np.float32)))
        return np.stack([prob, self.explored.astype(np.float32)])


@runtime_checkable
class GlobalPolicy(Protocol):
    """A global policy: ``reset()`` at each episode start, ``act(obs) -> (heading [rad] world
    frame, link state estimate 0 LOS / 1 first-order NLOS / 2 higher-order NLOS / 3 outage)``.

    Optional class attributes: ``sensors`` (tuple of sensor names it needs, e.g.
    ``("target_detector",)``) and ``privileged`` (True: it reads :attr:`GlobalObservation.truth`;
    such a policy is a diagnostic of the stack, not a baseline)."""

    def reset(self) -> None: ...

    def act(self, observation: GlobalObservation) -> tuple[float, int]: ...


def has_path(wireless: np.ndarray) -> bool:
    """W(p) ``(5, 3)`` holds at least one estimated path (a finite SNR)."""
    return bool(np.isfinite(np.asarray(wireless)[:, 0]).any())


def looks_direct(wireless: np.ndarray, tolerance_deg: float) -> bool:
    """The strongest estimated path of W(p) ``(5, 3)`` looks like the direct (LOS) path: its
    arrival and departure azimuths are opposite within ``tolerance_deg`` [deg]. A reflection
    turns the departure azimuth by twice the angle to the wall, so a reflected path is opposite
    only at grazing incidence."""
    w = np.asarray(wireless, np.float64)
    if not np.isfinite(w[0]).all():
        return False
    return bool(abs((w[0, 1] - w[0, 2]) % 360.0 - 180.0) < tolerance_deg)


def observe(sim: NavSim, b: int, privileged: bool = False) -> GlobalObservation:
    """The :class:`GlobalObservation` of robot ``b`` of ``sim``."""
    truth = None
    if privileged:
        t = int(sim.target[b])
        xy = sim.true_pose[b, :2]
        ls = int(sim.scene.link_state[t, int(sim.scene.nearest_rx(xy))])
        pose = sim.true_pose[b].copy()
        dist = true_distance(sim, t)
        truth = Truth(
            pose,
            sim.scene.tx_position[t, :2].copy(),
            ls,
            dist,
            lambda ang, max_m, _p=pose: free_run(sim, _p[:2], ang, max_m),
            lambda xy, limit_m, _p=pose, _d=dist: _d.from_point(_p[:2], xy, limit_m),
        )
    return GlobalObservation(
        wireless=sim.wireless(np.array([b]))[0],
        pose=sim.est_pose[b].copy(),
        logodds=sim.logodds[b].copy(),
        explored=sim.explored[b].copy(),
        map_resolution_m=sim.lattice.resolution_m,
        map_origin_xy_m=sim.lattice.origin_xy_m,
        ranges=sim.ranges[b].copy(),
        ray_angles=sim.ray_offsets.copy(),
        detected=bool(sim.detected[b]),
        detection=sim.detection[b].copy(),
        n_actions=int(sim.n_actions[b]),
        collided=bool(sim.collided[b]),
        truth=truth,
    )
