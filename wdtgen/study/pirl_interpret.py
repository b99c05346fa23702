"""The PIRL report's interpretability section: sampled directions at a LOS, a first-order and a
higher-order NLOS position against the AoA / best-SNR direction, per-feature input gradients, and
the alignment table of every run's policy.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from ..constants import CATEGORY_NAMES
from ..pirl.features import N_PATHS, PATH_FEATURES, encode_wireless, strongest_aoa_deg
from ..pirl.policy import load_network
from ..pirl.rewards import best_snr_direction

FEATURE_NAMES = ("SNR", "sin AoA", "cos AoA", "sin AoD", "cos AoD", "valid")


def probe_positions(scene, seed: int = 0) -> list[tuple[str, int, np.ndarray]]:
    """[(category, target, xy)] one RX point per link state LOS / NLOS1 / NLOS2 (with a detected
    path), for the target whose field has the most of these states; nearest to the start."""
    best_t = max(range(scene.n_tx), key=lambda t: len(set(scene.link_state[t].tolist()) - {3}))
    out = []
    start = scene.start_pose[:2]
    for s, name in CATEGORY_NAMES.items():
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
    for s, name in CATEGORY_NAMES.items():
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
