"""Foundation throughput: read + walls + scene + RX grid for every shared Gibson map and the
procedural catalogue.

    python benchmarks/bench_floorplan.py [--maps-dir ../shared/data/gibson-topdown]
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

from wdtgen.floorplan import CATALOGUE, load_floorplan, read_topdown, rx_grid
from wdtgen.scene import build_scene


def time_one(fp) -> dict:
    t0 = time.perf_counter()
    scene = build_scene(fp)
    t1 = time.perf_counter()
    rx = rx_grid(fp)
    t2 = time.perf_counter()
    return {
        "scene_s": t1 - t0,
        "rx_s": t2 - t1,
        "walls": scene.n_walls,
        "rx": len(rx),
        "area": fp.free_area_m2,
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    default = os.environ.get(
        "WDTGEN_MAPS_DIR", str(Path(__file__).resolve().parents[2] / "shared/data/gibson-topdown")
    )
    ap.add_argument("--maps-dir", default=default)
    args = ap.parse_args()
    rows = []
    t0 = time.perf_counter()
    for name in CATALOGUE:
        rows.append(("procedural", name, time_one(load_floorplan(name))))
    t_proc = time.perf_counter() - t0
    files = (
        sorted(Path(args.maps_dir).glob("*.glb_topdownmap.out"))
        if Path(args.maps_dir).is_dir()
        else []
    )
    t0 = time.perf_counter()
    read_s = 0.0
    for p in files:
        tr = time.perf_counter()
        fp = read_topdown(p)
        read_s += time.perf_counter() - tr
        rows.append(("gibson", fp.name, time_one(fp)))
    t_gib = time.perf_counter() - t0
    for kind in ("procedural", "gibson"):
        sel = [r[2] for r in rows if r[0] == kind]
        if not sel:
            continue
        scene = np.array([r["scene_s"] for r in sel])
        print(
            f"{kind}: {len(sel)} maps, walls median {np.median([r['walls'] for r in sel]):.0f} "
            f"(max {max(r['walls'] for r in sel)}), "
            f"RX points median {np.median([r['rx'] for r in sel]):.0f}, "
            f"scene build median {1e3 * np.median(scene):.1f} ms (max {1e3 * scene.max():.1f} ms)"
        )
    print(
        f"procedural catalogue end to end: {t_proc:.2f} s; gibson maps end to end: {t_gib:.2f} s "
        f"(parsing {read_s:.2f} s)"
    )


if __name__ == "__main__":
    main()
