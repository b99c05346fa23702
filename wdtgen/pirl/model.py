"""The PIRL global policy network (PyTorch).

    W(p) features (B, 5, 6) --[wireless encoder: 2 shared layers per path, masked]--> (B, 5, E)
        --flatten + FC--> (B, F) --GRU--> (B, G) --+--> direction logits (B, 36)   (10-deg bins)
                                                  +--> link-state logits (B, 3) (LOS/NLOS1/NLOS2)
    the same stack with its own weights (encoder, FC, GRU) --> value (B,)      (critic)

The moving direction is a categorical distribution over ``n_bins`` world-frame bins, bin k
centred at k * 360 / n_bins degrees; the link-state estimate is a 3-class classifier trained with
the true link state (supervised, see :mod:`wdtgen.pirl.ppo`). Actor and critic do not share
weights: with a shared trunk, the value loss on the summed costs (returns of tens) dominated the
clipped gradient and collapsed the direction distribution within a few updates (entropy 2.1 ->
0.06 nats in our runs); the recurrent state ``h`` holds both GRU states, (1, B, 2 G).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
from torch import nn

from .features import N_PATHS, PATH_FEATURES


@dataclass(frozen=True)
class NetConfig:
    """Layer sizes: encoder width per path, FC width, GRU hidden size, direction bins."""

    encoder: int = 32
    fc: int = 128
    hidden: int = 128
    n_bins: int = 36
    n_link_states: int = 3

    def to_dict(self) -> dict:
        return asdict(self)


class PolicyNet(nn.Module):
    """Wireless encoder -> FC -> GRU -> actor (direction, link state) and critic."""

    def __init__(self, cfg: NetConfig = NetConfig()):
        super().__init__()
        self.cfg = cfg
        self.actor = _Trunk(cfg)
        self.critic = _Trunk(cfg)
        self.direction = nn.Linear(cfg.hidden + cfg.fc, cfg.n_bins)
        self.link_state = nn.Linear(cfg.hidden + cfg.fc, cfg.n_link_states)
        self.value = nn.Linear(cfg.hidden + cfg.fc, 1)
        for m in self.modules():
            if isinstance(m, nn.Linear):
                nn.init.orthogonal_(m.weight, 2**0.5)
                nn.init.zeros_(m.bias)
        nn.init.orthogonal_(self.direction.weight, 0.01)
        nn.init.orthogonal_(self.value.weight, 1.0)

    def initial_state(self, batch: int) -> torch.Tensor:
        """(1, B, 2 G) zero recurrent state (actor and critic GRU states side by side)."""
        return torch.zeros(1, batch, 2 * self.cfg.hidden)

    def forward(self, x: torch.Tensor, h: torch.Tensor):
        """x (B, T, 30) features, h (1, B, 2 G) -> (direction logits (B, T, n_bins), link-state
        logits (B, T, 3), value (B, T), h_T (1, B, 2 G))."""
        G = self.cfg.hidden
        logits, ls_logits, ha = self.actor_step(x, h[..., :G].contiguous())
        zc, hc = self.critic(x, h[..., G:].contiguous())
        return logits, ls_logits, self.value(zc).squeeze(-1), torch.cat([ha, hc], dim=-1)

    def actor_step(self, x: torch.Tensor, h_actor: torch.Tensor):
        """The actor alone (deployment: no critic): x (B, T, 30), h_actor (1, B, G) ->
        (direction logits, link-state logits, h_actor_T)."""
        za, ha = self.actor(x, h_actor)
        return self.direction(za), self.link_state(za), ha

    def bin_centres_rad(self) -> torch.Tensor:
        """(n_bins,) world-frame direction [rad] of each bin."""
        n = self.cfg.n_bins
        return torch.arange(n, dtype=torch.float64) * (2 * torch.pi / n)


class _Trunk(nn.Module):
    """Wireless encoder (2 layers per path, masked) -> FC -> GRU; returns ([g, f], h_T)."""

    def __init__(self, cfg: NetConfig):
        super().__init__()
        self.encoder = nn.Sequential(
            nn.Linear(PATH_FEATURES, cfg.encoder),
            nn.Tanh(),
            nn.Linear(cfg.encoder, cfg.encoder),
            nn.Tanh(),
        )
        self.fc = nn.Sequential(nn.Linear(N_PATHS * cfg.encoder, cfg.fc), nn.Tanh())
        self.gru = nn.GRU(cfg.fc, cfg.hidden, batch_first=True)

    def forward(self, x: torch.Tensor, h: torch.Tensor):
        B, T, _ = x.shape
        paths = x.reshape(B, T, N_PATHS, PATH_FEATURES)
        e = self.encoder(paths) * paths[..., -1:]  # missing paths contribute nothing
        f = self.fc(e.reshape(B, T, -1))
        g, h = self.gru(f, h)
        return torch.cat([g, f], dim=-1), h
