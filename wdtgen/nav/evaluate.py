"""Evaluation of navigation policies: episodes -> CSV / Markdown tables, bar chart, trajectories.

Protocol (the study's): for each test map, every target, ``n_seeds`` seeds; the noise-free oracle
run of each (map, target) gives NPL's denominator. Scenes come from ``DIR/<map>.zarr`` stores, or
from the geometric TEST field (:mod:`wdtgen.nav.testfield`) when no store is given.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import ConfigError, StoreError
from .agents import HierarchicalAgent, OracleAgent, oracle_actions, run_episodes
from .classifier import LinkStateMLP, train_classifier
from .metrics import episode_row, markdown_table, summarise, write_csv, write_summary_csv
from .planning import DEFAULT_PLANNER, PlannerConfig
from .policies import RandomPolicy, VslamPolicy, WanPolicy
from .scene import CATEGORY_NAMES, WirelessScene
from .sim import DEFAULT_NAV, NavConfig

BUILTIN_POLICIES = ("oracle", "wan", "vslam", "random")


def load_scene(map_name: str, stores_dir: str | Path | None, n_targets: int = 10) -> WirelessScene:
    """The scene of ``map_name``: ``stores_dir/<map>.zarr`` when ``stores_dir`` is given, else
    the geometric TEST field on the floorplan with ``n_targets`` targets."""
    if stores_dir is None:
        from .testfield import geometric_scene

        return geometric_scene(map_name, n_tx=n_targets)
    from ..store import open_dataset

    path = Path(stores_dir) / f"{map_name}.zarr"
    if not path.exists():
        raise StoreError(
            f"no store for map {map_name!r} at {path}; build it with `wdtgen build` or point "
            "--stores at the directory holding <map>.zarr"
        )
    return WirelessScene.from_dataset(open_dataset(path), name=map_name)


@dataclass
class PolicySpec:
    """A named policy factory: ``make(seed) -> GlobalPolicy`` or ``None`` for the oracle."""

    name: str
    make: Callable[[int], object] | None
    info: dict = field(default_factory=dict)


def policy_spec(
    name: str,
    train_scenes: Callable[[], list[WirelessScene]] | None = None,
    seed: int = 0,
    out_dir: Path | None = None,
) -> PolicySpec:
    """Resolve ``oracle | wan | vslam | random | <checkpoint path>``.

    ``wan`` trains the link-state classifier on ``train_scenes()`` (confusion matrix in the
    returned info). A checkpoint is a ``.npz`` link-state classifier (used by ``wan``) or any
    file ``wdtgen.pirl.load_policy(path)`` accepts (a PIRL global policy).
    """
    if name == "oracle":
        return PolicySpec("oracle", None)
    if name == "vslam":
        return PolicySpec("vslam", lambda s: VslamPolicy(s))
    if name == "random":
        return PolicySpec("random", lambda s: RandomPolicy(s))
    if name == "wan":
        if train_scenes is None:
            raise ConfigError("the wan policy needs training maps for its link-state classifier")
        t0 = time.perf_counter()
        model, cm, acc = train_classifier(train_scenes(), seed=seed)
        info = {"confusion_matrix": cm, "accuracy": acc, "train_s": time.perf_counter() - t0}
        if out_dir is not None:
            info["classifier_path"] = str(model.save(Path(out_dir) / "wan_classifier.npz"))
        return PolicySpec("wan", lambda s: WanPolicy(model, s), info)
    path = Path(name)
    if not path.exists():
        raise ConfigError(
            f"unknown policy {name!r}: expected one of {', '.join(BUILTIN_POLICIES)} or a "
            "checkpoint file"
        )
    if path.suffix == ".npz":
        model = LinkStateMLP.load(path)
        return PolicySpec(f"wan[{path.stem}]", lambda s: WanPolicy(model, s))
    try:
        from ..pirl import load_policy  # type: ignore[attr-defined]
    except ImportError as exc:
        raise ConfigError(
            f"{path}: loading a PIRL checkpoint needs wdtgen.pirl.load_policy, which this "
            "installation does not provide"
        ) from exc
    return PolicySpec(path.stem, lambda s: load_policy(path, seed=s))


def evaluate_scene(
    scene: WirelessScene,
    specs: Sequence[PolicySpec],
    seeds: Sequence[int],
    config: NavConfig = DEFAULT_NAV,
    planner: PlannerConfig = DEFAULT_PLANNER,
    log: Callable[[str], None] = print,
) -> tuple[list[dict], dict]:
    """Episode rows of every policy x target x seed on one scene, and the trajectories
    ``{(policy, target, seed): (n, 2)}``. Targets the noise-free oracle cannot reach (no
    robot-sized free space within the success radius, e.g. a TX inside furniture) are skipped
    and reported through ``log``."""
    oracle = {r.target: r for r in oracle_actions(scene, config, planner)}
    usable = []
    for t, r in oracle.items():
        if not (r.success and np.isfinite(r.shortest_m)):
            log(f"{scene.name}: target {t} skipped: the oracle cannot reach it")
        else:
            usable.append(t)
    rows, trajectories = [], {}
    seeds = np.asarray(list(seeds), np.int64)
    for spec in specs:
        for t in usable:
            if spec.make is None:
                recs = [oracle[t]]
                recs = [type(recs[0])(**{**recs[0].__dict__, "seed": int(s)}) for s in seeds]
            else:
                agents = [HierarchicalAgent(spec.make(int(s)), planner) for s in seeds]
                recs = run_episodes(scene, agents, np.full(len(seeds), t), seeds, config)
            for r in recs:
                rows.append(episode_row(spec.name, r, oracle[t].n_actions))
                trajectories[(spec.name, t, r.seed)] = r.trajectory
    return rows, trajectories


def plot_bars(summary: dict, path: Path) -> Path:
    """Bar chart of NPL and SPL per target category (all maps), one bar per policy."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    policies = sorted({k[0] for k in summary})
    cats = [c for c in [*CATEGORY_NAMES.values(), "all"] if any(k[2] == c for k in summary)]
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    width = 0.8 / max(len(policies), 1)
    x = np.arange(len(cats))
    for ax, metric, label in zip(
        axes, ("npl", "spl"), ("NPL (lower is better)", "SPL"), strict=True
    ):
        for i, p in enumerate(policies):
            vals = [summary.get((p, "all", c), {}).get(metric, (np.nan, np.nan, 0)) for c in cats]
            ax.bar(
                x + i * width,
                [v[0] for v in vals],
                width,
                yerr=[v[1] for v in vals],
                label=p,
                capsize=2,
            )
        ax.set_xticks(x + width * (len(policies) - 1) / 2, cats)
        ax.set_ylabel(label)
        ax.grid(axis="y", alpha=0.3)
    axes[0].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_trajectories(scene: WirelessScene, trajectories: dict, seed: int, path: Path) -> Path:
    """Trajectories of every policy (seed ``seed``) to every target on the floorplan."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    policies = sorted({k[0] for k in trajectories})
    fig, axes = plt.subplots(1, len(policies), figsize=(5 * len(policies), 5), squeeze=False)
    img = np.where(scene.free, 1.0, 0.55)
    for ax, p in zip(axes[0], policies, strict=True):
        ax.imshow(img, extent=scene.extent_xy_m(), origin="upper", cmap="gray", vmin=0, vmax=1)
        for t in range(scene.n_tx):
            tr = trajectories.get((p, t, seed))
            if tr is None:
                continue
            (line,) = ax.plot(tr[:, 0], tr[:, 1], lw=1)
            ax.plot(*scene.tx_position[t, :2], "*", color=line.get_color(), ms=9)
        ax.plot(*scene.start_pose[:2], "ko", ms=5)
        ax.set_title(f"{scene.name}: {p} (seed {seed})")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_aspect("equal")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def evaluate(
    policies: Sequence[str],
    maps: Sequence[str],
    seeds: int,
    out_dir: str | Path,
    stores_dir: str | Path | None = None,
    train_maps: Sequence[str] = (),
    config: NavConfig = DEFAULT_NAV,
    planner: PlannerConfig = DEFAULT_PLANNER,
    n_targets: int = 10,
    log: Callable[[str], None] = print,
) -> dict:
    """Run the protocol and write ``episodes.csv``, ``summary.csv``, ``results.md``,
    ``npl_spl.png`` and ``trajectories_<map>.png`` into ``out_dir``. Returns the summary."""
    if seeds < 1:
        raise ConfigError(f"--seeds must be >= 1, got {seeds}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if stores_dir is None:
        log("NOTE: no --stores given: using the geometric TEST field (not ray-traced data)")
    train_cache: list[WirelessScene] = []

    def train_scenes() -> list[WirelessScene]:
        if not train_cache:
            if not train_maps:
                raise ConfigError("the wan policy needs --train-maps")
            for m in train_maps:
                log(f"loading training map {m}")
                train_cache.append(load_scene(m, stores_dir, n_targets))
        return train_cache

    specs = [policy_spec(p, train_scenes, out_dir=out) for p in policies]
    notes = []
    for spec in specs:
        if "confusion_matrix" in spec.info:
            cm = spec.info["confusion_matrix"]
            notes.append(_confusion_markdown(spec.name, cm, spec.info["accuracy"]))
            log(f"{spec.name}: link-state classifier hold-out accuracy {spec.info['accuracy']:.3f}")
    rows: list[dict] = []
    for m in maps:
        t0 = time.perf_counter()
        scene = load_scene(m, stores_dir, n_targets)
        r, traj = evaluate_scene(scene, specs, range(seeds), config, planner, log)
        rows += r
        plot_trajectories(scene, traj, 0, out / f"trajectories_{m}.png")
        log(f"{m}: {len(r)} episodes in {time.perf_counter() - t0:.1f} s")
    summary = summarise(rows)
    write_csv(rows, out / "episodes.csv")
    write_summary_csv(summary, out / "summary.csv")
    plot_bars(summary, out / "npl_spl.png")
    src = f"stores in {stores_dir}" if stores_dir else "the geometric TEST field (not ray-traced)"
    md = [f"# Navigation results\n\nMaps {', '.join(maps)}; {seeds} seeds; scenes from {src}.\n"]
    for metric, title in (
        ("npl", "NPL (actions / oracle actions, lower is better)"),
        ("spl", "SPL (higher is better)"),
        ("success", "Success rate"),
    ):
        md += [f"## {title}\n", markdown_table(summary, metric), ""]
    md += notes
    (out / "results.md").write_text("\n".join(md) + "\n")
    return summary


def _confusion_markdown(name: str, cm: np.ndarray, acc: float) -> str:
    labels = list(CATEGORY_NAMES.values())
    lines = [
        f"## {name}: link-state classifier confusion matrix (hold-out, accuracy {acc:.3f})\n",
        "| true \\ predicted | " + " | ".join(labels) + " |",
        "|---|" + "---|" * len(labels),
    ]
    for i, lab in enumerate(labels):
        lines.append(f"| {lab} | " + " | ".join(str(int(v)) for v in cm[i]) + " |")
    return "\n".join(lines) + "\n"


__all__ = [
    "BUILTIN_POLICIES",
    "OracleAgent",
    "evaluate",
    "evaluate_scene",
    "load_scene",
    "policy_spec",
]
