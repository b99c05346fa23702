"""The batched navigation simulator: motion with collision, odometry, pose estimation, range
sensor, mapping and the optional target detector.

:class:`NavSim` steps ``B`` robots in one :class:`~wdtgen.nav.scene.WirelessScene` at once (each
with its own target and seeded noise), all in numpy over the batch: the Gymnasium environment is
``B = 1``, evaluation and training batch seeds. The true pose is physics; the agent sees only its
pose estimate (odometry corrected by scan matching, :mod:`wdtgen.nav.localization`), the range
scan, the wireless measurement and the map built from the scans at the *estimated* pose (so pose
error shows up as map error, as with a real SLAM). The target detector (a camera-like sensor for
the vision baseline) is off unless ``NavConfig.target_detector`` is set.
"""

from __future__ import annotations

import numpy as np

from ..constants import wrap_rad
from ..errors import ConfigError
from ..lattice import Lattice
from .grid import DenseRayCaster, line_of_sight
from .localization import match_scans
from .raster import cast_rays, integrate_scans
from .scene import WirelessScene
from .sim_config import DEFAULT_NAV, FORWARD, TURN_LEFT, TURN_RIGHT, NavConfig


def map_lattice(scene: WirelessScene, config: NavConfig) -> Lattice:
    """The estimated map's lattice: ``map_resolution_m`` cells aligned to multiples of the
    resolution, covering the floorplan plus ``map_margin_m``."""
    return Lattice.covering(scene.extent_xy_m(), config.map_resolution_m, config.map_margin_m)


