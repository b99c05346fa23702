"""nav stage: store -> wireless indoor navigation.

:class:`WirelessScene` (the store-to-navigation contract, :func:`load_scene`) -> :class:`NavSim`
(batched physics, sensors, pose estimation, mapping) -> planning (:mod:`.planning`: goal
placement, A* on the estimated map, short-term goals, local controller, recovery) -> the
global-step environment :class:`HierarchicalNav` (batched; :class:`GlobalPolicy`,
:class:`GlobalObservation`, :class:`StepRecord`) with the baselines of :mod:`.policies` and the
oracle of :mod:`.agents`. The Gymnasium environment ``wdtgen/WIN-v0`` is
:class:`wdtgen.nav.env.WirelessNavEnv` (needs the ``nav`` extra). The study protocol (evaluation,
metrics, reports) lives in :mod:`wdtgen.study`.
"""

from .agents import OracleAgent, oracle_actions, run_oracle
from .hierarchy import HierarchicalNav, run_policy_episodes
from .observation import GlobalObservation, GlobalPolicy
from .planner_config import PlannerConfig
from .planning import Navigator
from .records import EpisodeRecord, StepRecord
from .scene import CATEGORY_NAMES, LOS, NLOS1, NLOS2, OUTAGE, WirelessScene, load_scene
from .sim import NavSim
from .sim_config import ACTION_NAMES, FORWARD, TURN_LEFT, TURN_RIGHT, NavConfig

ENV_ID = "wdtgen/WIN-v0"


def _register() -> None:
    try:
        import gymnasium
    except ImportError:  # the optional `nav` extra is missing
        return
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(
            id=ENV_ID,
            entry_point="wdtgen.nav.env:WirelessNavEnv",
            max_episode_steps=NavConfig().max_actions,
        )


_register()

__all__ = [
    "ACTION_NAMES",
    "CATEGORY_NAMES",
    "ENV_ID",
    "FORWARD",
    "LOS",
    "NLOS1",
    "NLOS2",
    "OUTAGE",
    "TURN_LEFT",
    "TURN_RIGHT",
    "EpisodeRecord",
    "GlobalObservation",
    "GlobalPolicy",
    "HierarchicalNav",
    "NavConfig",
    "NavSim",
    "Navigator",
    "OracleAgent",
    "PlannerConfig",
    "StepRecord",
    "WirelessScene",
    "load_scene",
    "oracle_actions",
    "run_oracle",
    "run_policy_episodes",
]
