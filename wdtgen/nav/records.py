"""Records of the global-step environment: one finished global step (:class:`StepRecord`), one
episode (:class:`EpisodeRecord`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .observation import GlobalObservation


@dataclass(frozen=True, eq=False)
class StepRecord:
    """One finished global step of one robot.

    robot           index in the batch
    heading_rad / link_state  the decision that started the step
    requested_goal_xy (2,) goal along the heading [m]; goal_xy (2,) the goal as placed [m]
    n_actions       local actions of this step
    path_xy         (K + 1, 2) true positions q_0 = p_t .. q_K = p_{t+1} [m]
    collisions      actions of this step that hit an obstacle
    reason          why it ended: interval | goal | detected | signal | los | rescan | success |
                    cap
    success         the target was reached; truncated: the action cap was reached first
    done            the episode is over (success or truncated)
    observation     the :class:`GlobalObservation` at p_{t+1}
    """

    robot: int
    heading_rad: float
    link_state: int
    requested_goal_xy: np.ndarray
    goal_xy: np.ndarray
    n_actions: int
    path_xy: np.ndarray
    collisions: int
    reason: str
    success: bool
    truncated: bool
    done: bool
    observation: GlobalObservation


@dataclass
class EpisodeRecord:
    """One finished episode: true trajectory (n + 1, 2) [m], actions, success, lengths [m],
    the final pose error [m] and the number of global steps."""

    map_name: str
    target: int
    seed: int
    category: int
    success: bool
    n_actions: int
    path_length_m: float
    shortest_m: float
    pose_error_m: float = 0.0
    n_global: int = 0
    collisions: int = 0
    trajectory: np.ndarray = field(default=None, repr=False)
