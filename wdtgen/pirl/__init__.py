"""pirl stage: physics-informed reinforcement learning of the global navigation policy.

numpy-only parts (always importable): :mod:`.features` (wireless observation -> network input),
:mod:`.rewards` (the augmented cost: distance, link-state increase, AoA alignment, best-SNR
direction), :mod:`.env` (the digital twin's training-time knowledge of a task). Training runs in
:class:`wdtgen.nav.hierarchy.HierarchicalNav`, the product's one global-step environment.
PyTorch parts (extra ``pirl``): :mod:`.model` (encoder -> FC -> GRU -> actor / critic),
:mod:`.ppo` (clipped PPO with GAE), :mod:`.train` (the sequential-task protocol, checkpoints,
exact resume, CSV logs), :mod:`.policy` (a trained network as a ``wdtgen.nav`` GlobalPolicy),
:mod:`.results` (the experiment tables of ``docs/results.md``).
"""

from __future__ import annotations

from .rewards import REWARD_KINDS, RewardConfig, best_snr_direction, step_reward


def load_policy(path, seed: int = 0, deterministic: bool = True):
    """A ``wdtgen.nav`` GlobalPolicy from a ``<reward>.pt`` / ``checkpoint.pt`` of
    ``wdtgen train-pirl`` (needs PyTorch). By default it acts deterministically (the most likely
    direction); ``deterministic=False`` samples with ``seed``. Sets PyTorch to one thread: this
    small network runs once per global step, and thread start-up cost more than the forward pass
    (7 ms vs < 1 ms per call measured in ``wdtgen evaluate``)."""
    import torch

    from .policy import PIRLPolicy

    torch.set_num_threads(1)
    return PIRLPolicy.load(path, deterministic=deterministic, seed=seed)


__all__ = ["REWARD_KINDS", "RewardConfig", "best_snr_direction", "load_policy", "step_reward"]
