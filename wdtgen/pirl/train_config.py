"""The configuration of a PIRL training run (:class:`TrainConfig`, written to config.json /
config.toml and the checkpoint) and the CI smoke budget (:func:`smoke_config`).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from ..configuration import from_dict, to_dict
from ..errors import ConfigError
from ..nav.planner_config import PlannerConfig
from ..nav.sim_config import NavConfig
from .model import NetConfig
from .ppo import PPOConfig
from .rewards import RewardConfig


def _training_nav() -> NavConfig:
    return NavConfig(max_actions=500)


@dataclass(frozen=True)
class TrainConfig:
    """Everything a training run depends on (written to config.json / config.toml and the
    checkpoint).

    maps               training map names (resolved, e.g. ``Bowlus``)
    stores_dir         directory of ``<map>.zarr`` stores; None with ``test_field``
    test_field         use the geometric TEST field of :mod:`wdtgen.testing.navfield` (no store)
    targets_per_map    targets per map (10)
    max_episodes       episode cap per task (1000)
    success_window / success_needed  the task-end criterion (6 of the last 10)
    n_envs             robots per batch (episodes of one task run side by side)
    rotation           rotation training; None = on for ``nprl`` only
    rotation_max       cap on the tasks revisited after each main task (None: the study's
                       floor((k + 1) / 2), quadratic in the number of tasks)
    random_start       episodes start at a seeded random free position and heading (True;
                       from the map's fixed start the recurrent policy memorises one trajectory
                       per task instead of reading W(p))
    seed               run seed
    checkpoint_every   also checkpoint after every N updates (tasks always end with one)
    reward, ppo, net   reward, PPO and network settings
    nav, planner       the navigation task trained in (``nav.max_actions`` caps an episode: 500
                       by default for training; evaluation uses 2000); the planner's global
                       interval is ``ppo.local_steps``
    """

    maps: tuple[str, ...] = ("synth-A",)
    stores_dir: str | None = None
    test_field: bool = False
    targets_per_map: int = 10
    max_episodes: int = 1000
    success_window: int = 10
    success_needed: int = 6
    n_envs: int = 8
    rotation: bool | None = None
    rotation_max: int | None = None
    random_start: bool = True
    seed: int = 0
    checkpoint_every: int = 10
    reward: RewardConfig = field(default_factory=RewardConfig)
    ppo: PPOConfig = field(default_factory=PPOConfig)
    net: NetConfig = field(default_factory=NetConfig)
    nav: NavConfig = field(default_factory=_training_nav)
    planner: PlannerConfig = field(default_factory=PlannerConfig)

    def __post_init__(self) -> None:
        object.__setattr__(self, "maps", tuple(self.maps))
        if not self.maps:
            raise ConfigError("training needs at least one map")
        if not self.test_field and not self.stores_dir:
            raise ConfigError("give --stores DIR (with DIR/<map>.zarr) or --test-field")
        if not 1 <= self.success_needed <= self.success_window:
            raise ConfigError("need 1 <= success_needed <= success_window")
        for name in ("targets_per_map", "max_episodes", "n_envs", "checkpoint_every"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ConfigError(f"{name} must be an integer >= 1, got {v!r}")

    @property
    def use_rotation(self) -> bool:
        return self.reward.kind == "nprl" if self.rotation is None else bool(self.rotation)

    @property
    def nav_planner(self) -> PlannerConfig:
        """The planner with the global interval H_l = ``ppo.local_steps``."""
        return replace(self.planner, global_interval=int(self.ppo.local_steps))

    def to_dict(self) -> dict:
        return to_dict(self)

    @classmethod
    def from_dict(cls, d: dict) -> TrainConfig:
        return from_dict(cls, d)


def smoke_config(**overrides) -> TrainConfig:
    """A tiny budget for CI: one small procedural map, 2 targets, 6 episodes per task at most."""
    base = TrainConfig(
        maps=("synth-A",),
        test_field=True,
        targets_per_map=2,
        max_episodes=6,
        n_envs=2,
        checkpoint_every=1,
        ppo=PPOConfig(rollout_steps=32, epochs=2),
        nav=NavConfig(max_actions=400),
    )
    return replace(base, **overrides)
