"""Named policies of the study protocol and what each may sense.

:func:`policy_spec` resolves a name to a :class:`PolicySpec`: a factory ``make(seed) ->
GlobalPolicy`` (None for the oracle, which drives on the true map), its ``kind`` and the sensors
it gets:

| name | kind | sees |
|---|---|---|
| ``oracle`` | oracle | the true floorplan and target (NPL's denominator) |
| ``heading-oracle`` | diagnostic | ground truth (``privileged``): best heading, true link state |
| ``bearing-oracle`` | diagnostic | ground truth: the straight-line bearing and true link state |
| ``wan`` | baseline | wireless measurement, map, pose estimate (link-state classifier) |
| ``wan-aoa`` | baseline | as ``wan``; follows the AoA in higher-order NLOS too |
| ``vslam`` | baseline | map, pose estimate and the camera-like ``target_detector`` |
| ``random`` | baseline | nothing useful (a sanity floor) |
| ``*.npz`` | baseline | a saved WAN link-state classifier |
| ``*.pt`` | learned | a PIRL policy of ``wdtgen train-pirl`` (wireless, map, pose estimate) |

Diagnostics check the navigation stack and are labelled so in every table: they are not
baselines.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import ConfigError
from ..nav.classifier import LinkStateMLP, train_classifier
from ..nav.planner_config import PlannerConfig
from ..nav.policies import (
    BearingOraclePolicy,
    HeadingOraclePolicy,
    RandomPolicy,
    VslamPolicy,
    WanPolicy,
)
from ..nav.sim_config import DEFAULT_NAV, NavConfig

BUILTIN_POLICIES = (
    "oracle",
    "heading-oracle",
    "bearing-oracle",
    "wan",
    "wan-aoa",
    "vslam",
    "random",
)
#: Policies that train the link-state classifier on the training maps.
CLASSIFIER_POLICIES = ("wan", "wan-aoa")


@dataclass
class PolicySpec:
    """A named policy factory: ``make(seed) -> GlobalPolicy`` or ``None`` for the oracle.

    kind       oracle | diagnostic | baseline | learned
    sensors    sensor names the policy needs (``"target_detector"``)
    privileged its observations carry ground truth (diagnostics only)
    info       extra results (e.g. the WAN classifier's confusion matrix)
    """

    name: str
    make: Callable[[int], object] | None
    kind: str = "baseline"
    sensors: tuple[str, ...] = ()
    privileged: bool = False
    info: dict = field(default_factory=dict)

    @property
    def label(self) -> str:
        """The table label: diagnostics are marked as such."""
        return f"{self.name} (diagnostic)" if self.kind == "diagnostic" else self.name


def check_policy_name(name: str) -> None:
    """:class:`ConfigError` before any compute for a name that is neither built in nor a file."""
    if name in BUILTIN_POLICIES:
        return
    path = Path(name)
    if not path.is_file():
        raise ConfigError(
            f"unknown policy {name!r}: expected one of {', '.join(BUILTIN_POLICIES)} or a "
            "checkpoint file (a .npz link-state classifier or a PIRL .pt)"
        )
    if path.suffix not in (".npz", ".pt"):
        raise ConfigError(f"{name}: a policy checkpoint is a .npz classifier or a PIRL .pt file")


def policy_spec(
    name: str,
    planner: PlannerConfig,
    train_scenes: Callable[[], list] | None = None,
    seed: int = 0,
    out_dir: Path | None = None,
    deterministic: bool = True,
    nav: NavConfig = DEFAULT_NAV,
    trained: dict | None = None,
) -> PolicySpec:
    """Resolve a policy name (module docstring). ``wan`` / ``wan-aoa`` train their link-state
    classifier on ``train_scenes()`` (confusion matrix in ``info``); a ``trained`` dict shared
    by the calls of one evaluation keeps it, so both policies use one classifier trained once;
    ``deterministic`` applies to PIRL."""
    check_policy_name(name)
    if name == "oracle":
        return PolicySpec("oracle", None, kind="oracle")
    if name == "heading-oracle":
        return PolicySpec(
            name, lambda s: HeadingOraclePolicy(s, planner, nav), kind="diagnostic", privileged=True
        )
    if name == "bearing-oracle":
        return PolicySpec(
            name, lambda s: BearingOraclePolicy(s, planner, nav), kind="diagnostic", privileged=True
        )
    if name == "vslam":
        return PolicySpec("vslam", lambda s: VslamPolicy(s), sensors=VslamPolicy.sensors)
    if name == "random":
        return PolicySpec("random", lambda s: RandomPolicy(s))
    if name in CLASSIFIER_POLICIES:
        if train_scenes is None:
            raise ConfigError("the wan policy needs training maps for its link-state classifier")
        trained = {} if trained is None else trained
        if seed not in trained:
            t0 = time.perf_counter()
            model, cm, acc = train_classifier(train_scenes(), seed=seed)
            trained[seed] = {
                "confusion_matrix": cm,
                "accuracy": acc,
                "train_s": time.perf_counter() - t0,
                "model": model,
            }
            if out_dir is not None:
                path = model.save(Path(out_dir) / "wan_classifier.npz")
                trained[seed]["classifier_path"] = str(path)
        info = trained[seed]
        model = info["model"]
        aoa = name == "wan-aoa"
        return PolicySpec(name, lambda s: WanPolicy(model, s, aoa_in_nlos2=aoa), info=info)
    path = Path(name)
    if path.suffix == ".npz":
        model = LinkStateMLP.load(path)
        return PolicySpec(f"wan[{path.stem}]", lambda s: WanPolicy(model, s))
    try:
        from ..pirl import load_policy
    except ImportError as exc:  # torch (the `pirl` extra) is missing
        raise ConfigError(f"{path}: a PIRL policy needs the `pirl` extra (PyTorch): {exc}") from exc
    load_policy(path, seed=0)  # fail now, before any episode, on an unreadable file
    # the run folder names the policy (runs/pirl-s1/pirl.pt -> pirl-s1)
    name = path.parent.name if path.parent.name not in ("", ".") else path.stem
    return PolicySpec(
        name, lambda s: load_policy(path, seed=s, deterministic=deterministic), kind="learned"
    )
