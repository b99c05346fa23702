"""A trained PIRL network as a navigation global policy (the ``GlobalPolicy`` protocol of
:mod:`wdtgen.nav`: ``reset()``, ``act(observation) -> (heading_rad, link_state_estimate)``).

``PIRLPolicy.load(path)`` accepts the ``<reward>.pt`` (e.g. ``pirl.pt``) or the ``checkpoint.pt``
written by :class:`~wdtgen.pirl.train.Trainer`; ``wdtgen evaluate --policy runs/pirl/pirl.pt``
uses it through :func:`wdtgen.pirl.load_policy`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from ..errors import MalformedFileError
from ..nav.observation import has_path
from ..nav.policies import is_stuck, outage_heading
from .features import encode_wireless, wireless_array
from .model import NetConfig, PolicyNet


def load_network(path: str | Path) -> tuple[PolicyNet, dict]:
    """(network in eval mode, metadata) from a ``<reward>.pt`` / ``checkpoint.pt`` file."""
    path = Path(path)
    try:
        obj = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as exc:  # noqa: BLE001 - any unreadable file is the user's input error
        raise MalformedFileError(f"{path} is not a PIRL policy or checkpoint file: {exc}") from exc
    fmt = obj.get("format", "") if isinstance(obj, dict) else ""
    if fmt.startswith("wdtgen-pirl-policy/"):
        net_cfg, meta = _net_config(obj["net"]), obj
    elif fmt.startswith("wdtgen-pirl-checkpoint/"):
        net_cfg, meta = _net_config(obj["config"]["net"]), obj["config"]
    else:
        raise MalformedFileError(
            f"{path} is not a PIRL policy or checkpoint (format {fmt!r}); "
            "pass the <reward>.pt written by `wdtgen train-pirl`"
        )
    net = PolicyNet(net_cfg)
    net.load_state_dict(obj["model"])
    net.eval()
    return net, meta


def _net_config(d: dict) -> NetConfig:
    """NetConfig of a saved network; files written before ``equivariant`` existed are
    world-frame networks. Files written before ``exact_heading`` existed deploy with it (the
    default): it changes only which heading a chosen bin stands for, by less than half a bin.
    Files written before ``ls_trunk`` existed share the actor trunk; ``prior_logit`` only sets
    the initial weights, which the file overrides."""
    return NetConfig(**{"equivariant": False, "ls_trunk": False, "prior_logit": 0.0, **d})


class PIRLPolicy:
    """Global policy from a trained network. ``deterministic`` (the default) takes the most likely
    direction bin, otherwise one is sampled with ``seed``; the link-state estimate is always the
    arg max (0 LOS, 1 first-order NLOS, 2 higher-order NLOS). It sees only the wireless
    measurement W(p), as WAN does: no target detector, no ground truth.

    The stuck rule of WAN and V-SLAM (:func:`wdtgen.nav.policies.is_stuck`): when the pose
    estimate of the observation is within 0.5 m of where it was at one of the previous two
    calls (no net progress: standing still, or back and forth), the policy is stuck and takes a
    uniformly random heading (seeded) with the far goal (link-state estimate 2) once; a
    deterministic policy would otherwise repeat the heading that did not get it anywhere until
    the action cap (Dunmor's targets 6 and 9: two walls 2 m apart, a heading into one of them).
    With no detected path at all (W(p) empty: outage, or a path too weak to extract) the network
    has nothing to go by and returns one fixed world bin wherever it is; the policy then explores
    with the far goal as WAN does without an AoA (:func:`wdtgen.nav.policies.outage_heading`).
    Observations without a pose (a bare W(p) array or the Gymnasium dict) skip the stuck rule."""

    name = "pirl"
    sensors: tuple[str, ...] = ()
    privileged = False

    def __init__(self, net: PolicyNet, deterministic: bool = True, seed: int = 0, meta=None):
        self.net = net
        self.deterministic = deterministic
        self.meta = meta or {}
        self._seed = int(seed)
        self._bins = net.bin_centres_rad().numpy()
        self.reset()

    @classmethod
    def load(cls, path: str | Path, deterministic: bool = True, seed: int = 0) -> PIRLPolicy:
        net, meta = load_network(path)
        return cls(net, deterministic=deterministic, seed=seed, meta=meta)

    def reset(self) -> None:
        """Start of an episode: clear the GRU state (and restart the sampling stream)."""
        self._h = torch.zeros(1, 1, self.net.actor_state_size)  # no critic state
        self._gen = torch.Generator().manual_seed(self._seed)
        self._rng = np.random.default_rng(np.random.SeedSequence([self._seed, 0x901]))
        self._recent_xy: list[np.ndarray] = []

    def _stuck(self, observation) -> bool:
        pose = getattr(observation, "pose", None)
        if pose is None:
            return False
        stuck, self._recent_xy = is_stuck(pose, self._recent_xy)
        return stuck

    def distribution(self, observation) -> tuple[np.ndarray, np.ndarray]:
        """(direction probabilities (n_bins,), link-state probabilities (3,)) for one observation,
        advancing the GRU state."""
        x = torch.from_numpy(encode_wireless(wireless_array(observation)))[None, None]
        with torch.inference_mode():
            logits, ls_logits, self._h = self.net.actor_step(x, self._h)
        self._headings = self.net.headings(x)[0, 0].numpy()
        return (
            torch.softmax(logits[0, 0], -1).numpy().astype(np.float64),
            torch.softmax(ls_logits[0, 0], -1).numpy().astype(np.float64),
        )

    def act(self, observation) -> tuple[float, int]:
        """(heading [rad] in the world frame, link-state estimate) for one observation."""
        p, q = self.distribution(observation)
        if self._stuck(observation):
            return float(self._rng.uniform(-np.pi, np.pi)), 2
        if not has_path(wireless_array(observation)) and hasattr(observation, "logodds"):
            # no path detected: W(p) is empty and the network has nothing to go by (its output
            # is one fixed world bin); explore as WAN does
            return outage_heading(observation, self._rng), 2
        if self.deterministic:
            k = int(np.argmax(p))
        else:
            k = int(torch.multinomial(torch.from_numpy(p), 1, generator=self._gen)[0])
        return float(self._headings[k]), int(np.argmax(q))
