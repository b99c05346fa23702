"""The navigation simulator's action codes and configuration (:class:`NavConfig`, the documented
defaults in :data:`DEFAULT_NAV`).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

from ..errors import ConfigError
from ..validate import check_int, check_number
from .scene import WirelessScene

FORWARD, TURN_LEFT, TURN_RIGHT = 0, 1, 2
ACTION_NAMES = ("forward", "turn_left", "turn_right")


@dataclass(frozen=True)
class NavConfig:
    """Robot, sensors, mapping and episode settings (lengths [m], angles [deg]).

    forward_m / turn_deg           action sizes (0.25 m, 10 deg)
    robot_radius_m                 collision disc radius (0.10 m, Habitat's default agent)
    navigable_margin_m             erosion the floorplan's free cells already have for an agent;
                                   None: the scene's (0.1 m for Habitat top-down maps, else 0).
                                   The robot centre may stand where the clearance to non-free
                                   cell centres is at least max(radius - margin + res / 2, res)
    slide                          a blocked forward step slides along the wall (True, as
                                   Habitat's allow_sliding)
    actuation_noise                add Gaussian actuation noise (default True):
      forward_sigma_m              on the forward distance (0.02 m)
      forward_heading_sigma_deg    heading drift while moving forward (1 deg)
      turn_sigma_deg               on each turn (1 deg)
    odometry_noise                 add Gaussian odometry noise to the measured motion (True):
      odom_sigma_m                 per forward action (0.01 m, along and across)
      odom_heading_sigma_deg       per action (0.5 deg)
    scan_matching                  correct the odometry by matching each scan to the map (True)
    fov_deg / range_m / n_rays     range sensor (90 deg, 4 m, 37 rays); range_sigma_m its noise (0)
    map_resolution_m / map_margin_m  estimated map cell (0.05 m) and margin around the floorplan
    logodds_hit / logodds_free / logodds_clamp  occupancy update (0.85, 0.4, 4)
    surface_gap_m                  neighbouring rays' end points closer than this are joined by
                                   an obstacle segment (0.3 m; 0 = off), as a depth image's
                                   surface: walls map without gaps between the rays
    target_detector                the camera-like target detector (off; the vision baseline's
                                   sensor): the target is detected when it is within
      detector_fov_deg             the field of view (90 deg) and
      detector_range_m             the range limit (5 m) with an unobstructed line of sight on
                                   the floorplan; it reports range and bearing
    success_radius_m / max_actions episode end (0.5 m, 2000 actions)
    """

    forward_m: float = 0.25
    turn_deg: float = 10.0
    robot_radius_m: float = 0.10
    navigable_margin_m: float | None = None
    slide: bool = True
    actuation_noise: bool = True
    forward_sigma_m: float = 0.02
    forward_heading_sigma_deg: float = 1.0
    turn_sigma_deg: float = 1.0
    odometry_noise: bool = True
    odom_sigma_m: float = 0.01
    odom_heading_sigma_deg: float = 0.5
    scan_matching: bool = True
    fov_deg: float = 90.0
    range_m: float = 4.0
    n_rays: int = 37
    range_sigma_m: float = 0.0
    map_resolution_m: float = 0.05
    map_margin_m: float = 1.0
    logodds_hit: float = 0.85
    logodds_free: float = 0.4
    logodds_clamp: float = 4.0
    surface_gap_m: float = 0.3
    target_detector: bool = False
    detector_fov_deg: float = 90.0
    detector_range_m: float = 5.0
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
            "detector_fov_deg",
            "detector_range_m",
            "success_radius_m",
        )
        for name in positive:
            check_number(f"nav.{name}", getattr(self, name), lo=0.0, lo_open=True)
        for name in (
            "forward_sigma_m",
            "forward_heading_sigma_deg",
            "turn_sigma_deg",
            "odom_sigma_m",
            "odom_heading_sigma_deg",
            "range_sigma_m",
            "map_margin_m",
            "surface_gap_m",
        ):
            check_number(f"nav.{name}", getattr(self, name), lo=0.0)
        if self.navigable_margin_m is not None:
            check_number("nav.navigable_margin_m", self.navigable_margin_m, lo=0.0, unit="m")
        check_int("nav.n_rays", self.n_rays, lo=1)
        check_int("nav.max_actions", self.max_actions, lo=1)
        if self.fov_deg > 360 or self.detector_fov_deg > 360:
            raise ConfigError("nav config: fov_deg and detector_fov_deg must be <= 360")
        if self.map_resolution_m > 0.10 + 1e-12:
            raise ConfigError(
                f"nav config: map_resolution_m must be <= 0.10 m (narrow doors close on coarser "
                f"maps), got {self.map_resolution_m}"
            )

    def to_dict(self) -> dict:
        return asdict(self)

    def noise_free(self) -> NavConfig:
        """The same configuration without actuation, odometry and range noise."""
        return replace(self, actuation_noise=False, odometry_noise=False, range_sigma_m=0.0)

    def margin_for(self, scene: WirelessScene) -> float:
        """The navigable margin [m] in force on ``scene``."""
        m = self.navigable_margin_m
        return scene.navigable_margin_m if m is None else float(m)

    def required_clearance_m(self, scene: WirelessScene) -> float:
        """Clearance [m] from non-free cell centres the robot centre needs on ``scene``."""
        res = scene.resolution_m
        return max(self.robot_radius_m - self.margin_for(scene) + 0.5 * res, res)


#: The documented defaults.
DEFAULT_NAV = NavConfig()
