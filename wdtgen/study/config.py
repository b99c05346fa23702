"""The evaluation configuration: one frozen dataclass, TOML, dotted overrides, written next to
every result (``config.toml``) so that the noise and robot settings of each figure are recorded.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..configuration import from_dict, to_dict
from ..errors import ConfigError
from ..nav.planner_config import PlannerConfig
from ..nav.sim_config import NavConfig


@dataclass(frozen=True)
class EvalConfig:
    """Everything an evaluation depends on.

    policies       policy names or checkpoint files (:mod:`wdtgen.study.policies`)
    maps           test maps (resolved names, e.g. ``Woonsocket``)
    train_maps     maps whose stores train the WAN link-state classifier
    seeds          seeds per target (episodes per target)
    stores_dir     folder of ``<map>.zarr`` stores; None with ``test_field``
    test_field     use the geometric TEST field on the floorplans (not ray-traced data)
    n_targets      targets per map of the test field (stores bring their own)
    deterministic  learned policies act by arg max (False: sample their headings)
    classifier_seed  seed of the WAN classifier's training
    workers        processes evaluating maps in parallel (1 = this process)
    nav, planner   the robot, sensors, noise and planner settings
    """

    policies: tuple[str, ...] = ("oracle",)
    maps: tuple[str, ...] = ()
    train_maps: tuple[str, ...] = ()
    seeds: int = 20
    stores_dir: str | None = None
    test_field: bool = False
    n_targets: int = 10
    deterministic: bool = True
    classifier_seed: int = 0
    workers: int = 1
    nav: NavConfig = field(default_factory=NavConfig)
    planner: PlannerConfig = field(default_factory=PlannerConfig)

    def __post_init__(self) -> None:
        for name in ("policies", "maps", "train_maps"):
            object.__setattr__(self, name, tuple(str(v) for v in getattr(self, name)))
        if not self.policies:
            raise ConfigError("evaluate needs at least one --policy")
        if not self.maps:
            raise ConfigError("evaluate needs at least one test map (--maps)")
        for name in ("seeds", "n_targets", "workers", "classifier_seed"):
            v = getattr(self, name)
            lo = 0 if name == "classifier_seed" else 1
            if isinstance(v, bool) or not isinstance(v, int) or v < lo:
                raise ConfigError(f"{name} must be an integer >= {lo}, got {v!r}")
        if self.test_field == bool(self.stores_dir):
            raise ConfigError(
                "give either --stores DIR (a folder of <map>.zarr stores) or --test-field "
                "(the geometric test field, not ray-traced data)"
            )

    def to_dict(self) -> dict:
        return to_dict(self)

    @classmethod
    def from_dict(cls, data: dict) -> EvalConfig:
        return from_dict(cls, data)
