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

import csv
import json
import subprocess
import time
from pathlib import Path

import numpy as np
import torch

from .features import N_PATHS, PATH_FEATURES, encode_wireless, strongest_aoa_deg
from .policy import load_network
from .rewards import best_snr_direction

FEATURE_NAMES = ("SNR", "sin AoA", "cos AoA", "sin AoD", "cos AoD", "valid")
CATEGORIES = ("LOS", "NLOS1", "NLOS2")


def _rows(path: Path) -> list[dict]:
    return list(csv.DictReader(path.open())) if path.exists() else []


def _run_info(run: Path) -> dict:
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
    from .train import TrainConfig, build_schedule

    tc = TrainConfig.from_dict(cfg)
    n_tasks = len(tc.maps) * tc.targets_per_map  # maps carry 10 targets each
    total = len(build_schedule(n_tasks, tc.use_rotation, tc.seed))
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


#: The study's reported zero-shot PIRL figures (NPL per category, success rate): the goal.
STUDY_PIRL = {"LOS": 1.01, "NLOS1": 1.4, "NLOS2": 2.6, "success": 1.0}


def study_comparison(get: dict, policies: list[str]) -> list[str]:
    """The goal check: measured PIRL (and its training-seed reruns ``pirl-s<k>``) against the
    study's figures, and ``pirl`` against every other policy in higher-order NLOS (NPL, lower is
    better)."""
    if ("pirl", "all", "all") not in get:
        return []
    md = [
        "### PIRL against the study's reported figures (the goal)\n",
        "| | NPL LOS | NPL NLOS1 | NPL NLOS2 | success (all) |",
        "|---|---|---|---|---|",
        f"| study (reported) | {STUDY_PIRL['LOS']:.2f} | {STUDY_PIRL['NLOS1']:.2f} | "
        f"{STUDY_PIRL['NLOS2']:.2f} | {STUDY_PIRL['success']:.2f} |",
    ]
    runs = [q for q in policies if q == "pirl" or q.startswith("pirl-s")]  # + seed reruns
    for name in runs:
        if (name, "all", "all") not in get:
            continue
        cells = [
            _fmt(float(get[(name, "all", c)]["npl_mean"])) if (name, "all", c) in get else "-"
            for c in CATEGORIES
        ]
        succ = float(get[(name, "all", "all")]["success_mean"])
        md.append(f"| {name} (measured here) | {' | '.join(cells)} | {succ:.2f} |")
    md.append("")
    ref = get.get(("pirl", "all", "NLOS2"))
    if ref is not None:
        mine = float(ref["npl_mean"])
        for p in policies:
            o = get.get((p, "all", "NLOS2"))
            if p in runs or p == "oracle" or o is None:
                continue
            other = float(o["npl_mean"])
            word = "better than" if mine < other else "not better than"
            md.append(f"- higher-order NLOS: pirl NPL {mine:.2f} is {word} {p} ({other:.2f})")
        md.append("")
    return md


