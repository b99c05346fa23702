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
import re
import subprocess
import time
from pathlib import Path

import numpy as np
import torch

from ..pirl.features import N_PATHS, PATH_FEATURES, encode_wireless, strongest_aoa_deg
from ..pirl.policy import load_network
from ..pirl.rewards import best_snr_direction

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
    from ..pirl.train import TrainConfig, build_schedule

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


#: The study's reported zero-shot figures on its Gibson test maps (NPL per category, success).
STUDY_REPORTED = {
    "pirl": {"LOS": 1.01, "NLOS1": 1.41, "NLOS2": 2.60, "success": 1.0},
    "wan": {"LOS": 1.01, "NLOS1": 1.45, "NLOS2": 3.83, "success": 1.0},
}
#: The figures the product must reach (issues 11 and 12): NPL (all episodes) at most, success at
#: least, per policy.
TARGETS = {
    "heading-oracle (diagnostic)": {"LOS": 1.15, "NLOS1": 1.30, "NLOS2": 1.50, "success": 1.0},
    "wan": {"LOS": 1.05, "NLOS1": 1.45, "NLOS2": 3.0, "success": 0.98},
    "vslam": {"success": 0.95},
    "pirl": {"LOS": 1.02, "NLOS1": 1.35, "NLOS2": 2.2, "success": 0.99},
}
SEED_RUN = re.compile(r"^(?P<base>.+)-s(?P<seed>\d+)$")


def _episodes(eval_dirs: list[Path]) -> list[dict]:
    """Episode rows of ``wdtgen evaluate`` folders; an episode (policy, map, target, seed) read
    from an earlier folder is not read again (the oracle comes with every folder)."""
    from .metrics import read_csv

    out, seen = [], set()
    for d in eval_dirs:
        path = Path(d) / "episodes.csv"
        for r in read_csv(path) if path.exists() else []:
            key = (r["policy"], r["map"], r["target"], r["seed"])
            if key not in seen:
                seen.add(key)
                out.append(r)
    return out


def over_training_seeds(summary: dict) -> dict:
    """Summary entries ``<base> (k seeds)`` for policies named ``<base>-s<k>``: per figure the
    mean and std over the training seeds of each seed's mean (``n`` = training seeds)."""
    from .metrics import FIGURES

    groups: dict = {}
    for (p, m, c), st in summary.items():
        mt = SEED_RUN.match(p)
        if mt:
            groups.setdefault((mt["base"], m, c), []).append(st)
    out = {}
    for (base, m, c), sts in groups.items():
        if len(sts) < 2:
            continue
        entry = {
            "episodes": sum(s["episodes"] for s in sts),
            "pose_error_m": float(np.median([s["pose_error_m"] for s in sts])),
        }
        for fig in FIGURES:
            vals = [s[fig][0] for s in sts if np.isfinite(s[fig][0])]
            entry[fig] = (
                (float(np.mean(vals)), float(np.std(vals)), len(vals))
                if vals
                else (float("nan"), float("nan"), 0)
            )
        out[(f"{base} ({len(sts)} seeds)", m, c)] = entry
    return out


def _cell(st, fig) -> str:
    if st is None or not np.isfinite(st[fig][0]):
        return "-"
    return f"{st[fig][0]:.2f} ± {st[fig][1]:.2f}"


def _order(policies) -> list[str]:
    def key(p):
        if p == "oracle":
            return (0, p)
        if "(diagnostic)" in p:
            return (3, p)
        if p.startswith("pirl"):
            return (1, p)
        return (2, p)

    return sorted(set(policies), key=key)


def zero_shot(
    eval_dirs: list[Path], title: str, out_dir: Path | None = None, plot_name: str = ""
) -> tuple[list[str], dict]:
    """Tables of a zero-shot evaluation (merged episodes of ``eval_dirs``): per figure (success,
    NPL over all episodes, NPL over successful episodes, SPL) a table of policies x categories,
    the per-training-seed spread of ``*-s<k>`` runs, NPL and success per map, and the plot.
    Returns (markdown lines, the summary with the seed groups)."""
    from .metrics import CATEGORY_ORDER, summarise
    from .plots import plot_bars
    from .report import DEFINITIONS

    md = [f"## {title}\n"]
    episodes = _episodes(eval_dirs)
    if not episodes:
        return md + ["(no evaluation given: run `wdtgen evaluate` and pass its folder)\n"], {}
    summary = summarise(episodes)
    summary.update(over_training_seeds(summary))
    policies = _order(k[0] for k in summary)
    maps = sorted({k[1] for k in summary if k[1] != "all"})
    n_ep = {
        p: summary[(p, "all", "all")]["episodes"] for p in policies if (p, "all", "all") in summary
    }
    md.append(
        f"Maps {', '.join(maps)}; episodes per policy: "
        + ", ".join(f"{p} {n}" for p, n in n_ep.items())
        + ".\n"
    )
    md.append(DEFINITIONS)
    for fig, head in (
        ("success", "Success rate"),
        ("npl", "NPL, all episodes (a failure counts its actions; lower is better)"),
        ("npl_success", "NPL, successful episodes"),
        ("spl", "SPL (higher is better)"),
    ):
        md += [
            f"### {head}\n",
            "| policy | " + " | ".join(CATEGORY_ORDER) + " |",
            "|---|" + "---|" * len(CATEGORY_ORDER),
        ]
        for p in policies:
            md.append(
                f"| {p} | "
                + " | ".join(_cell(summary.get((p, "all", c)), fig) for c in CATEGORY_ORDER)
                + " |"
            )
        md.append("")
    pe = [
        f"{p} {summary[(p, 'all', 'all')]['pose_error_m']:.2f}"
        for p in policies
        if (p, "all", "all") in summary and p != "oracle"
    ]
    md.append("Median end-of-episode pose error [m]: " + ", ".join(pe) + ".\n")
    md += [
        "### Per map: NPL (all episodes) / success\n",
        "| policy | " + " | ".join(maps) + " |",
        "|---|" + "---|" * len(maps),
    ]
    for p in policies:
        cells = []
        for m in maps:
            st = summary.get((p, m, "all"))
            cells.append("-" if st is None else f"{st['npl'][0]:.2f} / {st['success'][0]:.2f}")
        md.append(f"| {p} | " + " | ".join(cells) + " |")
    md.append("")
    if out_dir is not None and plot_name:
        try:
            plain = {k: v for k, v in summary.items() if " seeds)" not in k[0]}
            png = plot_bars(plain, out_dir / plot_name, title=f"{title}: {', '.join(maps)}")
            md.append(f"![success, NPL and SPL per category]({png.name})\n")
        except ImportError:  # matplotlib is optional
            pass
    return md, summary


