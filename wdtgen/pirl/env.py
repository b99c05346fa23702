"""The global-step interface the PIRL trainer drives, and a minimal stand-in environment.

The trainer only needs, per global step, the wireless observation at p_t, the chosen heading, the
true positions q_0..q_K visited by the local controller until p_{t+1}, the local action count and
whether the target was reached. :class:`GlobalEnv` is that contract; :class:`StandinGlobalEnv`
implements it directly on a :class:`~wdtgen.nav.scene.WirelessScene` with a deliberately simple
local controller (no mapping, no pose noise): it is the fast environment of the unit tests and the
fallback when the full hierarchical navigation env is not used. :class:`TaskGeometry` holds the
true geodesic distance and the best-SNR directions the rewards need (training-time knowledge from
the digital twin, never observed by the policy).

Stand-in local controller (per global step, at most ``local_steps`` actions):
1. long-term goal distance 7.5 m if the link-state estimate is higher-order NLOS, else 2.5 m;
2. turn in 10 deg actions towards the heading (quantised to 10 deg), one action each;
3. move forward 0.25 m per action along the heading; a move whose end point is closer than the
   robot radius to a wall is blocked, and the controller slides: it tries heading +-10, +-20, ...
   +-90 deg (along the wall) and takes the first free move (the action is spent either way);
4. stop at the long-term goal distance, at the action budget, or within ``success_m`` of the
   target (success, episode over); when no slide direction is free the step ends and forfeits
   its remaining actions (what the nav env does: its navigator turns on the spot until the next
   global call), so stalling against a wall costs time, not just one cheap global step; the
   episode also ends at ``max_actions``.

With ``random_start`` (a :class:`TaskGeometry` is then required) every episode starts at a
position and heading drawn from its seed among the free cells with robot clearance from which
the target is reachable and farther than 1 m; otherwise at the scene's fixed start pose.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from ..errors import ConfigError
from .features import strongest_aoa_deg, wireless_array
from .rewards import best_snr_direction


@dataclass(frozen=True)
class GlobalStep:
    """Outcome of one global step.

    observation   dict with ``"wireless"`` (5, 3) W(p_{t+1}) (and what else the env gives)
    path_xy       (K+1, 2) true positions q_0 = p_t .. q_K = p_{t+1} [m]
    n_actions     local actions spent in this step
    done          the episode is over (success or action cap)
    success       the target was reached
    """

    observation: dict
    path_xy: np.ndarray
    n_actions: int
    done: bool
    success: bool


class GlobalEnv(Protocol):
    """A navigation task at the global-policy level (one map, one target per episode)."""

    scene: object  # wdtgen.nav.scene.WirelessScene

    def reset(self, tx: int, seed: int) -> dict:
        """Start an episode towards target ``tx`` with a seed; returns the first observation."""
        ...

    def step(self, heading_rad: float, link_state_estimate: int) -> GlobalStep: ...

    @property
    def true_xy(self) -> np.ndarray:
        """(2,) true position [m] (for the rewards only)."""
        ...


class TaskGeometry:
    """True geodesic distance to each target and the best-SNR direction, cached per target."""

    def __init__(self, scene, snr_range_m: float = 7.5, snr_step_deg: float = 10.0,
                 snr_floor_db: float = -10.0):  # fmt: skip
        self.scene = scene
        self.snr_args = (snr_range_m, snr_step_deg, snr_floor_db)
        self._dist: dict[int, np.ndarray] = {}
        self._starts: dict[tuple[int, float], tuple[np.ndarray, np.ndarray]] = {}

    def distance_field(self, tx: int) -> np.ndarray:
        """(H, W) geodesic distance [m] to target ``tx`` on the true floorplan (inf unreachable)."""
        if tx not in self._dist:
            from ..nav.grid import geodesic_distance

            sc = self.scene
            r, c = sc.world_to_cell(sc.tx_position[tx, :2])
            goal = np.zeros(sc.shape, bool)
            H, W = sc.shape
            goal[int(np.clip(r, 0, H - 1)), int(np.clip(c, 0, W - 1))] = True
            if not (sc.free & goal).any():  # target on a wall cell: nearest free cell
                rr, cc = np.nonzero(sc.free)
                k = np.argmin((rr - r) ** 2 + (cc - c) ** 2)
                goal[:] = False
                goal[rr[k], cc[k]] = True
            self._dist[tx] = geodesic_distance(sc.free, goal, sc.resolution_m)
        return self._dist[tx]

    def distance(self, tx: int, xy) -> np.ndarray:
        """(...,) geodesic distance [m] from world points ``xy (..., 2)`` to target ``tx``."""
        d = self.distance_field(tx)
        r, c = self.scene.world_to_cell(np.asarray(xy, np.float64))
        H, W = d.shape
        return d[np.clip(r, 0, H - 1), np.clip(c, 0, W - 1)]

    def link_states(self, tx: int, xy) -> np.ndarray:
        """(...,) true link state at the RX points nearest ``xy (..., 2)``."""
        return self.scene.link_state[tx, self.scene.nearest_rx(np.asarray(xy, np.float64))]

    def start_cells(self, tx: int, radius_m: float) -> tuple[np.ndarray, np.ndarray]:
        """(rows, cols) of the random-start cells of target ``tx``: free, with ``radius_m``
        clearance, the target reachable and more than 1 m away (geodesic)."""
        key = (int(tx), float(radius_m))
        if key not in self._starts:
            sc = self.scene
            d = self.distance_field(tx)
            ok = sc.free & (sc.clearance_m >= radius_m) & np.isfinite(d) & (d > 1.0)
            if not ok.any():
                raise ConfigError(f"{sc.name}: no free start cell reaches target {tx}")
            self._starts[key] = np.nonzero(ok)
        return self._starts[key]

    def random_start(self, tx: int, seed: int, radius_m: float) -> np.ndarray:
        """(3,) start pose (x [m], y [m], heading [rad]) drawn from ``seed`` among
        :meth:`start_cells`."""
        rng = np.random.default_rng(np.random.SeedSequence([int(seed) % 2**63, 0x57A2]))
        rows, cols = self.start_cells(tx, radius_m)
        k = int(rng.integers(rows.size))
        xy = self.scene.cell_to_world(rows[k], cols[k]).astype(np.float64)
        return np.array([xy[0], xy[1], rng.uniform(-np.pi, np.pi)])

    def nu(self, tx: int, xy) -> float:
        """Best-SNR direction [rad] at ``xy (2,)``."""
        r, s, f = self.snr_args
        return float(best_snr_direction(self.scene, tx, np.asarray(xy)[None], r, s, f)[0][0])


def observation_aoa_rad(observation) -> float:
    """Strongest estimated AoA [rad] of an observation (NaN when no path)."""
    return float(np.radians(strongest_aoa_deg(wireless_array(observation))))


class StandinGlobalEnv:
    """Minimal global-step environment on a scene (module docstring): deterministic, no noise."""

    def __init__(
        self,
        scene,
        local_steps: int = 50,
        max_actions: int = 2000,
        forward_m: float = 0.25,
        turn_deg: float = 10.0,
        success_m: float = 0.5,
        goal_m: tuple[float, float] = (2.5, 7.5),
        robot_radius_m: float = 0.18,
        random_start: bool = False,
        geometry: TaskGeometry | None = None,
    ):
        if local_steps < 1 or max_actions < 1:
            raise ConfigError("local_steps and max_actions must be >= 1")
        if random_start and geometry is None:
            raise ConfigError("random_start needs the TaskGeometry of the scene")
        self.random_start, self.geometry = bool(random_start), geometry
        self.scene = scene
        self.local_steps, self.max_actions = int(local_steps), int(max_actions)
        self.forward_m, self.turn_rad = float(forward_m), np.radians(turn_deg)
        self.success_m, self.goal_m = float(success_m), tuple(goal_m)
        self.radius = float(robot_radius_m)
        self._xy = np.zeros(2)
        self._heading = 0.0
        self.tx = 0
        self.n_actions = 0

    @property
    def true_xy(self) -> np.ndarray:
        return self._xy.copy()

    def _obs(self) -> dict:
        w = self.scene.wireless(np.int64(self.tx), self._xy)
        return {"wireless": w, "pose_estimate": np.array([*self._xy, self._heading])}

    def _ok(self, xy: np.ndarray) -> bool:
        r, c = self.scene.world_to_cell(xy)
        H, W = self.scene.shape
        if not (0 <= r < H and 0 <= c < W):
            return False
        return bool(self.scene.free[r, c] and self.scene.clearance_m[r, c] >= self.radius)

    def _at_target(self) -> bool:
        return bool(np.hypot(*(self._xy - self.scene.tx_position[self.tx, :2])) <= self.success_m)

    def reset(self, tx: int, seed: int = 0) -> dict:
        if not 0 <= tx < self.scene.n_tx:
            raise ConfigError(f"target {tx} outside 0..{self.scene.n_tx - 1}")
        self.tx = int(tx)
        if self.random_start:
            pose = self.geometry.random_start(self.tx, seed, self.radius)
            self._xy, self._heading = pose[:2].copy(), float(pose[2])
        else:
            self._xy = np.asarray(self.scene.start_pose[:2], np.float64).copy()
            self._heading = float(self.scene.start_pose[2])
        self.n_actions = 0
        return self._obs()

    def step(self, heading_rad: float, link_state_estimate: int) -> GlobalStep:
        goal = self.goal_m[1] if int(link_state_estimate) >= 2 else self.goal_m[0]
        h = np.round(float(heading_rad) / self.turn_rad) * self.turn_rad
        budget = min(self.local_steps, self.max_actions - self.n_actions)
        n_turn = int(round(abs((h - self._heading + np.pi) % (2 * np.pi) - np.pi) / self.turn_rad))
        used = min(n_turn, budget)
        if used == n_turn:
            self._heading = float((h + np.pi) % (2 * np.pi) - np.pi)
        path = [self._xy.copy()]
        moved, success = 0.0, self._at_target()
        slides = [0.0] + [s * k * self.turn_rad for k in range(1, 10) for s in (1, -1)]
        while used < budget and moved < goal - 1e-9 and not success:
            used += 1
            for ds in slides:
                a = self._heading + ds
                q = self._xy + self.forward_m * np.array([np.cos(a), np.sin(a)])
                if self._ok(q) and self._ok(0.5 * (q + self._xy)):
                    self._xy = q
                    moved += self.forward_m
                    path.append(q.copy())
                    break
            else:  # blocked in every slide direction: the rest of the budget is forfeited
                used = budget
                break
            success = self._at_target()
        self.n_actions += used
        done = success or self.n_actions >= self.max_actions
        return GlobalStep(self._obs(), np.array(path), used, bool(done), bool(success))


class NavGlobalEnv:
    """:class:`GlobalEnv` over the full hierarchical navigation task of :mod:`wdtgen.nav`
    (:class:`wdtgen.nav.env.HierarchicalNav`: noisy actuation and odometry, range-sensor mapping,
    fast-marching planner, long-term goal 2.5 / 7.5 m). The true positions of the local steps
    are recorded from the simulator after every local action (for C_LS). ``random_start``: as
    in :class:`StandinGlobalEnv` (5 cm more clearance)."""

    def __init__(self, scene, local_steps: int = 50, max_actions: int = 2000, nav_config=None,
                 planner_config=None, random_start: bool = False,
                 geometry: TaskGeometry | None = None):  # fmt: skip
        from dataclasses import replace

        from ..nav.env import HierarchicalNav
        from ..nav.planning import PlannerConfig
        from ..nav.sim import NavConfig

        nav_cfg = replace(nav_config or NavConfig(), max_actions=int(max_actions))
        plan_cfg = replace(planner_config or PlannerConfig(), global_interval=int(local_steps))
        if random_start and geometry is None:
            raise ConfigError("random_start needs the TaskGeometry of the scene")
        self.scene = scene
        self.random_start, self.geometry = bool(random_start), geometry
        self.nav = HierarchicalNav(scene, nav_cfg, plan_cfg)
        self.max_actions = int(max_actions)
        self._trace: list[np.ndarray] = []
        sim = self.nav.sim
        step = sim.step

        def recording_step(actions, which=None):
            step(actions, which)
            self._trace.append(sim.true_pose[0, :2].copy())

        sim.step = recording_step  # instance attribute: records true positions, nothing else
        self.n_actions = 0

    @property
    def true_xy(self) -> np.ndarray:
        return self.nav.sim.true_pose[0, :2].copy()

    def reset(self, tx: int, seed: int = 0):
        self.n_actions = 0
        pose = None
        if self.random_start:
            radius = self.nav.config.robot_radius_m + 0.05  # a margin inside the sim's free space
            pose = self.geometry.random_start(int(tx), seed, radius)
        return self.nav.reset(int(tx), int(seed) % (2**31), start_pose=pose)

    def step(self, heading_rad: float, link_state_estimate: int) -> GlobalStep:
        self._trace = [self.true_xy]
        obs, n, success, truncated, info = self.nav.step(float(heading_rad),
                                                         int(link_state_estimate))  # fmt: skip
        self.n_actions = int(info["n_actions"])
        done = bool(success or truncated or self.n_actions >= self.max_actions)
        return GlobalStep(obs, np.array(self._trace), int(n), done, bool(success))
