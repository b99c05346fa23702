"""The columns of a training run's CSV logs (``episodes.csv``, ``updates.csv``, ``tasks.csv``)."""

from __future__ import annotations

EPISODE_FIELDS = (
    "stage",
    "phase",
    "task",
    "map",
    "tx",
    "category",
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
UPDATE_FIELDS = (
    "update",
    "stage",
    "episodes_total",
    "transitions",
    "policy_loss",
    "value_loss",
    "entropy",
    "ls_loss",
    "approx_kl",
    "clip_frac",
    "ls_acc",
    "seconds",
)
TASK_FIELDS = (
    "stage",
    "phase",
    "task",
    "map",
    "tx",
    "category",
    "episodes",
    "solved",
    "success_last10",
)
