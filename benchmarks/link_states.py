"""Link-state and outage shares of the study maps for several tracer configurations.

    python benchmarks/link_states.py --maps-dir ../shared/data/gibson-topdown \
        --out results.jsonl [--configs default dd stud1 stud2 raster] [--maps Bowlus,Adrian]
        [--rx-stride 2]
    python benchmarks/link_states.py --report results.jsonl [--before STORES_DIR] [--after DIR]

Per map: the auto targets of the default build configuration (10 TXs chosen from the start:
3 LOS, 3 first-order NLOS, 4 higher-order NLOS; any fallback note is recorded), then for each
configuration the link state of every (target, RX lattice point) link, traced with
``max_paths=1`` (link states depend only on the strongest path and the existence of a LOS
path, which pruning never removes, so this equals a full trace). Configurations:

  default  TraceConfig() on the default scene (opaque 10 cm layered-drywall walls)
  dd       max_diffractions=2 (double diffraction)
  stud1    stud-partition walls (2 x 12.5 mm plasterboard, 75 mm air), transmission, 1 wall
  stud2    the same with up to 2 walls crossed per path
  raster   the pixel-exact wall outline (``--walls raster``), otherwise default

``--rx-stride s`` traces every s-th RX lattice point only (the shares of a 30 cm lattice at s = 2;
the targets are chosen on the full lattice either way). One JSON line per (map, configuration)
is appended to ``--out`` (resumable: pairs already there are skipped). ``--report`` prints the
markdown tables of docs/physics.md; ``--before`` adds the
link states stored in an existing set of stores (``link_state_counts`` of their attributes).
``--stores DIR`` takes each map's targets from its finished default build ``DIR/<map>.zarr``
(its TX positions, categories and fallback notes: the same targets, without choosing them
again), and ``--report ... --after DIR`` reads the ``default`` column from those stores (every
RX of the full lattice, full traces, as built) instead of tracing it.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np

STUDY_MAPS = (
    "Bowlus Arkansaw Adrian Anaheim Andover Annawan Azusa Ballou Capistrano Delton Bolton Goffs "
    "Hainesburg Kerrtown Micanopy Woonsocket Dryville Dunmor Hambleton Colebrook Hometown"
).split()
CONFIGS = ("default", "dd", "stud1", "stud2", "raster")
STATES = ("LOS", "first-order NLOS", "higher-order NLOS", "outage")


def configurations(name: str):
    """(SceneConfig, TraceConfig) of a configuration name."""
    from wdtgen.floorplan import WallConfig
    from wdtgen.floorplan.walls import WALL_PRESETS
    from wdtgen.scene import SceneConfig
    from wdtgen.trace import TraceConfig

    scene = SceneConfig()
    trace = TraceConfig(max_paths=1)
    if name == "dd":
        trace = dataclasses.replace(trace, max_diffractions=2)
    elif name in ("stud1", "stud2"):
        scene = SceneConfig(wall_material="stud-partition")
        trace = dataclasses.replace(
            trace, transmission=True, max_transmissions=1 if name == "stud1" else 2
        )
    elif name == "raster":
        scene = SceneConfig(walls=WallConfig(**WALL_PRESETS["raster"].to_dict()))
    elif name != "default":
        raise SystemExit(f"unknown configuration {name!r}; expected one of {CONFIGS}")
    return scene, trace


def stored_targets(path: Path):
    """(positions (n, 3) [m], categories (n,), notes) of a finished store's targets."""
    import zarr

    group = zarr.open_group(str(path), mode="r")
    report = group.attrs["targets"]
    return np.asarray(group["tx_position"][:]), np.asarray(report["category"]), report["notes"]


def stored_rows(stores: str | None) -> dict:
    """{map: {counts, targets, target_notes}} of the study maps' stores in ``stores``."""
    out = {}
    for m in STUDY_MAPS if stores else ():
        p = Path(stores) / f"{m}.zarr" / "zarr.json"
        if p.exists():
            a = json.loads(p.read_text())["attributes"]
            t = a.get("targets", {})
            out[m] = {"counts": a["link_state_counts"]}
            if "category" in t:
                out[m] |= {"targets": t["category"], "target_notes": t.get("notes", [])}
    return out


