"""pirl stage: physics-informed reinforcement learning of the global navigation policy.

numpy-only parts (always importable): :mod:`.features` (wireless observation -> network input),
:mod:`.rewards` (the augmented cost: distance, link-state increase, AoA alignment, best-SNR
direction), :mod:`.env` (the global-step interface, the adapter to :mod:`wdtgen.nav` and a minimal
stand-in). PyTorch parts (extra ``pirl``): :mod:`.model` (encoder -> FC -> GRU -> actor / critic),
:mod:`.ppo` (clipped PPO with GAE), :mod:`.train` (the sequential-task protocol, checkpoints,
exact resume, CSV logs), :mod:`.policy` (a trained network as a ``wdtgen.nav`` GlobalPolicy),
:mod:`.results` (the experiment tables of ``docs/results.md``).
"""

from __future__ import annotations

from .rewards import REWARD_KINDS, RewardConfig, best_snr_direction, step_reward


def load_policy(path, seed: int = 0, deterministic: bool = True):
    """A ``wdtgen.nav`` GlobalPolicy from a ``<reward>.pt`` / ``checkpoint.pt`` of
    ``wdtgen train-pirl`` (needs PyTorch)."""
    from .policy import PIRLPolicy

    return PIRLPolicy.load(path, deterministic=deterministic, seed=seed)


__all__ = ["REWARD_KINDS", "RewardConfig", "best_snr_direction", "load_policy", "step_reward"]