def zero_shot(eval_dirs: list[Path], out_dir: Path | None = None) -> list[str]:
    """Zero-shot tables from the ``episodes.csv`` of one or more ``wdtgen evaluate`` folders
    (an episode already read from an earlier folder is not read again); with ``out_dir``, also
    the NPL / SPL bar plot of the merged episodes (``pirl_zero_shot.png``)."""
    md = ["## Zero-shot navigation on the test maps\n"]
    from ..study.metrics import FIGURES, read_csv, summarise

    episodes, seen = [], set()
    for d in eval_dirs:  # episode rows of all folders, first occurrence wins
        path = d / "episodes.csv"
        for r in read_csv(path) if path.exists() else []:
            key = (r["policy"], r["map"], r["target"], r["seed"])
            if key not in seen:
                seen.add(key)
                episodes.append(r)
    rows = []
    merged = summarise(episodes)
    for (p, m, c), st in merged.items():
        row = {"policy": p, "map": m, "category": c, "episodes": st["episodes"]}
        for metric in FIGURES:
            mean, std, _ = st[metric]
            row[f"{metric}_mean"], row[f"{metric}_std"] = mean, std
        rows.append(row)
    if not rows:
        return md + ["(no evaluation given: run `wdtgen evaluate` and pass `--eval DIR`)\n"]
    md.append(
        "From the episodes of `wdtgen evaluate` in "
        + ", ".join(f"`{d}`" for d in eval_dirs)
        + " (merged; each policy x map x target x seed once).\n"
    )
    policies = list(dict.fromkeys(r["policy"] for r in rows))
    maps = [m for m in dict.fromkeys(r["map"] for r in rows) if m != "all"]
    plot = ""
    if out_dir is not None:
        try:
            from ..study.plots import plot_bars

            png = plot_bars(merged, out_dir / "pirl_zero_shot.png")
            plot = f"\n![NPL and SPL per category]({png.name})\n"
        except ImportError:  # matplotlib is optional
            pass
    get = {(r["policy"], r["map"], r["category"]): r for r in rows}
    n_ep = {p: get.get((p, "all", "all"), {}).get("episodes", "?") for p in policies}
    md.append(
        f"Maps {', '.join(maps)}; episodes per policy: "
        + ", ".join(f"{p} {n}" for p, n in n_ep.items())
        + ".\n"
    )
    for metric, title in (
        ("npl", "NPL (lower is better)"),
        ("success", "Success rate"),
        ("spl", "SPL (higher is better)"),
    ):
        md += [
            f"### {title}, all test maps\n",
            "| policy | " + " | ".join(CATEGORIES) + " | all |",
            "|---|" + "---|" * (len(CATEGORIES) + 1),
        ]
        for p in policies:
            cells = []
            for c in (*CATEGORIES, "all"):
                r = get.get((p, "all", c))
                cells.append(
                    f"{float(r[metric + '_mean']):.2f} ± {float(r[metric + '_std']):.2f}"
                    if r
                    else "-"
                )
            md.append(f"| {p} | " + " | ".join(cells) + " |")
        md.append("")
    if plot:
        md.append(plot)
    md += ["### NPL per map and category\n"]
    cols = [(m, c) for m in maps for c in CATEGORIES if any((p, m, c) in get for p in policies)]
    md += [
        "| policy | " + " | ".join(f"{m} {c}" for m, c in cols) + " |",
        "|---|" + "---|" * len(cols),
    ]
    for p in policies:
        cells = [
            f"{float(get[(p, m, c)]['npl_mean']):.2f}" if (p, m, c) in get else "-" for m, c in cols
        ]
        md.append(f"| {p} | " + " | ".join(cells) + " |")
    md.append("")
    md += study_comparison(get, policies)
    abl = [p for p in policies if p in ("pirl", "no-snr", "no-ls", "pirl-printed", "nprl")]
    if not any(p in ("no-snr", "no-ls") for p in abl):
        md += [
            "## Ablations\n",
            "(no `no-snr` / `no-ls` policy in the evaluation given; the "
            "training-side comparison is in the sample-efficiency table)\n",
        ]
    else:
        md += [
            "## Ablations (NPL per category, all test maps)\n",
            "| reward | " + " | ".join(CATEGORIES) + " | all |",
            "|---|" + "---|" * (len(CATEGORIES) + 1),
        ]
        for p in abl:
            cells = [
                _fmt(float(get[(p, "all", c)]["npl_mean"])) if (p, "all", c) in get else "-"
                for c in (*CATEGORIES, "all")
            ]
            md.append(f"| {p} | " + " | ".join(cells) + " |")
        md.append("")
    return md


def probe_positions(scene, seed: int = 0) -> list[tuple[str, int, np.ndarray]]:
    """[(category, target, xy)] one RX point per link state LOS / NLOS1 / NLOS2 (with a detected
    path), for the target whose field has the most of these states; nearest to the start."""
    best_t = max(range(scene.n_tx), key=lambda t: len(set(scene.link_state[t].tolist()) - {3}))
    out = []
    start = scene.start_pose[:2]
    for s, name in enumerate(CATEGORIES):
        ok = (scene.link_state[best_t] == s) & np.isfinite(scene.est_snr_db[best_t]).any(-1)
        idx = np.flatnonzero(ok)
        if idx.size:
            d = np.hypot(*(scene.rx_position[idx, :2] - start).T)
            out.append((name, best_t, scene.rx_position[idx[np.argmin(d)], :2]))
    return out


