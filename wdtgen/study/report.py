"""Markdown tables of an evaluation (``results.md``).

Main table: one row per policy (diagnostics labelled), per target category and all: success
rate, NPL over all episodes, NPL over successful episodes, SPL, each mean +- std over seeds; then
the same per map, the median end-of-episode pose error, and the WAN classifier's confusion
matrix. The definitions are stated in the file.
"""

from __future__ import annotations

import numpy as np

from ..constants import LINK_STATE_SHORT
from .metrics import ALL, CATEGORY_ORDER, FIGURES

FIGURE_TITLES = {
    "success": "success rate",
    "npl": "NPL (all episodes; a failure counts its actions)",
    "npl_success": "NPL (successful episodes)",
    "spl": "SPL",
}

DEFINITIONS = """\
Definitions. NPL of an episode = its local actions / the noise-free oracle's minimal actions for
the same (map, target); a failed episode counts with the actions it took (the cap). SPL =
success x l / max(p, l), l the shortest configuration-space path length, p the length travelled.
Each figure is averaged over one seed's episodes, then given as mean ± std over seeds. Target
categories: the link state seen from the start (LOS, NLOS1 first-order, NLOS2 higher-order; a
target in outage counts as NLOS2). Policies marked (diagnostic) see ground truth: they check the
navigation stack and are not baselines.
"""


def _cell(st, fig: str, digits: int = 2) -> str:
    if st is None:
        return "–"
    mean, std, n = st[fig]
    if not np.isfinite(mean):
        return "–"
    return f"{mean:.{digits}f} ± {std:.{digits}f}"


def _policies(summary: dict) -> list[str]:
    order = {"oracle": 0}
    names = sorted({k[0] for k in summary})
    return sorted(names, key=lambda p: (order.get(p, 2 if "(diagnostic)" in p else 1), p))


def category_table(summary: dict, map_name: str = ALL) -> str:
    """Rows policies; columns category x figure for one map (or all maps)."""
    cats = [c for c in CATEGORY_ORDER if any(k[1] == map_name and k[2] == c for k in summary)]
    head = ["policy"] + [
        f"{c} {FIGURE_TITLES[f].split(' (')[0]}{'' if f != 'npl_success' else ' (succ.)'}"
        for c in cats
        for f in FIGURES
    ]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for p in _policies(summary):
        cells = [_cell(summary.get((p, map_name, c)), f) for c in cats for f in FIGURES]
        lines.append(f"| {p} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def compact_table(summary: dict, map_name: str = ALL) -> str:
    """Rows policies; columns: success, NPL LOS / NLOS1 / NLOS2 / all (all episodes), NPL all
    (successful), SPL all, episodes, median pose error."""
    head = [
        "policy",
        "success",
        "NPL LOS",
        "NPL NLOS1",
        "NPL NLOS2",
        "NPL all",
        "NPL all (succ.)",
        "SPL",
        "episodes",
        "pose error [m]",
    ]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for p in _policies(summary):
        a = summary.get((p, map_name, ALL))
        if a is None:
            continue
        cells = [_cell(a, "success")]
        cells += [_cell(summary.get((p, map_name, c)), "npl") for c in CATEGORY_ORDER]
        cells += [
            _cell(a, "npl_success"),
            _cell(a, "spl"),
            str(a["episodes"]),
            f"{a['pose_error_m']:.2f}",
        ]
        lines.append(f"| {p} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def confusion_markdown(name: str, cm: np.ndarray, acc: float) -> str:
    labels = [LINK_STATE_SHORT[k] for k in sorted(LINK_STATE_SHORT)]
    lines = [
        f"### {name}: link-state classifier confusion matrix (hold-out, accuracy {acc:.3f})\n",
        "| true \\ predicted | " + " | ".join(labels) + " |",
        "|---|" + "---|" * len(labels),
    ]
    for i, lab in enumerate(labels):
        lines.append(f"| {lab} | " + " | ".join(str(int(v)) for v in cm[i]) + " |")
    return "\n".join(lines) + "\n"


def results_markdown(cfg, specs, summary: dict, wall_s: float) -> str:
    """The whole ``results.md`` of an evaluation."""
    src = "the geometric TEST field (not ray-traced)" if cfg.test_field else "ray-traced stores"
    md = [
        "# Navigation results\n",
        f"Maps {', '.join(cfg.maps)}; {cfg.seeds} seeds per target; scenes from {src}; "
        f"robot radius {cfg.nav.robot_radius_m} m, map {cfg.nav.map_resolution_m} m, "
        f"noise {'on' if cfg.nav.actuation_noise or cfg.nav.odometry_noise else 'off'}, "
        f"scan matching {'on' if cfg.nav.scan_matching else 'off'}; {wall_s:.0f} s. "
        "Every setting: `config.toml`.\n",
        DEFINITIONS,
        "## All maps\n",
        compact_table(summary),
        "",
        "### Per category\n",
        category_table(summary),
        "",
    ]
    for m in sorted({k[1] for k in summary if k[1] != ALL}):
        md += [f"## {m}\n", compact_table(summary, m), ""]
    for spec in specs:
        if "confusion_matrix" in spec.info:
            md.append(
                confusion_markdown(spec.name, spec.info["confusion_matrix"], spec.info["accuracy"])
            )
    return "\n".join(md) + "\n"
