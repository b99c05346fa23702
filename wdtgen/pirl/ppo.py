"""PPO for the recurrent global policy: episode storage, GAE, the clipped update (PyTorch).

Rollouts are stored as whole episodes (the GRU restarts from zero at every episode), so the
update re-runs the recurrent network over each episode sequence (full back-propagation through
time within an episode). Losses of one minibatch (~``minibatch`` transitions of whole episodes):

    L = -mean(min(rho A, clip(rho, 1 - eps, 1 + eps) A))         clipped surrogate
        + vf_coef * mean((V - R)^2)                             value loss
        - ent_coef * mean(H[pi(. | o)])                           entropy bonus
        + ls_coef * CE(link-state logits, true link state)      link-state classifier

rho = pi(a | o) / pi_old(a | o) over the direction bins; A from GAE(gamma, lambda), normalised
per minibatch; R = A + V_old. The link-state estimate is not sampled: it is the arg max of its
head, trained by cross-entropy on the true link state at the decision point (training-time
knowledge from the digital twin; higher-order NLOS and outage share class 2).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np
import torch
from torch import nn

from ..errors import ConfigError
from .logs import UPDATE_STATS


@dataclass(frozen=True)
class PPOConfig:
    """PPO hyper-parameters (study defaults).

    gamma 0.99, gae_lambda 0.95, clip 0.2, vf_coef 0.5, ent_coef 0.01, lr 3e-4, minibatch 64
    transitions, epochs 10 per update (not given by the study; on the test room 10 epochs
    align the policy about twice as fast per episode as 4), max_grad_norm 0.5, ls_coef 0.5
    (link-state classifier),
    rollout_steps H_g = 100 global steps collected per update, local_steps H_l = 25 local actions
    per global step.
    """

    gamma: float = 0.99
    gae_lambda: float = 0.95
    clip: float = 0.2
    vf_coef: float = 0.5
    ent_coef: float = 0.01
    lr: float = 3e-4
    minibatch: int = 64
    epochs: int = 10
    max_grad_norm: float = 0.5
    ls_coef: float = 0.5
    rollout_steps: int = 100
    local_steps: int = 25

    def __post_init__(self) -> None:
        if not (0 < self.gamma <= 1 and 0 <= self.gae_lambda <= 1 and 0 < self.clip < 1):
            raise ConfigError("PPO needs 0 < gamma <= 1, 0 <= gae_lambda <= 1, 0 < clip < 1")
        for name in ("lr", "minibatch", "epochs", "rollout_steps", "local_steps"):
            if getattr(self, name) <= 0:
                raise ConfigError(f"PPO {name} must be > 0, got {getattr(self, name)}")

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass
class Episode:
    """One episode at the global level (T global steps).

    features (T, 30) float32; actions (T,) int64 direction bins; logp (T,) float32 old log-probs;
    values (T,) float32 old values; rewards (T,) float32; link_states (T,) int64 true class 0..2;
    bootstrap V(o_T) when the episode was cut by the action cap (0 when it ended at the target).
    """

    features: list = field(default_factory=list)
    actions: list = field(default_factory=list)
    logp: list = field(default_factory=list)
    values: list = field(default_factory=list)
    rewards: list = field(default_factory=list)
    link_states: list = field(default_factory=list)
    bootstrap: float = 0.0

    def __len__(self) -> int:
        return len(self.actions)


def gae(rewards: np.ndarray, values: np.ndarray, bootstrap: float, gamma: float, lam: float):
    """(advantages (T,), returns (T,)) of one episode by generalised advantage estimation."""
    T = len(rewards)
    adv = np.zeros(T, np.float64)
    nxt_v, run = float(bootstrap), 0.0
    for t in range(T - 1, -1, -1):
        delta = rewards[t] + gamma * nxt_v - values[t]
        run = delta + gamma * lam * run
        adv[t] = run
        nxt_v = values[t]
    return adv, adv + np.asarray(values, np.float64)


def _pad(seqs: list[np.ndarray], dtype) -> torch.Tensor:
    T = max(len(s) for s in seqs)
    out = np.zeros((len(seqs), T, *np.asarray(seqs[0]).shape[1:]), dtype)
    for i, s in enumerate(seqs):
        out[i, : len(s)] = s
    return torch.from_numpy(out)


def ppo_update(
    net: nn.Module,
    optimizer: torch.optim.Optimizer,
    episodes: list[Episode],
    cfg: PPOConfig,
    generator: torch.Generator,
) -> dict[str, float]:
    """One PPO update over ``episodes``; returns mean losses, entropy, approx. KL, clip fraction
    and link-state accuracy. Minibatch order comes from ``generator`` (deterministic)."""
    eps = [e for e in episodes if len(e)]
    if not eps:
        return {}
    data = []
    for e in eps:
        adv, ret = gae(
            np.asarray(e.rewards), np.asarray(e.values), e.bootstrap, cfg.gamma, cfg.gae_lambda
        )
        data.append(
            (
                np.asarray(e.features, np.float32),
                np.asarray(e.actions, np.int64),
                np.asarray(e.logp, np.float32),
                adv.astype(np.float32),
                ret.astype(np.float32),
                np.asarray(e.link_states, np.int64),
            )
        )
    mean_len = float(np.mean([len(e) for e in eps]))
    per_mb = max(1, int(round(cfg.minibatch / mean_len)))
    stats: dict[str, list[float]] = {k: [] for k in UPDATE_STATS}
    for _ in range(cfg.epochs):
        order = torch.randperm(len(data), generator=generator).tolist()
        for s in range(0, len(order), per_mb):
            mb = [data[i] for i in order[s : s + per_mb]]
            x = _pad([d[0] for d in mb], np.float32)
            act = _pad([d[1] for d in mb], np.int64)
            old = _pad([d[2] for d in mb], np.float32)
            adv = _pad([d[3] for d in mb], np.float32)
            ret = _pad([d[4] for d in mb], np.float32)
            ls = _pad([d[5] for d in mb], np.int64)
            mask = _pad([np.ones(len(d[1]), np.float32) for d in mb], np.float32)
            n = mask.sum()
            logits, ls_logits, value, _ = net(x, net.initial_state(len(mb)))
            logp_all = torch.log_softmax(logits, dim=-1)
            logp = logp_all.gather(-1, act[..., None]).squeeze(-1)
            entropy = -(logp_all.exp() * logp_all).sum(-1)
            a_mean = (adv * mask).sum() / n
            a_std = torch.sqrt(((adv - a_mean) ** 2 * mask).sum() / n + 1e-8)
            adv_n = (adv - a_mean) / (a_std + 1e-8)
            ratio = torch.exp(logp - old)
            surr = torch.min(ratio * adv_n, torch.clamp(ratio, 1 - cfg.clip, 1 + cfg.clip) * adv_n)
            pg = -(surr * mask).sum() / n
            vl = (((value - ret) ** 2) * mask).sum() / n
            ent = (entropy * mask).sum() / n
            ce = nn.functional.cross_entropy(
                ls_logits.reshape(-1, ls_logits.shape[-1]), ls.reshape(-1), reduction="none"
            )
            lsl = (ce * mask.reshape(-1)).sum() / n
            loss = pg + cfg.vf_coef * vl - cfg.ent_coef * ent + cfg.ls_coef * lsl
            optimizer.zero_grad()
            loss.backward()
            nn.utils.clip_grad_norm_(net.parameters(), cfg.max_grad_norm)
            optimizer.step()
            with torch.no_grad():
                lr_ = logp - old
                stats["policy_loss"].append(float(pg))
                stats["value_loss"].append(float(vl))
                stats["entropy"].append(float(ent))
                stats["ls_loss"].append(float(lsl))
                stats["approx_kl"].append(float((((ratio - 1) - lr_) * mask).sum() / n))
                stats["clip_frac"].append(float((((ratio - 1).abs() > cfg.clip) * mask).sum() / n))
                acc = (ls_logits.argmax(-1) == ls).float()
                stats["ls_acc"].append(float((acc * mask).sum() / n))
    return {k: float(np.mean(v)) for k, v in stats.items()}
