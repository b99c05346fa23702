"""Navigation metrics: NPL, SPL, success rate, and their tables.

* NPL (navigation path length ratio) = actions taken / actions of the noise-free oracle for the same
  (map, target); a failed episode counts with the actions it took (the cap). Closer to 1 is better.
* SPL (Anderson et al. 2018) = success x l / max(p, l), with l the shortest geodesic length from the
  start to the target's success disc in the robot's configuration space and p the length the robot
  actually travelled [m]. Higher is better.
* Success rate = share of episodes ending within the success radius of the target.

Aggregates are per (policy, map, category) — the category is the link state of the target seen
from the start — as mean +- std over seeds of the per-seed mean over targets.
"""

from __future__ import annotations

import csv
from collections import defaultdict
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from .scene import CATEGORY_NAMES

METRICS = ("npl", "spl", "success")
ALL = "all"


def npl(actions: float, oracle_actions: float) -> float:
    """actions / oracle_actions (NaN when the oracle needs no action)."""
    return float(actions) / float(oracle_actions) if oracle_actions > 0 else float("nan")


def spl(success: bool, shortest_m: float, path_length_m: float) -> float:
    """success x shortest / max(path length, shortest); 1 when both lengths are 0 and success."""
    if not success:
        return 0.0
    denom = max(float(path_length_m), float(shortest_m))
    return 1.0 if denom <= 0 else float(shortest_m) / denom


def episode_row(policy: str, record, oracle_actions: int) -> dict:
    """One CSV row of an :class:`~wdtgen.nav.agents.EpisodeRecord`."""
    return {
        "policy": policy,
        "map": record.map_name,
        "target": record.target,
        "seed": record.seed,
        "category": CATEGORY_NAMES.get(record.category, str(record.category)),
        "success": int(record.success),
        "actions": record.n_actions,
        "oracle_actions": int(oracle_actions),
        "path_length_m": round(record.path_length_m, 4),
        "shortest_m": round(record.shortest_m, 4),
        "npl": npl(record.n_actions, oracle_actions),
        "spl": spl(record.success, record.shortest_m, record.path_length_m),
    }


def summarise(rows: Iterable[dict]) -> dict:
    """{(policy, map, category): {metric: (mean, std, n_episodes)}} including ``map = "all"`` and
    ``category = "all"`` groups. Mean +- std over seeds of the per-seed mean over episodes."""
    groups: dict = defaultdict(lambda: defaultdict(list))
    for r in rows:
        for m in (r["map"], ALL):
            for c in (r["category"], ALL):
                groups[(r["policy"], m, c)][r["seed"]].append(r)
    out = {}
    for key, by_seed in groups.items():
        stats = {}
        n = sum(len(v) for v in by_seed.values())
        for metric in METRICS:
            per_seed = []
            for eps in by_seed.values():
                vals = np.array([float(e[metric]) for e in eps])
                vals = vals[np.isfinite(vals)]
                if vals.size:
                    per_seed.append(vals.mean())
            if per_seed:
                stats[metric] = (float(np.mean(per_seed)), float(np.std(per_seed)), n)
            else:
                stats[metric] = (float("nan"), float("nan"), n)
        out[key] = stats
    return out


def _columns(summary: dict) -> list[tuple[str, str]]:
    order = {name: i for i, name in enumerate([*CATEGORY_NAMES.values(), ALL])}
    maps = sorted({k[1] for k in summary if k[1] != ALL}) + [ALL]
    cats = sorted({k[2] for k in summary}, key=lambda c: order.get(c, 99))
    return [(m, c) for m in maps for c in cats if any(k[1:] == (m, c) for k in summary)]


def markdown_table(summary: dict, metric: str, digits: int = 2) -> str:
    """Rows policies, columns map x category, cells ``mean ± std``."""
    cols = _columns(summary)
    policies = sorted({k[0] for k in summary})
    head = "| policy | " + " | ".join(f"{m} {c}" for m, c in cols) + " |"
    sep = "|---|" + "---|" * len(cols)
    lines = [head, sep]
    for p in policies:
        cells = []
        for m, c in cols:
            st = summary.get((p, m, c))
            if st is None:
                cells.append("–")
            else:
                mean, std, n = st[metric]
                cells.append(f"{mean:.{digits}f} ± {std:.{digits}f}")
        lines.append(f"| {p} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def write_csv(rows: list[dict], path: str | Path) -> Path:
    path = Path(path)
    if not rows:
        path.write_text("")
        return path
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    return path


def write_summary_csv(summary: dict, path: str | Path) -> Path:
    path = Path(path)
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(
            ["policy", "map", "category", "episodes"]
            + [f"{m}_{s}" for m in METRICS for s in ("mean", "std")]
        )
        for (p, m, c), st in sorted(summary.items()):
            vals = []
            for metric in METRICS:
                vals += [f"{st[metric][0]:.4f}", f"{st[metric][1]:.4f}"]
            w.writerow([p, m, c, st[METRICS[0]][2], *vals])
    return path