def goal_check(summary: dict) -> list[str]:
    """The figures the issues ask for, met or not, and the study's reported figures."""
    if not summary:
        return []
    md = [
        "### The numbers the product must reach (NPL over all episodes)\n",
        "| policy | NPL LOS | NPL NLOS1 | NPL NLOS2 | success | met |",
        "|---|---|---|---|---|---|",
    ]
    for name, want in TARGETS.items():
        cands = [p for p in {k[0] for k in summary} if p == name or p.startswith(f"{name} (")]
        if name == "pirl":
            cands = sorted(
                p for p in {k[0] for k in summary} if p.startswith("pirl (") or p == "pirl"
            ) or sorted(
                p for p in {k[0] for k in summary} if SEED_RUN.match(p) and p.startswith("pirl")
            )
        for p in cands[:1]:
            cells, ok = [], True
            for c in ("LOS", "NLOS1", "NLOS2"):
                st = summary.get((p, "all", c))
                v = st["npl"][0] if st else float("nan")
                if c in want:
                    ok &= bool(np.isfinite(v) and v <= want[c] + 1e-9)
                    cells.append(f"{v:.2f} (<= {want[c]:.2f})")
                else:
                    cells.append(f"{v:.2f}")
            st = summary.get((p, "all", "all"))
            sv = st["success"][0] if st else float("nan")
            ok &= bool(np.isfinite(sv) and sv >= want["success"] - 1e-9)
            cells.append(f"{sv:.2f} (>= {want['success']:.2f})")
            md.append(f"| {p} | " + " | ".join(cells) + f" | {'yes' if ok else '**no**'} |")
    md.append("")
    md += [
        "The study's reported zero-shot figures on its Gibson test maps: "
        + "; ".join(
            f"{p} NPL {v['LOS']:.2f} / {v['NLOS1']:.2f} / {v['NLOS2']:.2f}, success "
            f"{v['success']:.2f}"
            for p, v in STUDY_REPORTED.items()
        )
        + ".\n"
    ]
    pirl = next((p for p in (k[0] for k in summary) if p.startswith("pirl (")), None)
    pirl = pirl or ("pirl-s0" if ("pirl-s0", "all", "NLOS2") in summary else None)
    if pirl and (pirl, "all", "NLOS2") in summary:
        mine, spread = summary[(pirl, "all", "NLOS2")]["npl"][:2]
        for other in ("wan", "vslam", "nprl", "no-snr", "no-ls"):
            st = summary.get((other, "all", "NLOS2"))
            if st is None:
                continue
            v = st["npl"][0]
            if other in ("no-snr", "no-ls"):
                word = (
                    "worse than"
                    if v > mine + spread
                    else "not worse (by more than the training-seed spread) than"
                )
                md.append(
                    f"- higher-order NLOS: ablation {other} NPL {v:.2f} is {word} {pirl} "
                    f"{mine:.2f} ± {spread:.2f}"
                )
            else:
                word = "better than" if mine < v else "not better than"
                md.append(f"- higher-order NLOS: {pirl} NPL {mine:.2f} is {word} {other} {v:.2f}")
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
    from ..pirl.train import load_scene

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


def ablations(summary: dict) -> list[str]:
    """NPL (all episodes) and success of PIRL, NPRL and the ablations per category."""
    from .metrics import CATEGORY_ORDER

    names = [
        p
        for p in _order(k[0] for k in summary)
        if p.startswith(("pirl", "nprl", "no-snr", "no-ls"))
    ]
    if not any(p.startswith(("no-snr", "no-ls")) for p in names):
        return ["### Ablations\n", "(no `no-snr` / `no-ls` evaluation given)\n"]
    md = [
        "### Ablations: NPL (all episodes) per category\n",
        "| reward | " + " | ".join(CATEGORY_ORDER) + " | success |",
        "|---|" + "---|" * (len(CATEGORY_ORDER) + 1),
    ]
    for p in names:
        cells = [_cell(summary.get((p, "all", c)), "npl") for c in CATEGORY_ORDER]
        md.append(
            f"| {p} | "
            + " | ".join(cells)
            + f" | {_cell(summary.get((p, 'all', 'all')), 'success')} |"
        )
    return md + [""]
