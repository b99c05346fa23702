"""The columns of a training run's CSV logs (``episodes.csv``, ``updates.csv``, ``tasks.csv``)."""

from __future__ import annotations

from ..constants import CATEGORY_NAMES

#: The columns that name a task of the schedule (first in the episode and task logs).
TASK_KEY = ("stage", "phase", "task", "map", "tx", "category")
#: The PPO statistics of one update (:func:`wdtgen.pirl.ppo.ppo_update`).
UPDATE_STATS = (
    "policy_loss",
    "value_loss",
    "entropy",
    "ls_loss",
    "approx_kl",
    "clip_frac",
    "ls_acc",
)
EPISODE_FIELDS = (
    *TASK_KEY,
    "episode",
    "seed",
    "success",
    "n_actions",
    "n_global",
    "return",
    "cost_dist",
    "cost_ls",
    "cost_aoa",
    "cost_snr",
)
UPDATE_FIELDS = ("update", "stage", "episodes_total", "transitions", *UPDATE_STATS, "seconds")
TASK_FIELDS = (*TASK_KEY, "episodes", "solved", "success_last10")


def task_key(stage: int, phase: str, task: int, map_name: str, tx: int, category: int) -> dict:
    """The :data:`TASK_KEY` columns of a log row."""
    return dict(
        zip(TASK_KEY, (stage, phase, task, map_name, tx, CATEGORY_NAMES[category]), strict=True)
    )