def alignment_table(net, scene, n_points: int = 200, seed: int = 0) -> list[str]:
    """Share of the policy's direction probability within +-30 deg of the physics reference
    (strongest AoA in LOS / NLOS1, nu in NLOS2), averaged over up to ``n_points`` random RX
    points per category (all targets), against a uniform policy's share."""
    rng = np.random.default_rng(seed)
    bins = net.bin_centres_rad().numpy()
    md = [
        "Alignment over many positions (fresh GRU state each): mean probability mass within "
        "+-30 deg of the reference, policy vs a uniform policy.\n",
        "| category | positions | policy | uniform |",
        "|---|---|---|---|",
    ]
    T, R = scene.link_state.shape
    for s, name in enumerate(CATEGORIES):
        tt, rr = np.nonzero((scene.link_state == s) & np.isfinite(scene.est_snr_db).any(-1))
        if tt.size == 0:
            md.append(f"| {name} | 0 | - | - |")
            continue
        pick = rng.choice(tt.size, size=min(n_points, tt.size), replace=False)
        tt, rr = tt[pick], rr[pick]
        w = np.stack(
            [scene.est_snr_db[tt, rr], scene.est_aoa_az_deg[tt, rr], scene.est_aod_az_deg[tt, rr]],
            axis=-1,
        )
        if name == "NLOS2":
            ref = np.array(
                [
                    best_snr_direction(scene, int(t), scene.rx_position[r, None, :2])[0][0]
                    for t, r in zip(tt, rr, strict=True)
                ]
            )
        else:
            ref = np.radians(strongest_aoa_deg(w))
        x = torch.from_numpy(encode_wireless(w))[:, None]
        with torch.no_grad():
            p = torch.softmax(net(x, net.initial_state(len(x)))[0][:, 0], -1).numpy()
        near = np.abs((bins[None, :] - ref[:, None] + np.pi) % (2 * np.pi) - np.pi)
        near = near <= np.radians(30) + 1e-9
        md.append(
            f"| {name} | {len(x)} | {(p * near).sum(1).mean():.3f} | {near.mean(1).mean():.3f} |"
        )
    return md


