"""Benchmark of the ray tracer on Bowlus: one TX to the whole 15 cm receiver grid.

    python benchmarks/bench_trace.py [--repeat 2] [--tx 0]

Prints wall time, links/s, paths/s and Embree rays/s for max_reflections = 3 + diffraction
(target <= 10 s) and 4 + diffraction (target <= 30 s), how time grows with the reflection order
and the receiver count, and the peak RSS. Best of ``--repeat`` runs (the machine is shared).
"""

from __future__ import annotations

import argparse
import os
import resource
import sys
import time
from pathlib import Path

import numpy as np

from wdtgen.floorplan import read_topdown, rx_grid
from wdtgen.scene.build import build_scene
from wdtgen.trace import TraceConfig, Tracer


def _data_dir() -> Path:
    env = os.environ.get("WDTGEN_MAPS_DIR")
    if env:
        return Path(env).parent
    return Path(__file__).resolve().parents[1].parent / "shared" / "data"


def _run(scene, tx, rx, cfg: TraceConfig, repeat: int) -> dict:
    best = None
    for _ in range(repeat):
        tr = Tracer(scene, cfg)
        t0, c0 = time.perf_counter(), time.process_time()
        p = tr.trace(tx, rx)
        dt, cpu = time.perf_counter() - t0, time.process_time() - c0
        if best is None or dt < best["time_s"]:
            best = {"time_s": dt, "cpu_s": cpu, "paths": int(p.valid.sum()), **tr.stats}
            best["states"] = np.bincount(p.link_state, minlength=4).tolist()
    best["links"] = len(rx)
    return best


def _line(label: str, r: dict) -> str:
    t = r["time_s"]
    embree_rate = r["embree_rays"] / r["embree_seconds"] / 1e6
    return (
        f"{label:<34} {t:7.2f} s (cpu {r['cpu_s']:5.2f} s)  {r['links'] / t:8.0f} links/s  "
        f"{r['paths'] / t:9.0f} paths/s  "
        f"{r['embree_rays'] / 1e6:5.2f} M Embree rays at {embree_rate:5.1f} M/s "
        f"({100 * r['embree_seconds'] / t:3.0f}% of the time)  ({r['paths']} paths, "
        f"{int(r['n_sequences'])} wall sequences, states LOS/NLOS1/NLOS2/out {r['states']})"
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--tx", type=int, default=0, help="row of Bowlus_tx_pos.csv")
    args = ap.parse_args()
    data = _data_dir()
    path = data / "gibson-topdown" / "Bowlus.glb_topdownmap.out"
    if not path.exists():
        print(f"Bowlus map not found at {path} (set WDTGEN_MAPS_DIR)", file=sys.stderr)
        return 2
    fp = read_topdown(path)
    scene = build_scene(fp)
    rx = rx_grid(fp).positions
    tx = np.loadtxt(data / "Bowlus_tx_pos.csv", delimiter=",", skiprows=1)[args.tx, 1:]
    print(f"Bowlus: {scene.n_walls} walls, {len(rx)} receivers, TX {tx.tolist()}")
    # Warm-up (numba compilation cache, page cache).
    Tracer(scene, TraceConfig()).trace(tx, rx[:50])

    print("\n== targets ==")
    for order, target in ((3, 10.0), (4, 30.0)):
        r = _run(scene, tx, rx, TraceConfig(max_reflections=order), args.repeat)
        ok = "OK" if r["time_s"] <= target else "MISSED"
        print(_line(f"order {order} + diffraction", r), f"target {target:.0f} s: {ok}")

    print("\n== time vs reflection order (diffraction on) ==")
    for order in range(7):
        r = _run(scene, tx, rx, TraceConfig(max_reflections=order), args.repeat)
        print(_line(f"max_reflections={order}", r))
    r = _run(scene, tx, rx, TraceConfig(max_reflections=3, diffraction=False), args.repeat)
    print(_line("max_reflections=3, no diffraction", r))
    cfg = TraceConfig(max_reflections=3, transmission=True, max_transmissions=1)
    print(_line("max_reflections=3, 1 transmission", _run(scene, tx, rx, cfg, args.repeat)))

    print("\n== time vs receiver count (order 3 + diffraction) ==")
    for n in (len(rx) // 16, len(rx) // 4, len(rx)):
        r = _run(scene, tx, rx[:: max(1, len(rx) // n)], TraceConfig(), args.repeat)
        print(_line(f"{r['links']} receivers", r))
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"\npeak RSS {peak_mb:.0f} MB")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