class NavSim:
    """``B`` robots in one scene. Arrays (B = batch):

    true_pose (B, 3) / est_pose (B, 3)  (x [m], y [m], heading [rad]); the true pose is hidden
    target (B,) int64 target (TX) index; n_actions (B,); path_length_m (B,) travelled [m]
    logodds (B, h, w) float32 occupancy log-odds; explored (B, h, w) bool
    ranges (B, n_rays) last range scan [m]; collided (B,) last action hit an obstacle;
    last_step_m (B,) distance the last action moved the robot [m]
    detected (B,) bool / detection (B, 2) (range [m], bearing [rad] robot frame): the target
    detector's last output (always False without ``config.target_detector``)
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
        self.required_clearance_m = config.required_clearance_m(scene)
        #: (H+2, W+2) bool cells where the robot centre may be (padded by one blocked cell)
        self.allowed = np.pad(
            scene.clearance_m >= self.required_clearance_m - 1e-9, 1, constant_values=False
        )
        gr, gc = np.gradient(scene.clearance_m)
        self._grad_x, self._grad_y = gc, -gr  # world-frame gradient of the clearance
        self.lattice = map_lattice(scene, config)
        h, w = self.lattice.shape
        half = np.radians(config.fov_deg) / 2
        n = config.n_rays
        self.ray_offsets = np.linspace(-half, half, n) if n > 1 else np.zeros(1)
        self.caster = DenseRayCaster(
            scene.free, res, scene.origin_xy_m, config.range_m, step_m=0.5 * res
        )
        #: a ray's end point lies this far past the measured range: on the first blocked sample
        self.hit_offset_m = 0.5 * self.caster.step_m
        self.true_pose = np.zeros((self.B, 3))
        self.est_pose = np.zeros((self.B, 3))
        self.target = np.zeros(self.B, np.int64)
        self.n_actions = np.zeros(self.B, np.int64)
        self.path_length_m = np.zeros(self.B)
        self.collided = np.zeros(self.B, bool)
        self.last_step_m = np.zeros(self.B)
        self.logodds = np.zeros((self.B, h, w), np.float32)
        self.explored = np.zeros((self.B, h, w), bool)
        self._stamp = np.zeros((self.B, h, w), np.int64)  # last scan that touched a cell
        self._scan_tag = 0
        self.ranges = np.zeros((self.B, n))
        self.detected = np.zeros(self.B, bool)
        self.detection = np.zeros((self.B, 2))
        self._noise = np.zeros((self.B, config.max_actions + 1, 4))
        self._range_noise = np.zeros((self.B, config.max_actions + 1, n))

    @property
    def geom(self) -> Lattice:
        """The estimated map's lattice (alias of :attr:`lattice`)."""
        return self.lattice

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
        start = np.broadcast_to(start, (len(which), 3))
        if not self._allowed(start[:, :2]).all():
            raise ConfigError(
                f"{self.scene.name}: a start pose lies where a robot of radius "
                f"{cfg.robot_radius_m} m cannot stand (clearance "
                f"{self.required_clearance_m:.3f} m needed)"
            )
        self.true_pose[which] = start
        self.est_pose[which] = start
        self.target[which] = targets
        self.n_actions[which] = 0
        self.path_length_m[which] = 0.0
        self.collided[which] = False
        self.last_step_m[which] = 0.0
        self.logodds[which] = 0.0
        self.explored[which] = False
        self._stamp[which] = 0
        self.sense(which)

    # --- physics --------------------------------------------------------------------------
    def _allowed(self, xy: np.ndarray) -> np.ndarray:
        r, c = self.scene.world_to_cell(xy)
        H, W = self.scene.shape
        return self.allowed[np.clip(r + 1, 0, H + 1), np.clip(c + 1, 0, W + 1)]

    def allowed_at(self, xy: np.ndarray) -> np.ndarray:
        """(...,) bool: the robot centre may stand at world points ``xy (..., 2)``."""
        return self._allowed(np.asarray(xy, np.float64))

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
        then sense, localise and map."""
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
        self.true_pose[which, 2] = wrap_rad(pose[:, 2] + dth)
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
        self.est_pose[which, 2] = wrap_rad(est[:, 2] + m_dth)
        self.n_actions[which] += 1
        self.sense(which, localise=cfg.scan_matching and self.mapping)

    # --- sensing, localisation and mapping ------------------------------------------------
    def sense(self, which: np.ndarray, localise: bool = False) -> None:
        """Range scan from the true pose, the pose estimate corrected against the map
        (``localise``), the map update at the estimated pose, and the target detector."""
        cfg = self.config
        pose = self.true_pose[which]
        k, n = len(which), cfg.n_rays
        angles = pose[:, 2:3] + self.ray_offsets[None, :]
        xy = np.repeat(pose[:, None, :2], n, axis=1)
        scan = cast_rays(self.caster, xy.reshape(-1, 2), angles.ravel()).reshape(k, n)
        if cfg.range_sigma_m > 0:
            kk = np.minimum(self.n_actions[which], cfg.max_actions)
            scan = np.clip(scan + cfg.range_sigma_m * self._range_noise[which, kk], 0, cfg.range_m)
        self.ranges[which] = scan
        hit = scan < cfg.range_m - 1e-6
        if localise:
            self.est_pose[which] = match_scans(
                self.logodds,
                which,
                self.est_pose[which],
                scan + self.hit_offset_m,
                hit,
                self.ray_offsets,
                self.lattice.origin_xy_m,
                self.lattice.resolution_m,
                cfg.logodds_clamp,
            )
            self.est_pose[which, 2] = wrap_rad(self.est_pose[which, 2])
        if cfg.target_detector:
            self._detect(which)
        if self.mapping:
            self._update_map(which, scan, hit)

    def _detect(self, which: np.ndarray) -> None:
        """Camera-like target detection: within the detector's field of view and range, with an
        unobstructed line of sight on the floorplan (true geometry: what the camera sees)."""
        cfg, sc = self.config, self.scene
        pose = self.true_pose[which]
        tgt = sc.tx_position[self.target[which], :2]
        rel = tgt - pose[:, :2]
        dist = np.hypot(rel[:, 0], rel[:, 1])
        bearing = wrap_rad(np.arctan2(rel[:, 1], rel[:, 0]) - pose[:, 2])
        cand = (np.abs(bearing) <= np.radians(cfg.detector_fov_deg) / 2 + 1e-9) & (
            dist <= cfg.detector_range_m
        )
        seen = np.zeros(len(which), bool)
        if cand.any():
            seen[cand] = line_of_sight(
                sc.free,
                sc.resolution_m,
                sc.origin_xy_m,
                pose[cand, :2],
                tgt[cand],
                step_m=0.5 * sc.resolution_m,
            )
        self.detected[which] = seen
        self.detection[which] = np.where(seen[:, None], np.stack([dist, bearing], axis=1), 0.0)

    def _update_map(self, which: np.ndarray, scan: np.ndarray, hit: np.ndarray) -> None:
        """Log-odds update at the estimated pose (:func:`wdtgen.nav.raster.integrate_scans`):
        cells along each ray up to half a cell short of the measured range get
        ``-logodds_free`` once per scan, the cell of a return and the surface between
        neighbouring returns ``+logodds_hit`` once per scan; all are marked explored."""
        cfg, g = self.config, self.lattice
        k = len(which)
        tags = self._scan_tag + 2 * np.arange(k, dtype=np.int64)[:, None] + np.array([1, 2])
        self._scan_tag += 2 * k
        integrate_scans(
            self.logodds,
            self.explored,
            self._stamp,
            which,
            self.est_pose[which],
            scan,
            hit,
            self.ray_offsets,
            g.origin_xy_m,
            g.resolution_m,
            self.hit_offset_m,
            cfg.logodds_free,
            cfg.logodds_hit,
            cfg.logodds_clamp,
            cfg.surface_gap_m,
            tags,
        )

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

    def pose_error(self, which: np.ndarray | None = None) -> np.ndarray:
        """(k,) distance [m] between the estimated and the true position."""
        which = np.arange(self.B) if which is None else np.asarray(which, np.int64)
        d = self.est_pose[which, :2] - self.true_pose[which, :2]
        return np.hypot(d[:, 0], d[:, 1])

    def success(self, which: np.ndarray | None = None) -> np.ndarray:
        return self.distance_to_target(which) <= self.config.success_radius_m
