"""The batched navigation simulator: motion with collision, odometry, range sensor, mapping.

:class:`NavSim` steps ``B`` robots in one :class:`~wdtgen.nav.scene.WirelessScene` at once (each
with its own target and seeded noise), all in numpy over the batch: the Gymnasium environment is
``B = 1``, the evaluation and the benchmark batch seeds. The true pose is physics; the agent
sees only the noisy odometry pose, the range scan, the wireless measurement and the map built
from the scan at the *estimated* pose (so pose drift shows up as map error, as with a real SLAM).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from ..errors import ConfigError
from .grid import DenseRayCaster, cells
from .scene import WirelessScene

FORWARD, TURN_LEFT, TURN_RIGHT = 0, 1, 2
ACTION_NAMES = ("forward", "turn_left", "turn_right")


@dataclass(frozen=True)
class NavConfig:
    """Robot, sensors, mapping and episode settings (lengths [m], angles [deg]).

    forward_m / turn_deg           action sizes (0.25 m, 10 deg)
    robot_radius_m                 collision disc radius (0.18 m, a LoCoBot-sized base)
    slide                          a blocked forward step slides along the wall (True, as
                                   Habitat's allow_sliding)
    actuation_noise                add Gaussian actuation noise (default True):
      forward_sigma_m              on the forward distance (0.02 m)
      forward_heading_sigma_deg    heading drift while moving forward (1 deg)
      turn_sigma_deg               on each turn (1 deg)
    odometry_noise                 add Gaussian odometry noise to the measured motion (True):
      odom_sigma_m                 per forward action (0.01 m, along and across)
      odom_heading_sigma_deg       per action (0.5 deg)
    fov_deg / range_m / n_rays     range sensor (90 deg, 4 m, 25 rays); range_sigma_m its noise (0)
    map_resolution_m / map_margin_m  estimated map cell (0.25 m) and margin around the floorplan
    logodds_hit / logodds_free / logodds_clamp  occupancy update (0.85, 0.4, 4)
    success_radius_m / max_actions episode end (0.5 m, 2000 actions)
    """

    forward_m: float = 0.25
    turn_deg: float = 10.0
    robot_radius_m: float = 0.18
    slide: bool = True
    actuation_noise: bool = True
    forward_sigma_m: float = 0.02
    forward_heading_sigma_deg: float = 1.0
    turn_sigma_deg: float = 1.0
    odometry_noise: bool = True
    odom_sigma_m: float = 0.01
    odom_heading_sigma_deg: float = 0.5
    fov_deg: float = 90.0
    range_m: float = 4.0
    n_rays: int = 25
    range_sigma_m: float = 0.0
    map_resolution_m: float = 0.25
    map_margin_m: float = 1.0
    logodds_hit: float = 0.85
    logodds_free: float = 0.4
    logodds_clamp: float = 4.0
    success_radius_m: float = 0.5
    max_actions: int = 2000

    def __post_init__(self) -> None:
        positive = (
            "forward_m",
            "turn_deg",
            "robot_radius_m",
            "fov_deg",
            "range_m",
            "map_resolution_m",
            "logodds_hit",
            "logodds_free",
            "logodds_clamp",
            "success_radius_m",
        )
        for name in positive:
            v = getattr(self, name)
            if not (isinstance(v, int | float) and np.isfinite(v) and v > 0):
                raise ConfigError(f"nav config: {name} must be a number > 0, got {v!r}")
        for name in (
            "forward_sigma_m",
            "forward_heading_sigma_deg",
            "turn_sigma_deg",
            "odom_sigma_m",
            "odom_heading_sigma_deg",
            "range_sigma_m",
            "map_margin_m",
        ):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and np.isfinite(v) and v >= 0):
                raise ConfigError(f"nav config: {name} must be a number >= 0, got {v!r}")
        if not (isinstance(self.n_rays, int) and self.n_rays >= 1):
            raise ConfigError(f"nav config: n_rays must be an integer >= 1, got {self.n_rays!r}")
        if not (isinstance(self.max_actions, int) and self.max_actions >= 1):
            raise ConfigError(f"nav config: max_actions must be >= 1, got {self.max_actions!r}")
        if self.fov_deg > 360:
            raise ConfigError(f"nav config: fov_deg must be <= 360, got {self.fov_deg}")

    def to_dict(self) -> dict:
        return asdict(self)

    def noise_free(self) -> NavConfig:
        """The same configuration without actuation, odometry and range noise."""
        from dataclasses import replace

        return replace(self, actuation_noise=False, odometry_noise=False, range_sigma_m=0.0)


#: The documented defaults.
DEFAULT_NAV = NavConfig()


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Angles [rad] wrapped into [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


class MapGeometry:
    """The estimated map's lattice: ``(rows, cols)`` cells of ``resolution_m`` covering the
    floorplan plus a margin; cell (r, c) centre at x = ox + c * res, y = oy - r * res."""

    def __init__(self, scene: WirelessScene, resolution_m: float, margin_m: float):
        x0, x1, y0, y1 = scene.extent_xy_m()
        res = float(resolution_m)
        c0 = int(np.floor((x0 - margin_m) / res))
        c1 = int(np.ceil((x1 + margin_m) / res))
        r0 = int(np.floor((-y1 - margin_m) / res))
        r1 = int(np.ceil((-y0 + margin_m) / res))
        self.resolution_m = res
        self.origin_xy_m = (c0 * res, -r0 * res)
        self.shape = (r1 - r0 + 1, c1 - c0 + 1)

    def cells(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return cells(xy, self.resolution_m, self.origin_xy_m)

    def centre(self, r, c) -> np.ndarray:
        res, (ox, oy) = self.resolution_m, self.origin_xy_m
        return np.stack([ox + np.asarray(c) * res, oy - np.asarray(r) * res], axis=-1)


class NavSim:
    """``B`` robots in one scene. Arrays (B = batch):

    true_pose (B, 3) / est_pose (B, 3)  (x [m], y [m], heading [rad]); the true pose is hidden
    target (B,) int64 target (TX) index; n_actions (B,); path_length_m (B,) travelled [m]
    logodds (B, h, w) float32 occupancy log-odds; explored (B, h, w) bool
    ranges (B, n_rays) last range scan [m]; collided (B,) last action hit an obstacle;
    last_step_m (B,) distance the last action moved the robot [m]
    """

    def __init__(
        self,
        scene: WirelessScene,
        config: NavConfig = DEFAULT_NAV,
        batch: int = 1,
        mapping: bool = True,
    ):
        self.scene, self.config, self.B, self.mapping = scene, config, int(batch), mapping
        res = scene.resolution_m
        margin = config.robot_radius_m + 0.5 * res
        if margin <= np.sqrt(2.0) * res:
            raise ConfigError(
                f"robot radius {config.robot_radius_m} m is too small for the {res} m floorplan "
                f"grid: it must exceed {np.sqrt(2.0) * res - 0.5 * res:.3f} m so that collision "
                "checks cannot step through a wall"
            )
        #: (H+2, W+2) bool cells where the robot centre may be (padded by one blocked cell)
        self.allowed = np.pad(scene.clearance_m >= margin, 1, constant_values=False)
        gr, gc = np.gradient(scene.clearance_m)
        self._grad_x, self._grad_y = gc, -gr  # world-frame gradient of the clearance
        self.geom = MapGeometry(scene, config.map_resolution_m, config.map_margin_m)
        h, w = self.geom.shape
        half = np.radians(config.fov_deg) / 2
        n = config.n_rays
        self.ray_offsets = np.linspace(-half, half, n) if n > 1 else np.zeros(1)
        self.caster = DenseRayCaster(scene.free, res, scene.origin_xy_m, config.range_m)
        step = 0.5 * config.map_resolution_m
        self._free_t = np.arange(0.0, config.range_m + 1e-9, step)
        self._free_t32 = self._free_t.astype(np.float32)
        inv = 1.0 / config.map_resolution_m
        self._ray_u = (np.cos(self.ray_offsets)[:, None] * self._free_t * inv).astype(np.float32)
        self._ray_v = (np.sin(self.ray_offsets)[:, None] * self._free_t * inv).astype(np.float32)
        self.true_pose = np.zeros((self.B, 3))
        self.est_pose = np.zeros((self.B, 3))
        self.target = np.zeros(self.B, np.int64)
        self.n_actions = np.zeros(self.B, np.int64)
        self.path_length_m = np.zeros(self.B)
        self.collided = np.zeros(self.B, bool)
        self.last_step_m = np.zeros(self.B)
        self.logodds = np.zeros((self.B, h, w), np.float32)
        self.explored = np.zeros((self.B, h, w), bool)
        self.ranges = np.zeros((self.B, n))
        self.target_seen = np.zeros(self.B, bool)
        self.target_polar = np.zeros((self.B, 2))
        self._noise = np.zeros((self.B, config.max_actions + 1, 4))
        self._range_noise = np.zeros((self.B, config.max_actions + 1, n))

    # --- episode --------------------------------------------------------------------------
    def reset(
        self,
        targets: np.ndarray,
        seeds: np.ndarray,
        which: np.ndarray | None = None,
        start_poses: np.ndarray | None = None,
    ) -> None:
        """Start episodes for robots ``which`` (default all) with targets ``(k,)`` and integer
        seeds ``(k,)``: pose at the scene's start (or ``start_poses (k, 3)``: x [m], y [m],
        heading [rad]), empty map, noise drawn from the seed."""
        which = np.arange(self.B) if which is None else np.asarray(which, np.int64)
        targets = np.broadcast_to(np.asarray(targets, np.int64), which.shape)
        seeds = np.broadcast_to(np.asarray(seeds), which.shape)
        cfg = self.config
        for b, t, s in zip(which, targets, seeds, strict=True):
            if not 0 <= t < self.scene.n_tx:
                raise ConfigError(f"target {t} outside 0..{self.scene.n_tx - 1}")
            rng = np.random.default_rng(np.random.SeedSequence([int(s), 0x4E41]))
            self._noise[b] = rng.standard_normal(self._noise.shape[1:])
            if cfg.range_sigma_m > 0:
                self._range_noise[b] = rng.standard_normal(self._range_noise.shape[1:])
        start = self.scene.start_pose if start_poses is None else np.asarray(start_poses)
        self.true_pose[which] = start
        self.est_pose[which] = start
        self.target[which] = targets
        self.n_actions[which] = 0
        self.path_length_m[which] = 0.0
        self.collided[which] = False
        self.last_step_m[which] = 0.0
        self.logodds[which] = 0.0
        self.explored[which] = False
        self.sense(which)

    # --- physics --------------------------------------------------------------------------
    def _allowed(self, xy: np.ndarray) -> np.ndarray:
        r, c = self.scene.world_to_cell(xy)
        H, W = self.scene.shape
        return self.allowed[np.clip(r + 1, 0, H + 1), np.clip(c + 1, 0, W + 1)]

    def _slide(self, xy: np.ndarray, u: np.ndarray, remaining: np.ndarray) -> np.ndarray:
        """Continue a blocked forward step along the wall: the remaining distance times the
        tangential part of the heading (the heading minus its component along the clearance
        gradient), checked at the same sub-steps; (k, 2) end positions."""
        r, c = self.scene.world_to_cell(xy)
        H, W = self.scene.shape
        r, c = np.clip(r, 0, H - 1), np.clip(c, 0, W - 1)
        n = np.stack([self._grad_x[r, c], self._grad_y[r, c]], axis=-1)
        norm = np.hypot(n[:, 0], n[:, 1])
        n = np.where(norm[:, None] > 1e-9, n / np.maximum(norm, 1e-9)[:, None], 0.0)
        into = np.minimum((u * n).sum(axis=1), 0.0)  # only the part pushing into the wall
        t = u - into[:, None] * n
        length = remaining * np.hypot(t[:, 0], t[:, 1])
        t_hat = t / np.maximum(np.hypot(t[:, 0], t[:, 1]), 1e-9)[:, None]
        n_sub = max(1, int(np.ceil(self.config.forward_m / (0.5 * self.scene.resolution_m))))
        frac = np.arange(1, n_sub + 1) / n_sub
        sub = xy[:, None, :] + (length[:, None, None] * frac[None, :, None]) * t_hat[:, None, :]
        ok = self._allowed(sub)
        good = np.where(ok.all(axis=1), n_sub, np.argmin(ok, axis=1))
        return xy + (length * good / n_sub)[:, None] * t_hat

    def step(self, actions: np.ndarray, which: np.ndarray | None = None) -> None:
        """Apply ``actions (k,)`` (0 forward, 1 turn left, 2 turn right) to robots ``which``,
        then sense (and map)."""
        which = np.arange(self.B) if which is None else np.asarray(which, np.int64)
        a = np.asarray(actions, np.int64).reshape(which.shape)
        cfg = self.config
        k = np.minimum(self.n_actions[which], cfg.max_actions)
        nz = self._noise[which, k]  # (k, 4) standard normals
        act_on = 1.0 if cfg.actuation_noise else 0.0
        odo_on = 1.0 if cfg.odometry_noise else 0.0
        fwd = a == FORWARD
        turn = np.where(a == TURN_LEFT, 1.0, np.where(a == TURN_RIGHT, -1.0, 0.0))
        turn_rad = np.radians(cfg.turn_deg)
        pose = self.true_pose[which]
        # true motion
        dth = turn * (turn_rad + act_on * np.radians(cfg.turn_sigma_deg) * nz[:, 0])
        dth = np.where(fwd, act_on * np.radians(cfg.forward_heading_sigma_deg) * nz[:, 0], dth)
        dist = np.where(
            fwd, np.maximum(cfg.forward_m + act_on * cfg.forward_sigma_m * nz[:, 1], 0), 0
        )
        heading = pose[:, 2] + np.where(fwd, 0.5 * dth, 0.0)
        n_sub = int(
            np.ceil((cfg.forward_m + 4 * cfg.forward_sigma_m) / (0.5 * self.scene.resolution_m))
        )
        frac = np.arange(1, n_sub + 1) / n_sub
        u = np.stack([np.cos(heading), np.sin(heading)], axis=-1)
        sub = pose[:, None, :2] + (dist[:, None, None] * frac[None, :, None]) * u[:, None, :]
        ok = self._allowed(sub)  # (k, n_sub)
        first_bad = np.where(ok.all(axis=1), n_sub, np.argmin(ok, axis=1))
        moved = np.where(first_bad > 0, dist * first_bad / n_sub, 0.0)
        new_xy = pose[:, :2] + moved[:, None] * u
        bumped = fwd & (first_bad < n_sub)
        if cfg.slide and bumped.any():
            new_xy[bumped] = self._slide(new_xy[bumped], u[bumped], dist[bumped] - moved[bumped])
        step_xy = new_xy - pose[:, :2]
        self.collided[which] = bumped
        self.true_pose[which, :2] = new_xy
        self.true_pose[which, 2] = wrap_angle(pose[:, 2] + dth)
        self.last_step_m[which] = np.hypot(step_xy[:, 0], step_xy[:, 1])
        self.path_length_m[which] += self.last_step_m[which]
        # odometry: the measured motion (what the wheels did) with noise, in the robot frame
        along = step_xy[:, 0] * u[:, 0] + step_xy[:, 1] * u[:, 1]
        across = step_xy[:, 1] * u[:, 0] - step_xy[:, 0] * u[:, 1]
        est = self.est_pose[which]
        m_dth = dth + odo_on * np.radians(cfg.odom_heading_sigma_deg) * nz[:, 2]
        m_along = along + odo_on * fwd * cfg.odom_sigma_m * nz[:, 3]
        m_across = across + odo_on * fwd * cfg.odom_sigma_m * nz[:, 2]
        e_head = est[:, 2] + np.where(fwd, 0.5 * m_dth, 0.0)
        ce, se = np.cos(e_head), np.sin(e_head)
        self.est_pose[which, 0] = est[:, 0] + m_along * ce - m_across * se
        self.est_pose[which, 1] = est[:, 1] + m_along * se + m_across * ce
        self.est_pose[which, 2] = wrap_angle(est[:, 2] + m_dth)
        self.n_actions[which] += 1
        self.sense(which)

    # --- sensing and mapping --------------------------------------------------------------
    def sense(self, which: np.ndarray) -> None:
        """Range scan from the true pose (plus one ray toward the target), then the map update
        at the estimated pose."""
        cfg, sc = self.config, self.scene
        pose = self.true_pose[which]
        k, n = len(which), cfg.n_rays
        tgt = sc.tx_position[self.target[which], :2]
        rel = tgt - pose[:, :2]
        t_dist = np.hypot(rel[:, 0], rel[:, 1])
        t_bearing = wrap_angle(np.arctan2(rel[:, 1], rel[:, 0]) - pose[:, 2])
        angles = np.concatenate(
            [pose[:, 2:3] + self.ray_offsets[None, :], (pose[:, 2] + t_bearing)[:, None]], axis=1
        )
        xy = np.repeat(pose[:, None, :2], n + 1, axis=1)
        d = self.caster(xy.reshape(-1, 2), angles.ravel()).reshape(k, n + 1)
        scan = d[:, :n]
        if cfg.range_sigma_m > 0:
            kk = np.minimum(self.n_actions[which], cfg.max_actions)
            scan = np.clip(scan + cfg.range_sigma_m * self._range_noise[which, kk], 0, cfg.range_m)
        self.ranges[which] = scan
        in_fov = np.abs(t_bearing) <= np.radians(cfg.fov_deg) / 2 + 1e-9
        self.target_seen[which] = in_fov & (t_dist <= cfg.range_m) & (d[:, n] >= t_dist - 0.05)
        self.target_polar[which] = np.stack([t_dist, t_bearing], axis=1)
        if self.mapping:
            self._update_map(which, scan)

    def _update_map(self, which: np.ndarray, scan: np.ndarray) -> None:
        """Log-odds update at the estimated pose: cells along each ray up to half a cell short of
        the measured range get ``-logodds_free`` (once per scan), the end cell of a ray that hit
        something gets ``+logodds_hit``; both are marked explored. Vectorised over robots x rays
        x samples with float32 temporaries (the samples are fixed in the robot frame)."""
        cfg, g = self.config, self.geom
        h, w = g.shape
        inv = 1.0 / g.resolution_m
        est = self.est_pose[which]
        ch = np.cos(est[:, 2]).astype(np.float32)[:, None, None]
        sh = np.sin(est[:, 2]).astype(np.float32)[:, None, None]
        cx0 = ((est[:, 0] - g.origin_xy_m[0]) * inv + 0.5).astype(np.float32)[:, None, None]
        cy0 = ((g.origin_xy_m[1] - est[:, 1]) * inv + 0.5).astype(np.float32)[:, None, None]
        u, v = self._ray_u, self._ray_v  # (n, S) sample offsets / res in the robot frame
        colf = cx0 + ch * u - sh * v
        rowf = cy0 - (sh * u + ch * v)
        hit = scan < cfg.range_m - 1e-6
        limit = np.where(hit, scan - 0.5 * g.resolution_m, scan).astype(np.float32)
        keep = self._free_t32[None, None, :] <= limit[..., None]
        keep &= (colf >= 0) & (colf < w) & (rowf >= 0) & (rowf < h)
        flat = rowf.astype(np.int32) * w + colf.astype(np.int32)
        flat += (which.astype(np.int32) * (h * w))[:, None, None]
        flat_free = flat[keep]
        lo = self.logodds.reshape(-1)
        ex = self.explored.reshape(-1)
        ex[flat_free] = True
        lo[flat_free] = np.maximum(lo[flat_free] - cfg.logodds_free, -cfg.logodds_clamp)
        ang = est[:, 2:3] + self.ray_offsets[None, :]
        hc = (est[:, 0, None] + np.cos(ang) * scan - g.origin_xy_m[0]) * inv + 0.5
        hr = (g.origin_xy_m[1] - est[:, 1, None] - np.sin(ang) * scan) * inv + 0.5
        hk = hit & (hr >= 0) & (hr < h) & (hc >= 0) & (hc < w)
        flat_hit = (which[:, None] * (h * w) + hr.astype(np.int64) * w + hc.astype(np.int64))[hk]
        ex[flat_hit] = True
        lo[flat_hit] = np.minimum(lo[flat_hit] + cfg.logodds_hit, cfg.logodds_clamp)

    # --- observations ---------------------------------------------------------------------
    def obstacle_prob(self, b: int) -> np.ndarray:
        """(h, w) float32 obstacle probability of robot ``b``'s map (0.5 where unexplored)."""
        return (1.0 / (1.0 + np.exp(-self.logodds[b]))).astype(np.float32)

    def wireless(self, which: np.ndarray | None = None) -> np.ndarray:
        """(k, 5, 3) W(p) at the true positions (NaN invalid)."""
        which = np.arange(self.B) if which is None else np.asarray(which, np.int64)
        return self.scene.wireless(self.target[which], self.true_pose[which, :2])

    def distance_to_target(self, which: np.ndarray | None = None) -> np.ndarray:
        which = np.arange(self.B) if which is None else np.asarray(which, np.int64)
        d = self.scene.tx_position[self.target[which], :2] - self.true_pose[which, :2]
        return np.hypot(d[:, 0], d[:, 1])

    def success(self, which: np.ndarray | None = None) -> np.ndarray:
        return self.distance_to_target(which) <= self.config.success_radius_m
