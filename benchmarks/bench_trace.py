"""Benchmark of the ray tracer on Bowlus: one TX to the whole 15 cm receiver grid.

    python benchmarks/bench_trace.py [--repeat 3] [--tx 0] [--quick]

Prints wall and CPU time, links/s, paths/s, Embree rays and the per-stage CPU split of
``Tracer.stats`` for the issue-14 targets: default settings (3 reflections, one diffraction
anywhere in the chain) <= 5 s, order 4 <= 15 s, ``max_diffractions=2`` <= 30 s, the raster
wall preset <= 3x the default; then time vs reflection order and receiver count, and the peak
RSS (< 2 GB). Best of ``--repeat`` runs, each with a fresh Tracer (edge discovery included);
the load average is printed with every figure (the machine is shared). ``--quick`` runs the
targets only.
"""

from __future__ import annotations

import argparse
import os
import resource
import sys
import time
from pathlib import Path

import numpy as np

from wdtgen.floorplan import WallConfig, read_topdown, rx_grid
from wdtgen.floorplan.walls import WALL_PRESETS
from wdtgen.scene.build import SceneConfig, build_scene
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
        if best is None or cpu < best["cpu_s"]:
            best = {"time_s": dt, "cpu_s": cpu, "paths": int(p.valid.sum()), **tr.stats}
            best["states"] = np.bincount(p.link_state, minlength=4).tolist()
            best["load"] = os.getloadavg()[0]
    best["links"] = len(rx)
    return best


def _line(label: str, r: dict) -> str:
    t, c = r["time_s"], r["cpu_s"]
    stages = ", ".join(
        f"{k[4:]} {v:.2f}" for k, v in r.items() if k.startswith("cpu_") and not k == "cpu_s"
    )
    return (
        f"{label:<36} wall {t:6.2f} s  cpu {c:6.2f} s  {r['links'] / c:7.0f} links/s  "
        f"{r['paths'] / c:8.0f} paths/s  {r['embree_rays'] / 1e6:5.2f} M Embree rays  "
        f"load {r['load']:.1f}  ({r['paths']} paths, states LOS/NLOS1/NLOS2/out {r['states']}; "
        f"cpu by stage: {stages})"
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--tx", type=int, default=0, help="row of Bowlus_tx_pos.csv")
    ap.add_argument("--quick", action="store_true", help="the targets only")
    args = ap.parse_args()
    data = _data_dir()
    path = data / "gibson-topdown" / "Bowlus.glb_topdownmap.out"
    if not path.exists():
        print(f"Bowlus map not found at {path} (set WDTGEN_MAPS_DIR)", file=sys.stderr)
        return 2
    fp = read_topdown(path)
    scene = build_scene(fp)
    raster = build_scene(fp, SceneConfig(walls=WallConfig(**WALL_PRESETS["raster"].to_dict())))
    rx = rx_grid(fp).positions
    tx = np.loadtxt(data / "Bowlus_tx_pos.csv", delimiter=",", skiprows=1)[args.tx, 1:]
    print(
        f"Bowlus: {scene.n_walls} walls ({raster.n_walls} raster), {len(rx)} receivers, "
        f"TX {tx.tolist()}"
    )
    # Warm-up (numba compilation cache, page cache).
    Tracer(scene, TraceConfig(max_diffractions=2)).trace(tx, rx[:50])

    print("\n== targets (CPU time, best of --repeat) ==")
    base = None
    for label, sc, cfg, target in (
        ("default (order 3, D anywhere)", scene, TraceConfig(), 5.0),
        ("order 4", scene, TraceConfig(max_reflections=4), 15.0),
        ("max_diffractions=2", scene, TraceConfig(max_diffractions=2), 30.0),
        ("raster walls, default", raster, TraceConfig(), None),
    ):
        r = _run(sc, tx, rx, cfg, args.repeat)
        if base is None:
            base = r["cpu_s"]
        if target is None:
            target = 3.0 * base
            label += f" (x{r['cpu_s'] / base:.2f} of the default)"
        ok = "OK" if r["cpu_s"] <= target else "MISSED"
        print(_line(label, r), f"target {target:.1f} s: {ok}", flush=True)
    if args.quick:
        print(f"\npeak RSS {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB")
        return 0

    print("\n== time vs reflection order ==")
    for order in range(6):
        r = _run(scene, tx, rx, TraceConfig(max_reflections=order), args.repeat)
        print(_line(f"max_reflections={order}", r), flush=True)
    r = _run(scene, tx, rx, TraceConfig(diffraction=False), args.repeat)
    print(_line("order 3, no diffraction", r))
    r = _run(scene, tx, rx, TraceConfig(max_paths=25), args.repeat)
    print(_line("order 3, max_paths=25 (the stored paths)", r))

    print("\n== time vs receiver count (default) ==")
    for n in (len(rx) // 16, len(rx) // 4, len(rx)):
        r = _run(scene, tx, rx[:: max(1, len(rx) // n)], TraceConfig(), args.repeat)
        print(_line(f"{r['links']} receivers", r))
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"\npeak RSS {peak_mb:.0f} MB")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
