"""The PIRL report's zero-shot sections: NPL / SPL / success per category and per map from
``wdtgen evaluate``'s ``summary.csv`` (mean +- std over training seeds), the issues' targets met
or not (goal check), the ablations against ``pirl``.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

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
    "wan-aoa": {"LOS": 1.05, "NLOS1": 1.45, "NLOS2": 3.0, "success": 0.98},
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
        for base in ("wan", "wan-aoa", "vslam", "nprl", "no-snr", "no-ls"):
            # a policy trained with several seeds is compared by its mean over them
            other = next((k[0] for k in summary if k[0].startswith(f"{base} (")), base)
            st = summary.get((other, "all", "NLOS2"))
            if st is None:
                continue
            v = st["npl"][0]
            if base in ("no-snr", "no-ls"):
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