def run_map(
    name: str,
    maps_dir: str,
    configs: list[str],
    done: set,
    out: Path,
    stride: int = 1,
    stores: str | None = None,
) -> None:
    from wdtgen.floorplan import free_region, load_floorplan, rx_grid
    from wdtgen.pipeline.config import BuildConfig
    from wdtgen.pipeline.targets import auto_targets
    from wdtgen.scene import scene_from_region
    from wdtgen.trace import Tracer

    fp = load_floorplan(name, maps_dir)
    build = BuildConfig()
    region = free_region(fp, build.scene.walls)
    scene = scene_from_region(region, build.scene, name=fp.name)
    rx = rx_grid(fp, build.rx, region=region)
    t0 = time.perf_counter()
    if stores:
        positions, category, notes = stored_targets(Path(stores) / f"{name}.zarr")
    else:
        targets = auto_targets(fp, scene, rx, build.targets, build.trace)
        positions, category, notes = targets.positions, targets.category, targets.report["notes"]
    t_targets = time.perf_counter() - t0
    for cname in configs:
        if (name, cname) in done:
            continue
        scene_cfg, trace_cfg = configurations(cname)
        if scene_cfg != build.scene:
            region_c = free_region(fp, scene_cfg.walls)
            scene_c = scene_from_region(region_c, scene_cfg, name=fp.name)
        else:
            scene_c = scene
        tracer = Tracer(scene_c, trace_cfg)
        counts = np.zeros(4, dtype=np.int64)
        t0, c0 = time.perf_counter(), time.process_time()
        for tx in positions:
            p = tracer.trace(tx, rx.positions[::stride])
            counts += np.bincount(p.link_state, minlength=4)
        rec = {
            "map": name,
            "config": cname,
            "links": int(counts.sum()),
            "counts": dict(zip(STATES, counts.tolist(), strict=True)),
            "targets": [int(c) for c in category],
            "target_notes": list(notes),
            "n_walls": int(scene_c.n_walls),
            "rx_stride": stride,
            "seconds": time.perf_counter() - t0,
            "cpu_seconds": time.process_time() - c0,
            "targets_seconds": t_targets,
        }
        with out.open("a") as f:
            f.write(json.dumps(rec) + "\n")
        print(
            f"{name:12s} {cname:8s} "
            + " ".join(f"{v:6d}" for v in counts)
            + f"  {rec['seconds']:.1f} s",
            flush=True,
        )


def report(path: Path, before: str | None, after: str | None = None) -> str:
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    by = {(r["map"], r["config"]): r for r in rows}
    for m, row in stored_rows(after).items():  # the default column as built
        by[(m, "default")] = {**by.get((m, "default"), {}), **row}
    configs = [c for c in CONFIGS if any(k[1] == c for k in by)]
    old = {m: row["counts"] for m, row in stored_rows(before).items()}
    cols = (["before"] if old else []) + configs
    out = []
    for label, idx in (("outage", 3), ("higher-order NLOS", 2)):
        out += [f"\n{label} share [%] per map and configuration:\n"]
        out += ["| map | " + " | ".join(cols) + " |", "|---|" + "---|" * len(cols)]
        shares = {c: [] for c in cols}
        for m in STUDY_MAPS:
            cells = []
            for c in cols:
                counts = old.get(m) if c == "before" else by.get((m, c), {}).get("counts")
                if not counts:
                    cells.append("")
                    continue
                v = [counts[s] for s in STATES]
                share = 100.0 * v[idx] / max(sum(v), 1)
                shares[c].append(share)
                cells.append(f"{share:.1f}")
            out.append(f"| {m} | " + " | ".join(cells) + " |")
        out.append(
            "| **median** | "
            + " | ".join(f"**{np.median(shares[c]):.1f}**" if shares[c] else "" for c in cols)
            + " |"
        )
    out += ["\nFull link-state shares [%] (LOS / first-order NLOS / higher-order NLOS / outage):\n"]
    out += ["| map | " + " | ".join(cols) + " |", "|---|" + "---|" * len(cols)]
    for m in STUDY_MAPS:
        cells = []
        for c in cols:
            counts = old.get(m) if c == "before" else by.get((m, c), {}).get("counts")
            if not counts:
                cells.append("")
                continue
            v = np.array([counts[s] for s in STATES], dtype=float)
            cells.append(" / ".join(f"{x:.0f}" for x in 100 * v / max(v.sum(), 1)))
        out.append(f"| {m} | " + " | ".join(cells) + " |")
    d = [by[(m, "default")] for m in STUDY_MAPS if "targets" in by.get((m, "default"), {})]
    if d:
        ok = sum(r["targets"] == [0, 0, 0, 1, 1, 1, 2, 2, 2, 2] for r in d)
        notes = sum(bool(r["target_notes"]) for r in d)
        out.append(
            f"\nAuto targets 3 LOS / 3 first-order / 4 higher-order NLOS: {ok} of {len(d)} "
            f"maps; maps with a fallback note: {notes}."
        )
        sec = {
            c: [
                by[(m, c)]["cpu_seconds"] / 10
                for m in STUDY_MAPS
                if "cpu_seconds" in by.get((m, c), {})
            ]
            for c in configs
        }
        out.append(
            "CPU seconds per TX (median over maps, max_paths=1): "
            + ", ".join(f"{c} {np.median(v):.1f}" for c, v in sec.items() if v)
        )
    return "\n".join(out)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--maps-dir", default=None)
    ap.add_argument("--maps", default=",".join(STUDY_MAPS))
    ap.add_argument("--configs", nargs="+", default=list(CONFIGS))
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--report", type=Path, default=None)
    ap.add_argument("--before", default=None, help="stores built before (link_state_counts)")
    ap.add_argument("--rx-stride", type=int, default=1, help="every s-th RX lattice point")
    ap.add_argument("--stores", default=None, help="take the targets from DIR/<map>.zarr")
    ap.add_argument("--after", default=None, help="default column from these stores (report)")
    a = ap.parse_args()
    if a.report:
        print(report(a.report, a.before, a.after))
        return 0
    if a.out is None:
        print("--out FILE is needed (JSON lines, appended)", file=sys.stderr)
        return 2
    done = set()
    if a.out.exists():
        for line in a.out.read_text().splitlines():
            if line.strip():
                r = json.loads(line)
                done.add((r["map"], r["config"]))
    for name in a.maps.split(","):
        run_map(name, a.maps_dir, a.configs, done, a.out, a.rx_stride, a.stores)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
