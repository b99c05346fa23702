"""The PIRL experiment report (``docs/results.md``), generated from training runs and an
evaluation folder; nothing in it is typed by hand.

Sections: what was run (configs and budgets, read from each run's ``config.json``); sample
efficiency (episodes per task, first and midway training map, bar plot); zero-shot NPL / SPL /
success per category and per map (from ``wdtgen evaluate``'s ``summary.csv``); ablations (NPL of
``no-snr`` / ``no-ls`` against ``pirl``); interpretability (1,000 sampled directions at a LOS, a
first-order and a higher-order NLOS position against the AoA / best-SNR direction, and the
gradient of the policy output with respect to each input feature).
"""

from __future__ import annotations

import subprocess
import time
from pathlib import Path

from ..pirl.policy import load_network
from .pirl_interpret import alignment_table, interpretability
from .pirl_runs import run_info, sample_efficiency
from .pirl_zero_shot import ablations, goal_check, zero_shot


def write_results(
    runs: list[str | Path],
    eval_dirs,
    out: str | Path,
    stores_dir: str | None = None,
    map_name: str = "synth-P",
    notes: list[str] | None = None,
    secondary_dirs=(),
    title: str = "Gibson split: trained on A..O, zero-shot on P..U",
    secondary_title: str = "Procedural catalogue: trained on synth-A..O, zero-shot on synth-P..U",
    test_scene=None,
) -> Path:
    """Write the report to ``out`` (plots beside it): the runs, the main zero-shot evaluation
    (``eval_dirs``) with the goal check and the ablations, the secondary one
    (``secondary_dirs``), sample efficiency and interpretability. ``notes`` (provenance
    remarks) go under the main heading. Without ``stores_dir`` the interpretability map comes from
    the TEST field's scene factory ``test_scene``. Returns the path."""
    from ..pirl.tasks import load_scene

    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    infos = [run_info(Path(r)) for r in runs]
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=False
        ).stdout.strip()
    except OSError:
        commit = ""
    md = [
        "# PIRL experiment results\n",
        f"Generated {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} by `wdtgen "
        f"pirl-results` (commit {commit or '?'}). Every number below is measured by the runs "
        "listed here.\n",
        "## Runs\n",
        "| run | reward | seed | data | maps | targets/map | episode cap/task | actions/episode "
        "| rotation | stages done / scheduled | episodes | updates | train time [s] |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for i in infos:
        c = i["cfg"]
        data = "geometric TEST field" if c["test_field"] else "stores"
        maps = c["maps"]
        maps = f"{maps[0]}..{maps[-1]} ({len(maps)})" if len(maps) > 3 else ", ".join(maps)
        rot = c.get("rotation")
        rot = "on" if (rot or (rot is None and c["reward"]["kind"] == "nprl")) else "off"
        if rot == "on" and c.get("rotation_max") is not None:
            rot += f" (<= {c['rotation_max']} per task)"
        md.append(
            f"| {i['path'].name} | {i['kind']} | {c['seed']} | {data} | {maps} | "
            f"{c['targets_per_map']} | {c['max_episodes']} | {c['nav']['max_actions']} | {rot} | "
            f"{i['stages_done']} | {len(i['episodes'])} | {len(i['updates'])} | "
            f"{i['seconds']:.0f} |"
        )
    md.append("")
    if isinstance(eval_dirs, str | Path):
        eval_dirs = [eval_dirs]
    main, summary = zero_shot(
        [Path(d) for d in eval_dirs or []], title, out.parent, "pirl_zero_shot.png"
    )
    md += main[:1] + [f"Note: {n}\n" for n in notes or []] + main[1:]
    md += goal_check(summary)
    md += ablations(summary)
    if secondary_dirs:
        sec, _ = zero_shot(
            [Path(d) for d in secondary_dirs],
            secondary_title,
            out.parent,
            "pirl_zero_shot_procedural.png",
        )
        md += sec
    md += sample_efficiency(infos, out.parent)
    md.append("")
    pirl = [i for i in infos if i["kind"] == "pirl"] or infos
    scene = None
    if pirl:
        pol = pirl[0]["path"] / f"{pirl[0]['kind']}.pt"
        if pol.exists():
            scene = load_scene(map_name, stores_dir, stores_dir is None, test_scene=test_scene)
            md += interpretability(pol, scene, out.parent)
    if scene is not None and len(infos) > 1:
        md += [
            f"### Alignment of every run's policy (map {scene.name})\n",
            "| run | LOS | NLOS1 | NLOS2 |",
            "|---|---|---|---|",
        ]
        uniform = None
        for i in infos:
            f = i["path"] / f"{i['kind']}.pt"
            if not f.exists():
                continue
            rows = alignment_table(load_network(f)[0], scene)[3:]
            cells = [r.split("|")[3].strip() for r in rows]
            uniform = [r.split("|")[4].strip() for r in rows]
            md.append(f"| {i['path'].name} ({i['kind']}) | " + " | ".join(cells) + " |")
        if uniform:
            md.append("| uniform policy | " + " | ".join(uniform) + " |")
        md.append("")
    out.write_text("\n".join(md) + "\n")
    return out
