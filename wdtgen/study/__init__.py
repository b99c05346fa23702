"""study: the PIRL study's protocol on top of :mod:`wdtgen.nav` -- named policies, evaluation
over maps x targets x seeds, metrics (NPL, SPL, success), result tables and figures.

:func:`evaluate` with an :class:`EvalConfig` is what ``wdtgen evaluate`` runs.
"""

from .config import EvalConfig
from .evaluate import evaluate, evaluate_scene
from .metrics import FIGURES, episode_row, npl, spl, summarise
from .policies import BUILTIN_POLICIES, PolicySpec, policy_spec

__all__ = [
    "BUILTIN_POLICIES",
    "FIGURES",
    "EvalConfig",
    "PolicySpec",
    "episode_row",
    "evaluate",
    "evaluate_scene",
    "npl",
    "policy_spec",
    "spl",
    "summarise",
]
