"""nav stage: store -> wireless indoor navigation.

:class:`WirelessScene` (the input contract, from a store or the geometric test field) ->
:class:`NavSim` (batched physics, sensors, mapping) -> planning (:mod:`.planning`: fast marching,
short-term goals, local controller) -> agents (:mod:`.agents`: the hierarchical
:class:`GlobalPolicy` interface, the oracle, the episode runner) and baselines (:mod:`.policies`)
-> metrics (:mod:`.metrics`) and evaluation (:mod:`.evaluate`). The Gymnasium environment
``wdtgen/WIN-v0`` is :class:`wdtgen.nav.env.WirelessNavEnv` (needs the ``nav`` extra).
"""

from .agents import (
    EpisodeRecord,
    GlobalObservation,
    GlobalPolicy,
    HierarchicalAgent,
    OracleAgent,
    oracle_actions,
    run_episodes,
)
from .planning import Navigator, PlannerConfig
from .scene import CATEGORY_NAMES, LOS, NLOS1, NLOS2, OUTAGE, WirelessScene, default_start_pose
from .sim import ACTION_NAMES, FORWARD, TURN_LEFT, TURN_RIGHT, NavConfig, NavSim

ENV_ID = "wdtgen/WIN-v0"


def _register() -> None:
    try:
        import gymnasium
    except ImportError:  # the optional `nav` extra is missing
        return
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point="wdtgen.nav.env:WirelessNavEnv")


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
    "HierarchicalAgent",
    "NavConfig",
    "NavSim",
    "Navigator",
    "OracleAgent",
    "PlannerConfig",
    "WirelessScene",
    "default_start_pose",
    "oracle_actions",
    "run_episodes",
]
