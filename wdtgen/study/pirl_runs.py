"""The PIRL report's runs: each run's configuration, budget and logs (``config.json``, the CSV
logs) and the sample-efficiency section (episodes per task, bar plot).
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import torch


def _rows(path: Path) -> list[dict]:
    return list(csv.DictReader(path.open())) if path.exists() else []


def run_info(run: Path) -> dict:
    """A run's config and logs, cut at its checkpoint (rows written after it do not count)."""
    cfg = json.loads((run / "config.json").read_text())
    logs = {n: _rows(run / f"{n}.csv") for n in ("tasks", "updates", "episodes")}
    stages = None
    seconds = 0.0
    if (run / "checkpoint.pt").exists():
        st = torch.load(run / "checkpoint.pt", weights_only=False)["state"]
        stages = f"{st['stage']}"
        logs = {n: rows[: st["rows"][n]] for n, rows in logs.items()}
        seconds = float(st["seconds"])
    else:
        seconds = float(logs["updates"][-1]["seconds"]) if logs["updates"] else 0.0
    from ..pirl.tasks import build_schedule
    from ..pirl.train_config import TrainConfig

    tc = TrainConfig.from_dict(cfg)
    n_tasks = len(tc.maps) * tc.targets_per_map  # maps carry 10 targets each
    total = len(build_schedule(n_tasks, tc.use_rotation, tc.seed, tc.rotation_max))
    done = stages if stages is not None else "?"
    return {
        "path": run,
        "cfg": cfg,
        "kind": cfg["reward"]["kind"],
        "seconds": seconds,
        "stages_done": f"{done} / {total}",
        **logs,
    }


def _fmt(v, spec=".2f") -> str:
    return "-" if v is None or (isinstance(v, float) and not np.isfinite(v)) else format(v, spec)


def sample_efficiency(infos: list[dict], out_dir: Path) -> list[str]:
    """Markdown + bar plot of the episodes needed per task on the first and a midway map."""
    md = ["## Sample efficiency: episodes per task\n"]
    md.append(
        "Episodes a task needed until at least 6 of the last 10 succeeded (capped at the "
        "run's episode budget; 'cap' marks a task that was not solved).\n"
    )
    series = {}
    reached = [
        [
            m
            for m in i["cfg"]["maps"]
            if any(t["map"] == m and t["phase"] == "main" for t in i["tasks"])
        ]
        for i in infos
    ]
    common = [m for m in reached[0] if all(m in r for r in reached[1:])] if reached else []
    chosen = common[:1] + ([common[len(common) // 2]] if len(common) > 1 else [])
    if common:
        md.append(
            f"First training map {common[0]}; midway map {chosen[-1]} (the middle of "
            f"the {len(common)} maps every run listed has reached: "
            f"{', '.join(common)}).\n"
        )
    elif reached:
        md.append("The runs share no training map: each run's own first and midway map.\n")
    for info, own in zip(infos, reached, strict=True):
        main = [t for t in info["tasks"] if t["phase"] == "main"]
        maps = chosen if common else own[:1] + ([own[len(own) // 2]] if len(own) > 1 else [])
        for m in maps:
            rows = [t for t in main if t["map"] == m]
            if rows:
                series[(info["path"].name, m)] = rows
    if not series:
        return md + ["(no finished task in the runs given)\n"]
    md += [
        "| run | map | task (target, category): episodes | mean episodes | solved |",
        "|---|---|---|---|---|",
    ]
    for (kind, m), rows in series.items():
        cells = ", ".join(
            f"{r['tx']} {r['category']}: {r['episodes']}" + ("" if r["solved"] == "1" else " cap")
            for r in rows
        )
        eps = [int(r["episodes"]) for r in rows]
        solved = sum(r["solved"] == "1" for r in rows)
        md.append(f"| {kind} | {m} | {cells} | {np.mean(eps):.1f} | {solved}/{len(rows)} |")
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        maps = sorted({m for _, m in series})
        fig, axes = plt.subplots(1, len(maps), figsize=(5 * len(maps), 3.2), squeeze=False)
        kinds = sorted({k for k, _ in series})
        for ax, m in zip(axes[0], maps, strict=True):
            for j, k in enumerate(kinds):
                rows = series.get((k, m), [])
                x = np.arange(len(rows)) + (j - (len(kinds) - 1) / 2) * 0.8 / len(kinds)
                ax.bar(x, [int(r["episodes"]) for r in rows], 0.8 / len(kinds), label=k)
            ax.set_title(f"{m}: episodes per task")
            ax.set_xlabel("task (targets in category order)")
            ax.legend()
        fig.tight_layout()
        png = out_dir / "pirl_sample_efficiency.png"
        fig.savefig(png, dpi=90)
        plt.close(fig)
        md.append(f"\n![episodes per task]({png.name})\n")
    except ImportError:  # matplotlib is optional
        pass
    return md