def interpretability(
    policy_path: Path, scene, out_dir: Path, n: int = 1000, seed: int = 0
) -> list[str]:
    """Direction histograms and input gradients of a trained policy at probe positions."""
    net, _ = load_network(policy_path)
    md = [
        f"## Interpretability ({policy_path.parent.name}/{policy_path.name}, map {scene.name})\n",
        f"{n} directions sampled from the policy (fresh GRU state) at one position per link "
        "state; the reference direction is the strongest-path AoA in LOS / first-order NLOS "
        "and the best-SNR direction nu in higher-order NLOS. 'within 30 deg' is the share of "
        "samples within +-30 deg of the reference.\n",
        "| position | target | reference [deg] | strongest AoA [deg] | mode [deg] | "
        "circular mean [deg] | "
        "within 30 deg | gradient share: " + " / ".join(FEATURE_NAMES) + " |",
        "|---|---|---|---|---|---|---|---|",
    ]
    gen = torch.Generator().manual_seed(seed)
    bins = net.bin_centres_rad().numpy()
    hists = []
    for name, t, xy in probe_positions(scene):
        w = scene.wireless(np.int64(t), xy)
        if name == "NLOS2":
            ref = float(best_snr_direction(scene, t, xy[None])[0][0])
        else:
            ref = float(np.radians(strongest_aoa_deg(w)))
        x = torch.from_numpy(encode_wireless(w))[None, None].requires_grad_(True)
        logits, _, _, _ = net(x, net.initial_state(1))
        p = torch.softmax(logits[0, 0], -1)
        k = int(p.argmax())
        torch.log_softmax(logits[0, 0], -1)[k].backward()
        g = x.grad[0, 0].reshape(N_PATHS, PATH_FEATURES).abs().sum(0).numpy()
        share = g / max(g.sum(), 1e-12)
        samples = torch.multinomial(p.detach(), n, replacement=True, generator=gen).numpy()
        ang = bins[samples]
        cmean = float(np.arctan2(np.sin(ang).mean(), np.cos(ang).mean()))
        err = np.abs((ang - ref + np.pi) % (2 * np.pi) - np.pi)
        aoa = float(np.radians(strongest_aoa_deg(w)))
        hists.append((name, np.bincount(samples, minlength=len(bins)), ref, aoa))
        md.append(
            f"| {name} ({xy[0]:.2f}, {xy[1]:.2f}) | {t} | {np.degrees(ref) % 360:.0f} | "
            f"{np.degrees(aoa) % 360:.0f} | "
            f"{np.degrees(bins[k]):.0f} | {np.degrees(cmean) % 360:.0f} | "
            f"{(err <= np.radians(30)).mean():.2f} | "
            + " / ".join(f"{v:.2f}" for v in share)
            + " |"
        )
    md += ["", *alignment_table(net, scene, seed=seed), ""]
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(
            1,
            len(hists),
            subplot_kw={"projection": "polar"},
            figsize=(4 * len(hists), 4),
            squeeze=False,
        )
        for ax, (name, h, ref, aoa) in zip(axes[0], hists, strict=True):
            ax.bar(bins, h, width=2 * np.pi / len(bins), alpha=0.7)
            ax.plot([ref, ref], [0, h.max()], "r-", lw=2, label="AoA" if name != "NLOS2" else "nu")
            if name == "NLOS2":
                ax.plot([aoa, aoa], [0, h.max()], "k--", lw=1.5, label="strongest AoA")
            ax.set_title(name)
            ax.legend(loc="lower right")
        fig.tight_layout()
        png = out_dir / "pirl_direction_histograms.png"
        fig.savefig(png, dpi=80)
        plt.close(fig)
        md.append(f"\n![sampled directions]({png.name})\n")
    except ImportError:
        pass
    return md


def write_results(
    runs: list[str | Path],
    eval_dirs,
    out: str | Path,
    stores_dir: str | None = None,
    map_name: str = "synth-P",
    notes: list[str] | None = None,
) -> Path:
    """Write the report to ``out`` (plots beside it); ``notes`` (provenance remarks) go under
    the zero-shot heading. Returns the path."""
    from .train import load_scene

    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    infos = [_run_info(Path(r)) for r in runs]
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
        "listed here; budgets much smaller than the study's are labelled as such.\n",
        "## Runs\n",
        "| run | reward | actions/episode | data | maps | targets/map | episode cap/task | "
        "stages done / scheduled | episodes | updates | train time [s] |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for i in infos:
        c = i["cfg"]
        data = "geometric TEST field" if c["test_field"] else f"stores {c['stores_dir']}"
        md.append(
            f"| {i['path'].name} | {i['kind']} | {c['nav']['max_actions']} | {data} | "
            f"{', '.join(c['maps'])} | {c['targets_per_map']} | {c['max_episodes']} | "
            f"{i['stages_done']} | {len(i['episodes'])} | {len(i['updates'])} | "
            f"{i['seconds']:.0f} |"
        )
    md.append("")
    md += sample_efficiency(infos, out.parent)
    md.append("")
    if isinstance(eval_dirs, str | Path):
        eval_dirs = [eval_dirs]
    zs = zero_shot([Path(d) for d in eval_dirs or []], out.parent)
    md += zs[:1] + [f"Note: {n}\n" for n in notes or []] + zs[1:]
    pirl = [i for i in infos if i["kind"] == "pirl"] or infos
    scene = None
    if pirl:
        pol = pirl[0]["path"] / f"{pirl[0]['kind']}.pt"
        if pol.exists():
            scene = load_scene(map_name, stores_dir, stores_dir is None)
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
