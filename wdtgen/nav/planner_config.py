"""The planner's configuration (:class:`PlannerConfig`, shared by the
:class:`~wdtgen.nav.planning.Navigator`, the oracle agents and the baselines) and its documented
defaults.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

from ..validate import check_int, check_number


@dataclass(frozen=True)
class PlannerConfig:
    """Hierarchical planning settings (lengths [m], angles [deg]).

    global_interval        H_l: local actions of a global step unless its goal is reached (25,
                           the authors' num_local_steps; Active Neural SLAM's too)
    ltg_near_m / ltg_far_m long-term goal distance along the global heading when the link-state
                           estimate is LOS / first-order NLOS (2.5 m) or higher-order NLOS or
                           outage (7.5 m); the goal is placed at the full distance
    stg_distance_m         short-term goal distance along the path (0.25 m)
    turn_tolerance_deg     local controller dead band (15 deg)
    obstacle_threshold     obstacle probability above which a mapped cell blocks (0.5)
    inflation_m            obstacle inflation [m]; None: the robot radius minus the floorplan's
                           navigable margin (what the map is already eroded by), plus safety_m
    safety_m               extra hard inflation beyond the robot's footprint (0.05 m, a cell)
    soft_zone_m / soft_weight  optional soft zone within soft_zone_m of a mapped obstacle
                           (beyond the inflation): entering a cell there costs up to
                           1 + soft_weight times its length (0.3 m; weight 0 = off: on the
                           Gibson test maps weight 1-3 halved the collisions but did not lower
                           NPL)
    goal_tolerance_m       the long-term goal counts as reached within this distance (0.3 m)
    lookahead_m            string-pulling horizon along the path (3 m)
    replan_deviation_m     replan when the robot is farther than this from its path (0.3 m)
    escape_radius_m        obstacles within this distance define the back-out direction (0.5 m)
    escape_steps           forward actions of a back-out (2)
    narrow_penalty         the inflation zone is passable at this extra cost per cell (12), so
                           passages narrower than the inflation (common in the Gibson navigable
                           maps) are used when the way round is much longer; 0: blocked
    replan_on_inflation    replan when a new obstacle comes within the inflation radius of the
                           remaining path (True), or only when it lands on the path (False)
    detour_factor / detour_slack_m / min_progress_m  goal placement along the heading ray
                           (1.5, 0.5 m, 1.0 m; module docstring, step 2)
    end_on_signal          a global step decided without any estimated path (W(p) empty) ends
                           as soon as the receiver estimates one (reason ``signal``), as the
                           camera's first sight of the target ends V-SLAM's step (False: on
                           the 23 training-map targets with no path at the start it lowered
                           wan-aoa's median NPL 3.38 -> 3.24 but raised the mean 3.83 -> 4.16,
                           the robot dithering between weak paths and exploration;
                           docs/navigation.md)
    end_on_los             a wireless sighting ends the step, as the camera's sighting
                           (``detected``) ends V-SLAM's: a global step decided where the
                           strongest estimated path does not look direct ends (reason ``los``)
                           at the first position where it does (arrival and departure azimuths
                           opposite within ``los_tolerance_deg``, 5 deg), once the robot has
                           moved more than ``los_min_move_m`` (0.6 m, beyond the global policies'
                           0.5 m stuck rule) from where the step began; never for a robot with
                           the camera detector. Off by default: it lowers the NPL of WAN and of
                           the heading-oracle (test maps, ``wan-aoa`` 0.93 / 1.59 / 2.05 ->
                           0.93 / 1.50 / 1.87), but PIRL retrained with it lost its seed
                           agreement (LOS 0.93-1.23 over 3 seeds; docs/navigation.md)
    retract_goal           when a newly mapped obstacle blocks the path to a goal placed on the
                           heading ray, place the goal again on that ray with the current map
                           (it retracts in front of a wall just seen instead of being reached
                           round it through unexplored rooms; planning module, step 5)
    """

    global_interval: int = 25
    ltg_near_m: float = 2.5
    ltg_far_m: float = 7.5
    stg_distance_m: float = 0.25
    turn_tolerance_deg: float = 15.0
    obstacle_threshold: float = 0.5
    inflation_m: float | None = None
    safety_m: float = 0.05
    soft_zone_m: float = 0.3
    soft_weight: float = 0.0
    narrow_penalty: float = 12.0
    replan_on_inflation: bool = True
    goal_tolerance_m: float = 0.3
    lookahead_m: float = 3.0
    replan_deviation_m: float = 0.3
    escape_radius_m: float = 0.5
    escape_steps: int = 2
    detour_factor: float = 1.5
    detour_slack_m: float = 0.5
    min_progress_m: float = 1.0
    retract_goal: bool = True
    end_on_signal: bool = False
    end_on_los: bool = False
    los_tolerance_deg: float = 5.0
    los_min_move_m: float = 0.6

    def __post_init__(self) -> None:
        for name in ("global_interval", "escape_steps"):
            check_int(f"planner.{name}", getattr(self, name), lo=1)
        for name in (
            "ltg_near_m",
            "ltg_far_m",
            "stg_distance_m",
            "turn_tolerance_deg",
            "goal_tolerance_m",
            "lookahead_m",
            "replan_deviation_m",
            "escape_radius_m",
            "detour_factor",
            "min_progress_m",
            "los_tolerance_deg",
        ):
            check_number(f"planner.{name}", getattr(self, name), lo=0.0, lo_open=True)
        check_number(
            "planner.obstacle_threshold",
            self.obstacle_threshold,
            0.0,
            1.0,
            lo_open=True,
            hi_open=True,
        )
        for name in (
            "inflation_m",
            "safety_m",
            "detour_slack_m",
            "soft_zone_m",
            "soft_weight",
            "narrow_penalty",
            "los_min_move_m",
        ):
            if getattr(self, name) is not None:
                check_number(f"planner.{name}", getattr(self, name), lo=0.0)

    def to_dict(self) -> dict:
        return asdict(self)

    def inflation_for(self, robot_radius_m: float, navigable_margin_m: float) -> float:
        """Obstacle inflation [m] for a robot on a floorplan already eroded by the margin."""
        if self.inflation_m is not None:
            return float(self.inflation_m)
        return max(float(robot_radius_m) - float(navigable_margin_m), 0.0) + self.safety_m

    def goal_distance(self, link_state: int) -> float:
        """The long-term goal distance [m] for a link-state estimate (0..3)."""
        return self.ltg_far_m if int(link_state) >= 2 else self.ltg_near_m


#: The documented defaults.
DEFAULT_PLANNER = PlannerConfig()
