"""Figures of an evaluation: NPL / SPL / success bars per category, trajectories per map."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .metrics import ALL, CATEGORY_ORDER


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_bars(summary: dict, path: Path, title: str = "") -> Path:
    """Success, NPL (all episodes) and SPL per target category (all maps), one bar per policy;
    error bars are ± one standard deviation over seeds."""
    plt = _plt()
    policies = sorted({k[0] for k in summary})
    cats = [c for c in CATEGORY_ORDER if any(k[1] == ALL and k[2] == c for k in summary)]
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.2))
    width = 0.8 / max(len(policies), 1)
    x = np.arange(len(cats))
    for ax, metric, label in zip(
        axes,
        ("success", "npl", "spl"),
        ("success rate", "NPL, all episodes (lower is better)", "SPL (higher is better)"),
        strict=True,
    ):
        for i, p in enumerate(policies):
            vals = [summary.get((p, ALL, c), {}).get(metric, (np.nan, np.nan, 0)) for c in cats]
            ax.bar(
                x + i * width,
                [v[0] for v in vals],
                width,
                yerr=[v[1] for v in vals],
                label=p,
                capsize=2,
            )
        counts = [summary.get((policies[0], ALL, c), {}).get("episodes", 0) for c in cats]
        ax.set_xticks(
            x + width * (len(policies) - 1) / 2,
            [f"{c}\n({n} ep.)" for c, n in zip(cats, counts, strict=True)],
        )
        ax.set_ylabel(label)
        ax.grid(axis="y", alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle((title + "; " if title else "") + "error bars: ± 1 std over seeds")
    fig.tight_layout()
    fig.savefig(path, dpi=120, format="png")
    plt.close(fig)
    return path


def plot_trajectories(scene, trajectories: dict, seed: int, path: Path) -> Path:
    """Trajectories of every policy (seed ``seed``) to every target on the floorplan, with the
    start, the targets and a marker at each end: circle = success, cross = failure."""
    plt = _plt()
    from matplotlib.lines import Line2D

    policies = sorted({k[0] for k in trajectories}) or ["(none)"]
    fig, axes = plt.subplots(1, len(policies), figsize=(5.5 * len(policies), 5.5), squeeze=False)
    img = np.where(scene.free, 1.0, 0.55)
    colours = plt.cm.tab10(np.linspace(0, 1, 10))
    for ax, p in zip(axes[0], policies, strict=True):
        ax.imshow(img, extent=scene.extent_xy_m(), origin="upper", cmap="gray", vmin=0, vmax=1)
        for t in range(scene.n_tx):
            c = colours[t % 10]
            ax.plot(*scene.tx_position[t, :2], "*", color=c, ms=10, mec="k", mew=0.5)
            item = trajectories.get((p, t, seed))
            if item is None:
                continue
            tr, ok = item
            ax.plot(tr[:, 0], tr[:, 1], lw=1, color=c)
            ax.plot(*tr[-1], "o" if ok else "x", color=c, ms=7, mfc="none" if ok else c, mew=1.5)
        ax.plot(*scene.start_pose[:2], "ks", ms=6)
        ax.set_title(f"{scene.name}: {p} (seed {seed})")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_aspect("equal")
    handles = [
        Line2D([], [], marker="s", color="k", ls="", label="start"),
        Line2D([], [], marker="*", color="grey", ls="", ms=10, label="target (colour = path)"),
        Line2D([], [], marker="o", mfc="none", color="grey", ls="", label="end: success"),
        Line2D([], [], marker="x", color="grey", ls="", label="end: failure"),
    ]
    axes[0][0].legend(handles=handles, loc="lower left", fontsize=7, framealpha=0.8)
    fig.tight_layout()
    fig.savefig(path, dpi=110, format="png")
    plt.close(fig)
    return path
