"""Navigation metrics of the study protocol: NPL, SPL, success, and their aggregates.

Per episode (:func:`episode_row`):

* **NPL** (navigation path length) = the episode's local actions / the noise-free oracle's minimal
  actions for the same (map, target). An episode that fails counts with the actions it took,
  i.e. the action cap. Lower is better; 1 is the oracle.
* **SPL** (Anderson et al. 2018) = success x l / max(p, l), l the shortest geodesic length from the
  start to the target's success disc in the robot's configuration space, p the length travelled.
* **success**: the true position ended within the success radius of the target.

Aggregates (:func:`summarise`), per (policy, map, category) with ``"all"`` groups: each figure is
first averaged over the episodes of one seed, then reported as mean +- std over seeds:

* ``success`` the success rate;
* ``npl`` NPL over all episodes (failures at their action count);
* ``npl_success`` NPL over the successful episodes only (seeds without any success are left out);
* ``spl``; and ``pose_error_m`` the median end-of-episode pose-estimate error [m].
"""

from __future__ import annotations

import csv
from collections import defaultdict
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from ..constants import CATEGORY_NAMES

#: Figures of a summary, in table order.
FIGURES = ("success", "npl", "npl_success", "spl")
ALL = "all"
CATEGORY_ORDER = [*CATEGORY_NAMES.values(), ALL]


def npl(actions: float, oracle_actions: float) -> float:
    """actions / oracle_actions (NaN when the oracle needs no action)."""
    return float(actions) / float(oracle_actions) if oracle_actions > 0 else float("nan")


def spl(success: bool, shortest_m: float, path_length_m: float) -> float:
    """success x shortest / max(path length, shortest); 1 when both lengths are 0 and success."""
    if not success:
        return 0.0
    denom = max(float(path_length_m), float(shortest_m))
    return 1.0 if denom <= 0 else float(shortest_m) / denom


def episode_row(policy: str, kind: str, record, oracle_actions: int) -> dict:
    """One CSV row of an :class:`~wdtgen.nav.records.EpisodeRecord`."""
    return {
        "policy": policy,
        "kind": kind,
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
        "pose_error_m": round(record.pose_error_m, 4),
        "global_steps": record.n_global,
        "collisions": record.collisions,
    }


def _per_seed(by_seed: dict, fn) -> list[float]:
    out = []
    for eps in by_seed.values():
        v = fn(eps)
        if v is not None and np.isfinite(v):
            out.append(float(v))
    return out


def summarise(rows: Iterable[dict]) -> dict:
    """``{(policy, map, category): {figure: (mean, std, n_seeds), "episodes": n,
    "pose_error_m": median}}`` including ``map = "all"`` and ``category = "all"`` groups."""
    groups: dict = defaultdict(lambda: defaultdict(list))
    for r in rows:
        for m in (r["map"], ALL):
            for c in (r["category"], ALL):
                groups[(r["policy"], m, c)][r["seed"]].append(r)

    def mean_of(key, only_success=False):
        def fn(eps):
            vals = [float(e[key]) for e in eps if (int(e["success"]) or not only_success)]
            vals = [v for v in vals if np.isfinite(v)]
            return np.mean(vals) if vals else None

        return fn

    out = {}
    for key, by_seed in groups.items():
        stats: dict = {}
        for fig, fn in (
            ("success", mean_of("success")),
            ("npl", mean_of("npl")),
            ("npl_success", mean_of("npl", only_success=True)),
            ("spl", mean_of("spl")),
        ):
            vals = _per_seed(by_seed, fn)
            stats[fig] = (
                (float(np.mean(vals)), float(np.std(vals)), len(vals))
                if vals
                else (float("nan"), float("nan"), 0)
            )
        eps = [e for v in by_seed.values() for e in v]
        stats["episodes"] = len(eps)
        pe = [float(e["pose_error_m"]) for e in eps if "pose_error_m" in e]
        stats["pose_error_m"] = float(np.median(pe)) if pe else float("nan")
        out[key] = stats
    return out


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


def read_csv(path: str | Path) -> list[dict]:
    """Episode rows of an ``episodes.csv`` (numbers parsed)."""
    rows = []
    with Path(path).open(newline="") as f:
        for r in csv.DictReader(f):
            for k in (
                "target",
                "seed",
                "success",
                "actions",
                "oracle_actions",
                "global_steps",
                "collisions",
            ):
                if k in r and r[k] != "":
                    r[k] = int(float(r[k]))
            for k in ("path_length_m", "shortest_m", "npl", "spl", "pose_error_m"):
                if k in r and r[k] != "":
                    r[k] = float(r[k])
            rows.append(r)
    return rows


def write_summary_csv(summary: dict, path: str | Path) -> Path:
    path = Path(path)
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(
            ["policy", "map", "category", "episodes", "pose_error_median_m"]
            + [f"{m}_{s}" for m in FIGURES for s in ("mean", "std")]
        )
        for (p, m, c), st in sorted(summary.items()):
            vals = []
            for fig in FIGURES:
                vals += [f"{st[fig][0]:.4f}", f"{st[fig][1]:.4f}"]
            w.writerow([p, m, c, st["episodes"], f"{st['pose_error_m']:.4f}", *vals])
    return path
