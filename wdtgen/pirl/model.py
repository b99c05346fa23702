"""The PIRL global policy network (PyTorch).

    W(p) features (B, 5, 6) --[wireless encoder: 2 shared layers per path, masked]--> (B, 5, E)
        --flatten + FC--> (B, F) --GRU--> (B, G) --+--> direction logits (B, 36)   (10-deg bins)
                                                  +--> link-state logits (B, 3) (LOS/NLOS1/NLOS2)
    the same stack with its own weights (encoder, FC, GRU) --> value (B,)      (critic)
    with ``ls_trunk``: a third such stack feeds the link-state logits instead of the actor's

The moving direction is a categorical distribution over ``n_bins`` world-frame bins, bin k centred
at k * 360 / n_bins degrees (with ``exact_heading``, the default, the bins are measured from the
strongest path's exact AoA instead: :meth:`PolicyNet.headings`); the link-state estimate is a
3-class classifier trained with the true link state (supervised, see :mod:`wdtgen.pirl.ppo`). With
``equivariant`` (the default) the network works in the frame of the strongest estimated path:
every path's AoA and AoD are rotated by that path's AoA rounded to a bin, and the direction logits
are rolled back by the same number of bins, so rotating W(p) by k bins rotates the direction
distribution by exactly k bins (the navigation problem has this symmetry; a world-frame network
must learn it from data, and with about 8 episodes per task it does not: see docs/pirl.md). Actor
and critic do not share weights: with a shared trunk, the value loss on the summed costs (returns
of tens) dominated the clipped gradient and collapsed the direction distribution within a few
updates (entropy 2.1 -> 0.06 nats in our runs); the recurrent state ``h`` holds both GRU states,
(1, B, 2 G), and with ``ls_trunk`` the link-state stack's too: (1, B, 3 G), actor first, then the
link-state stack, then the critic (``actor_state_size`` = the deployed part).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
from torch import nn

from ..errors import ConfigError
from .features import N_PATHS, PATH_FEATURES


@dataclass(frozen=True)
class NetConfig:
    """Layer sizes: encoder width per path, FC width, GRU hidden size, direction bins.

    ``prior_logit``: initial logit of the direction bin of the strongest path's AoA (relative
    bin 0 of the equivariant network; all other bins start at 0), so that training starts from
    the physics prior "head along the strongest path" with probability
    e^b / (e^b + n_bins - 1) (b = 4: 0.61) instead of a uniform direction; 0 keeps the uniform
    start (NPRL's, the baseline without physics). Needs ``equivariant``; None (the default):
    4 for an equivariant network, else 0.

    ``exact_heading``: the heading of a direction bin is measured from the strongest path's
    exact AoA (bin k of an equivariant network lies (k - shift) bins from that AoA, shift its
    rounded bin) rather than at the bin's world centre k * 360 / n_bins, so that relative bin 0
    is the AoA itself, not the AoA rounded to 10 deg (up to 5 deg, 0.65 m off at the far goal's
    7.5 m). Without a valid path, or without ``equivariant``, the centres are used.

    ``ls_trunk``: the link-state head reads its own encoder / FC / GRU stack (trained by the
    link-state cross-entropy only) instead of the actor's, so the supervised classification does
    not move the features the direction head reads (True, the default; False shares the actor
    trunk, through which the cross-entropy moved a prior start off the AoA in LOS).

    Defaults measured on Gibson P..U (docs/pirl.md, session 5): three training seeds with the
    prior start and the link-state trunk reach 0.93 / 1.57 / 2.12 +- 0.01 (LOS / first-order /
    higher-order NLOS NPL); from the uniform start with a shared trunk 1.02 / 1.74 / 2.39 +- 0.36.
    """

    encoder: int = 32
    fc: int = 128
    hidden: int = 128
    n_bins: int = 36
    n_link_states: int = 3
    equivariant: bool = True
    prior_logit: float | None = None
    ls_trunk: bool = True
    exact_heading: bool = True

    def __post_init__(self) -> None:
        if self.prior_logit is None:
            object.__setattr__(self, "prior_logit", 4.0 if self.equivariant else 0.0)
        if self.prior_logit and not self.equivariant:
            raise ConfigError(
                "net.prior_logit needs net.equivariant = true (the prior bin is the strongest "
                "path's AoA in the network's own frame)"
            )
        if not 0.0 <= self.prior_logit <= 20.0:
            raise ConfigError(f"net.prior_logit must lie in [0, 20], got {self.prior_logit!r}")

    def to_dict(self) -> dict:
        return asdict(self)


class PolicyNet(nn.Module):
    """Wireless encoder -> FC -> GRU -> actor (direction, link state) and critic."""

    def __init__(self, cfg: NetConfig = NetConfig()):
        super().__init__()
        self.cfg = cfg
        self.actor = _Trunk(cfg)
        self.critic = _Trunk(cfg)
        self.ls_net = _Trunk(cfg) if cfg.ls_trunk else None
        self.direction = nn.Linear(cfg.hidden + cfg.fc, cfg.n_bins)
        self.link_state = nn.Linear(cfg.hidden + cfg.fc, cfg.n_link_states)
        self.value = nn.Linear(cfg.hidden + cfg.fc, 1)
        for m in self.modules():
            if isinstance(m, nn.Linear):
                nn.init.orthogonal_(m.weight, 2**0.5)
                nn.init.zeros_(m.bias)
        nn.init.orthogonal_(self.direction.weight, 0.01)
        nn.init.orthogonal_(self.value.weight, 1.0)
        with torch.no_grad():
            self.direction.bias[0] = cfg.prior_logit  # relative bin 0: the strongest AoA

    @property
    def actor_state_size(self) -> int:
        """Width of the deployed recurrent state: the actor's GRU (G), and the link-state
        stack's with ``ls_trunk`` (2 G)."""
        return self.cfg.hidden * (2 if self.cfg.ls_trunk else 1)

    def initial_state(self, batch: int) -> torch.Tensor:
        """(1, B, actor_state_size + G) zero recurrent state (actor [and link-state] then critic
        GRU states side by side)."""
        return torch.zeros(1, batch, self.actor_state_size + self.cfg.hidden)

    def forward(self, x: torch.Tensor, h: torch.Tensor):
        """x (B, T, 30) features, h (1, B, S) (:meth:`initial_state`) -> (direction logits
        (B, T, n_bins), link-state logits (B, T, 3), value (B, T), h_T (1, B, S))."""
        A = self.actor_state_size
        logits, ls_logits, ha = self.actor_step(x, h[..., :A].contiguous())
        zc, hc = self.critic(self.align(x)[0], h[..., A:].contiguous())
        return logits, ls_logits, self.value(zc).squeeze(-1), torch.cat([ha, hc], dim=-1)

    def actor_step(self, x: torch.Tensor, h_actor: torch.Tensor):
        """The actor alone (deployment: no critic): x (B, T, 30), h_actor (1, B,
        actor_state_size) -> (direction logits, link-state logits, h_actor_T)."""
        G = self.cfg.hidden
        xr, shift = self.align(x)
        za, ha = self.actor(xr, h_actor[..., :G].contiguous())
        if self.ls_net is not None:
            zl, hl = self.ls_net(xr, h_actor[..., G:].contiguous())
            ls_logits, ha = self.link_state(zl), torch.cat([ha, hl], dim=-1)
        else:
            ls_logits = self.link_state(za)
        logits = self.direction(za)
        if shift is not None:  # relative bin j -> world bin (j + shift) mod n
            n = self.cfg.n_bins
            idx = (torch.arange(n, device=x.device) - shift[..., None]) % n
            logits = torch.gather(logits, -1, idx)
        return logits, ls_logits, ha

    def align(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor | None]:
        """(features in the frame of the strongest valid path, its AoA in bins (B, T) int64),
        or (x, None) without ``equivariant``. The reference is the valid path with the highest
        scaled SNR (first on ties); with no valid path the shift is 0 (world frame)."""
        if not self.cfg.equivariant:
            return x, None
        paths = x.reshape(*x.shape[:-1], N_PATHS, PATH_FEATURES)
        shift, _ = self._reference(x)
        rot = shift.to(x.dtype) * (2 * torch.pi / self.cfg.n_bins)
        c, s = torch.cos(rot)[..., None], torch.sin(rot)[..., None]  # (B, T, 1)

        def turn(sin_a, cos_a):  # angle - rot
            return sin_a * c - cos_a * s, cos_a * c + sin_a * s

        s1, c1 = turn(paths[..., 1], paths[..., 2])
        s2, c2 = turn(paths[..., 3], paths[..., 4])
        v = paths[..., 5]
        out = torch.stack([paths[..., 0], s1 * v, c1 * v, s2 * v, c2 * v, v], dim=-1)
        return out.reshape(x.shape), shift

    def _reference(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(rounded bin (B, T) int64, exact AoA - that bin's centre [rad] (B, T)) of the
        strongest valid path (highest scaled SNR, first on ties); (0, 0) without a valid path."""
        n = self.cfg.n_bins
        paths = x.reshape(*x.shape[:-1], N_PATHS, PATH_FEATURES)
        valid = paths[..., 5] > 0.5
        score = torch.where(valid, paths[..., 0], torch.full_like(paths[..., 0], -1e9))
        k = score.argmax(-1, keepdim=True)  # (B, T, 1)
        ref = torch.gather(paths[..., 1:3], -2, k[..., None].expand(*k.shape, 2))[..., 0, :]
        ang = torch.atan2(ref[..., 0], ref[..., 1])  # strongest AoA [rad]
        r = torch.round(ang * (n / (2 * torch.pi)))
        resid = ang - r * (2 * torch.pi / n)
        any_valid = valid.any(-1)
        shift = torch.where(
            any_valid, r.to(torch.int64) % n, torch.zeros_like(r, dtype=torch.int64)
        )
        return shift, torch.where(any_valid, resid, torch.zeros_like(resid))

    def headings(self, x: torch.Tensor) -> torch.Tensor:
        """(B, T, n_bins) float64 world-frame heading [rad] of each direction bin for features
        ``x (B, T, 30)``: the bin centres, moved with ``exact_heading`` (equivariant) by the
        strongest path's exact AoA minus its rounded bin (see :class:`NetConfig`)."""
        centres = self.bin_centres_rad().expand(*x.shape[:-1], self.cfg.n_bins)
        if not (self.cfg.equivariant and self.cfg.exact_heading):
            return centres
        _, resid = self._reference(x)
        return centres + resid.to(torch.float64)[..., None]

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
