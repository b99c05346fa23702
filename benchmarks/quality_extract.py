"""Extraction quality against the ray-traced truth: CP and SVD side by side, per link state.

    python benchmarks/quality_extract.py [--maps synth-A synth-B ...] [--rx-spacing 0.3]
        [--tx-per-map 2] [--maps-dir ../shared/data/gibson-topdown] [--synthetic N]
        [--single-path N] [--markdown]

Per map (procedural catalogue by default; any ``wdtgen.floorplan.load_floorplan`` name works,
e.g. the shared Gibson maps when present): build the scene, an RX lattice, ``--tx-per-map`` TX
points drawn (seeded) from the lattice at 1.5 m, trace with the default TraceConfig, synthesise
with the default ChannelConfig, estimate with CP and SVD. ``--synthetic N`` skips the tracer and
uses N random indoor-like links (wdtgen.testing.random_indoor_paths) instead.

Truth per link: the strongest true path = the path with the largest true beamformed SNR
(wdtgen.channel.path_snr_db, the quantity the estimators report). Metrics per link state:
AoA / AoD error of the strongest *estimated* path against the strongest true path (median, 90th
percentile, over links where a path was detected), detection rate, the fraction of true paths
within 10 dB of the strongest that are recovered, the share of wrong components, the SNR error
of the strongest path (median, 90th percentile of |error|), and for outage links the fraction
that (wrongly) report a path. Matching is one to one: valid estimates, strongest first, each
take the nearest still unmatched true path within 5 deg AoA and 10 deg AoD. A true path is
recovered when an estimate took it; a valid estimate that took none is a wrong component, so a
duplicate (a second estimate of an already matched path) counts as an error in both columns.

``--single-path N``: N synthetic links with one path each, beamformed SNR spread over 0..60 dB;
per SNR bin the share of links reporting exactly one valid component and its AoA error.

``--noise N``: N pure-noise links (one planted path at -60 dBm TX power, beamformed SNR about
-23 dB, flagged as not in outage): the share of links reporting a valid component (CP with and
without the matched-filter detection, SVD) and the distribution of the detection statistic
(the largest matched-filter cell / N, wdtgen.extract.detect) it is thresholded on.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from wdtgen.antenna import load_device
from wdtgen.channel import ChannelConfig, link_seeds, path_snr_db, synthesize
from wdtgen.extract import ExtractConfig, estimate
from wdtgen.testing import random_indoor_paths
from wdtgen.trace.paths import LINK_STATE_NAMES, OUTAGE, Paths

RECOVER_AOA_DEG, RECOVER_AOD_DEG, WITHIN_DB = 5.0, 10.0, 10.0


def ang_err(a, b):
    return np.abs(np.mod(np.asarray(a, np.float64) - b + 180.0, 360.0) - 180.0)


def traced_links(maps, rx_spacing, tx_per_map, seed=0, maps_dir=None):
    """Yield (label, Paths) per (map, tx) from the ray tracer."""
    from wdtgen.floorplan import RxGridConfig, load_floorplan, rx_grid
    from wdtgen.scene import build_scene
    from wdtgen.trace import TraceConfig, Tracer

    for name in maps:
        fp = load_floorplan(name, maps_dir)
        scene = build_scene(fp)
        rx = rx_grid(fp, RxGridConfig(spacing_m=rx_spacing))
        tracer = Tracer(scene, TraceConfig())
        rng = np.random.default_rng([seed, len(name)])
        for t, i in enumerate(rng.choice(len(rx), size=min(tx_per_map, len(rx)), replace=False)):
            tx = rx.positions[i]
            keep = np.linalg.norm(rx.positions - tx, axis=1) > 0.5
            yield f"{name}/tx{t}", tracer.trace(tx, rx.positions[keep])


def match_one_to_one(paths: Paths, est) -> tuple[np.ndarray, np.ndarray]:
    """True paths taken (L, K) bool and valid estimates that took none (L, E) bool: estimates in
    their (SNR) order each take the nearest unmatched true path within the recovery tolerance."""
    da = ang_err(est.aoa_az_deg[:, None, :], paths.aoa_az_deg[:, :, None])  # (L, K, E)
    dd = ang_err(est.aod_az_deg[:, None, :], paths.aod_az_deg[:, :, None])
    close = (da <= RECOVER_AOA_DEG) & (dd <= RECOVER_AOD_DEG) & paths.valid[:, :, None]
    dist = np.where(close, da / RECOVER_AOA_DEG + dd / RECOVER_AOD_DEG, np.inf)
    taken = np.zeros(paths.valid.shape, dtype=bool)
    wrong = np.zeros(est.valid.shape, dtype=bool)
    rows = np.arange(paths.n_links)
    for e in range(est.valid.shape[1]):
        d = np.where(taken, np.inf, dist[:, :, e])
        k = np.argmin(d, axis=1)
        ok = est.valid[:, e] & np.isfinite(d[rows, k])
        taken[rows[ok], k[ok]] = True
        wrong[:, e] = est.valid[:, e] & ~ok
    return taken, wrong


def link_metrics(paths: Paths, est, snr_true: np.ndarray) -> dict[str, np.ndarray]:
    """Per-link metrics (L,) of one estimate set against the truth."""
    best = np.argmax(snr_true, axis=1)
    rows = np.arange(paths.n_links)
    strongest_snr = snr_true[rows, best]
    detected = est.valid[:, 0]
    e_aoa = np.where(detected, ang_err(est.aoa_az_deg[:, 0], paths.aoa_az_deg[rows, best]), np.nan)
    e_aod = np.where(detected, ang_err(est.aod_az_deg[:, 0], paths.aod_az_deg[rows, best]), np.nan)
    e_snr = np.where(detected, est.snr_db[:, 0] - strongest_snr, np.nan)
    # recovery of the true paths within 10 dB of the strongest (one-to-one matching)
    near = paths.valid & (snr_true >= strongest_snr[:, None] - WITHIN_DB)
    hit, wrong = match_one_to_one(paths, est)
    return {
        "state": paths.link_state,
        "snr_true": strongest_snr,
        "detected": detected,
        "any_valid": est.valid.any(axis=1),
        "e_aoa": e_aoa,
        "e_aod": e_aod,
        "e_snr": e_snr,
        "n_near": near.sum(axis=1),
        "n_hit": (near & hit).sum(axis=1),
        "n_valid": est.valid.sum(axis=1),
        "n_wrong": wrong.sum(axis=1),
    }


def concat(parts: list[dict]) -> dict:
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}


def table(metrics: dict[str, dict], markdown: bool) -> str:
    groups = [(n, None) for n in LINK_STATE_NAMES[:3]] + [("LOS, SNR >= 10 dB", 10.0)]
    head = (
        "state",
        "method",
        "links",
        "detected",
        "AoA med",
        "AoA p90",
        "AoD med",
        "AoD p90",
        "recovered",
        "wrong",
        "SNR err med",
        "abs SNR err p90",
    )
    lines = []
    if markdown:
        lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    else:
        lines.append("  ".join(f"{h:>13}" for h in head))
    for gname, min_snr in groups:
        for method, m in metrics.items():
            state = LINK_STATE_NAMES.index(gname) if min_snr is None else 0
            sel = m["state"] == state
            if min_snr is not None:
                sel &= m["snr_true"] >= min_snr
            n = int(sel.sum())
            if n == 0:
                continue
            d = sel & m["detected"]
            e_aoa, e_aod, e_snr = m["e_aoa"][d], m["e_aod"][d], m["e_snr"][d]

            def q(a, p):
                return f"{np.percentile(a, p):.2f}" if a.size else "nan"

            rec = m["n_hit"][sel].sum() / max(m["n_near"][sel].sum(), 1)
            wrong = m["n_wrong"][sel].sum() / max(m["n_valid"][sel].sum(), 1)
            row = (
                gname,
                method,
                f"{n}",
                f"{d.sum() / n:.3f}",
                q(e_aoa, 50),
                q(e_aoa, 90),
                q(e_aod, 50),
                q(e_aod, 90),
                f"{rec:.3f}",
                f"{wrong:.3f}",
                f"{np.median(e_snr):+.2f}" if e_snr.size else "nan",
                q(np.abs(e_snr), 90),
            )
            lines.append(
                "| " + " | ".join(row) + " |" if markdown else "  ".join(f"{c:>13}" for c in row)
            )
    for method, m in metrics.items():
        out = m["state"] == OUTAGE
        if out.any():
            lines.append(
                f"{'outage':>13}  {method:>13}  {int(out.sum()):>13} links, "
                f"{m['any_valid'][out].mean():.3f} report a path"
            )
    return "\n".join(lines)


def single_path_table(n_links: int, markdown: bool) -> str:
    """``--single-path``: share of links with exactly one valid component per SNR bin."""
    from wdtgen.testing.paths import planted_paths

    rx, tx = load_device("rx-3x-ula-1x8"), load_device("tx-3x-upa-2x4")
    rng = np.random.default_rng(7)
    paths = planted_paths(n_links, rng, n_paths=1)
    # Spread the SNR: the TX power per link (planted paths are at 5 m, ~60 dB at 23 dBm).
    powers = rng.uniform(-37.0, 23.0, n_links)
    snr, n_valid, e_aoa = [], [], []
    for p in np.unique(np.round(powers)):
        sel = np.flatnonzero(np.round(powers) == p)
        cfg = ChannelConfig(tx_power_dbm=float(p))
        sub = paths_from_rows(paths, sel)
        meas = synthesize(sub, rx, tx, cfg, link_seeds(0, "single", int(p), sel))
        est = estimate(meas, rx, tx, ExtractConfig())
        snr.append(path_snr_db(sub, cfg, rx, tx)[:, 0])
        n_valid.append(est.valid.sum(axis=1))
        e_aoa.append(
            np.where(est.valid[:, 0], ang_err(est.aoa_az_deg[:, 0], sub.aoa_az_deg[:, 0]), np.nan)
        )
    snr, n_valid, e_aoa = (np.concatenate(x) for x in (snr, n_valid, e_aoa))
    lines = []
    head = ("SNR bin [dB]", "links", "exactly one", "none", "two or more", "AoA med", "AoA p90")
    lines += (
        ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        if markdown
        else ["  ".join(f"{h:>13}" for h in head)]
    )
    for lo, hi in ((0, 10), (10, 15), (15, 20), (20, 30), (30, 45), (45, 70), (10, 70), (20, 70)):
        sel = (snr >= lo) & (snr < hi)
        if not sel.any():
            continue
        e = e_aoa[sel & (n_valid >= 1)]
        row = (
            f"{lo}-{hi}",
            f"{sel.sum()}",
            f"{(n_valid[sel] == 1).mean():.3f}",
            f"{(n_valid[sel] == 0).mean():.3f}",
            f"{(n_valid[sel] > 1).mean():.3f}",
            f"{np.nanmedian(e):.2f}" if e.size else "nan",
            f"{np.nanpercentile(e, 90):.2f}" if e.size else "nan",
        )
        lines.append(
            "| " + " | ".join(row) + " |" if markdown else "  ".join(f"{c:>13}" for c in row)
        )
    return "\n".join(lines)


def noise_table(n_links: int, markdown: bool) -> str:
    """``--noise``: false valid components on pure-noise links, and the detection statistic."""
    from wdtgen.extract.detect import detect, detect_tables
    from wdtgen.testing.paths import planted_paths

    rx, tx = load_device("rx-3x-ula-1x8"), load_device("tx-3x-upa-2x4")
    paths = planted_paths(n_links, np.random.default_rng(8), n_paths=1)
    cfg = ChannelConfig(tx_power_dbm=-60.0)
    meas = synthesize(paths, rx, tx, cfg, link_seeds(0, "noise", 0, np.arange(n_links)))
    snr = path_snr_db(paths, cfg, rx, tx)[:, 0]
    lines = [
        f"{n_links} links, true beamformed SNR {np.median(snr):.1f} dB (median), "
        f"max {snr.max():.1f} dB"
    ]
    stat = 10 * np.log10(detect(meas.tensor, detect_tables(rx, tx, 5), meas.noise_power_w)[0])
    lines.append(
        "detection statistic max_cell T / N [dB]: "
        + ", ".join(f"p{p} {np.percentile(stat, p):.2f}" for p in (50, 90, 99, 99.9))
        + f", max {stat.max():.2f}; default threshold {ExtractConfig().detect_db} dB"
    )
    head = ("estimator", "links with a valid component", "valid components")
    lines += (
        ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        if markdown
        else ["  ".join(f"{h:>28}" for h in head)]
    )
    for name, ecfg in (
        ("cp (default)", ExtractConfig()),
        ("cp, no detection", ExtractConfig(detect_db=None)),
        ("svd", ExtractConfig(method="svd")),
    ):
        v = estimate(meas, rx, tx, ecfg).valid
        row = (name, f"{v.any(axis=1).mean():.4f} ({v.any(axis=1).sum()})", f"{v.sum()}")
        lines.append(
            "| " + " | ".join(row) + " |" if markdown else "  ".join(f"{c:>28}" for c in row)
        )
    return "\n".join(lines)


def paths_from_rows(paths: Paths, rows: np.ndarray) -> Paths:
    import dataclasses

    return dataclasses.replace(
        paths,
        **{
            f.name: getattr(paths, f.name)[rows]
            for f in dataclasses.fields(paths)
            if f.name != "tx_position"
        },
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--maps", nargs="+", default=["synth-A", "synth-B", "synth-C", "synth-D"])
    ap.add_argument("--rx-spacing", type=float, default=0.3)
    ap.add_argument("--tx-per-map", type=int, default=2)
    ap.add_argument("--maps-dir", default=None, help="folder of Gibson maps (or $WDTGEN_MAPS_DIR)")
    ap.add_argument("--synthetic", type=int, default=0, help="N synthetic links, no tracer")
    ap.add_argument("--single-path", type=int, default=0, help="N single-path links by SNR bin")
    ap.add_argument("--noise", type=int, default=0, help="N pure-noise links: false components")
    ap.add_argument("--markdown", action="store_true")
    a = ap.parse_args()
    if a.noise:
        print(noise_table(a.noise, a.markdown))
        return
    if a.single_path:
        print(single_path_table(a.single_path, a.markdown))
        return
    rx, tx = load_device("rx-3x-ula-1x8"), load_device("tx-3x-upa-2x4")
    ccfg = ChannelConfig()
    methods = {"cp": ExtractConfig(), "svd": ExtractConfig(method="svd")}
    if a.synthetic:
        sources = [("synthetic", random_indoor_paths(a.synthetic, np.random.default_rng(0)))]
    else:
        sources = traced_links(a.maps, a.rx_spacing, a.tx_per_map, maps_dir=a.maps_dir)
    parts: dict[str, list] = {k: [] for k in methods}
    t0, n_links = time.perf_counter(), 0
    for ti, (label, paths) in enumerate(sources):
        seeds = link_seeds(0, label, ti, np.arange(paths.n_links))
        meas = synthesize(paths, rx, tx, ccfg, seeds)
        snr_true = path_snr_db(paths, ccfg, rx, tx)
        for k, cfg in methods.items():
            parts[k].append(link_metrics(paths, estimate(meas, rx, tx, cfg), snr_true))
        n_links += paths.n_links
        print(
            f"{label}: {paths.n_links} links, states {np.bincount(paths.link_state, minlength=4)}"
        )
    print(f"{n_links} links in {time.perf_counter() - t0:.1f} s\n")
    print(table({k: concat(v) for k, v in parts.items()}, a.markdown))


if __name__ == "__main__":
    main()
