"""Navigation simulator throughput: local actions per second with mapping on.

    python benchmarks/bench_nav.py [--map synth-A] [--steps 400] [--repeat 3]

Prints (best of --repeat runs, CPU time of this process: per core, robust to other load):
* NavSim.step (motion + collision + odometry + scan matching + 37-ray range scan + 5 cm map
  update) for batches of 1..64 robots, in local actions/s;
* the Gymnasium environment (B = 1, observation dict built every step);
* full hierarchical episodes in the batched HierarchicalNav (frontier-exploring vslam policy +
  A* planner + local controller, 20 seeds batched), in local actions/s;
* the dense ray caster alone, in rays/s.
The scene is the geometric TEST field on a procedural floorplan (the wireless values do not affect
the cost).
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from wdtgen.nav import NavConfig, NavSim, run_policy_episodes  # noqa: E402
from wdtgen.nav.grid import DenseRayCaster  # noqa: E402
from wdtgen.nav.policies import VslamPolicy  # noqa: E402
from wdtgen.testing.navfield import geometric_scene  # noqa: E402


def best(fn, repeat):
    return max(fn() for _ in range(repeat))


def bench_sim(scene, batch, steps, repeat, mapping=True):
    sim = NavSim(scene, NavConfig(), batch=batch, mapping=mapping)
    rng = np.random.default_rng(0)
    acts = rng.choice(3, size=(steps, batch), p=[0.6, 0.2, 0.2])

    def run():
        sim.reset(np.zeros(batch, int), np.arange(batch))
        t = time.process_time()
        for a in acts:
            sim.step(a)
        return steps * batch / (time.process_time() - t)

    return best(run, repeat)


def bench_env(scene, steps, repeat):
    from wdtgen.nav.env import WirelessNavEnv

    env = WirelessNavEnv(scene)
    acts = np.random.default_rng(0).choice(3, size=steps, p=[0.6, 0.2, 0.2])

    def run():
        env.reset(seed=0, options={"target": 0})
        t = time.process_time()
        for a in acts:
            env.step(int(a))
        return steps / (time.process_time() - t)

    return best(run, repeat)


def bench_episodes(scene, repeat, seeds=20, max_actions=400):
    cfg = NavConfig(max_actions=max_actions, target_detector=True)

    def run():
        pols = [VslamPolicy(s) for s in range(seeds)]
        t = time.process_time()
        recs = run_policy_episodes(
            scene, pols, np.ones(seeds, int), np.arange(seeds), cfg, record_trajectory=False
        )
        return sum(r.n_actions for r in recs) / (time.process_time() - t)

    return best(run, repeat)


def bench_rays(scene, n, repeat):
    caster = DenseRayCaster(scene.free, scene.resolution_m, scene.origin_xy_m, 4.0)
    rng = np.random.default_rng(0)
    r, c = np.nonzero(scene.free)
    k = rng.integers(0, len(r), n)
    xy = scene.cell_to_world(r[k], c[k])
    ang = rng.uniform(-np.pi, np.pi, n)

    def run():
        t = time.process_time()
        caster(xy, ang)
        return n / (time.process_time() - t)

    return best(run, repeat)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--map", default="synth-A")
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    scene = geometric_scene(args.map, n_tx=2)
    c = NavConfig()
    print(
        f"map {args.map}: floorplan {scene.shape} cells at {scene.resolution_m} m, range sensor "
        f"{c.n_rays} rays / {c.fov_deg:g} deg / {c.range_m:g} m, map {c.map_resolution_m:g} m, "
        f"scan matching {'on' if c.scan_matching else 'off'}"
    )
    for b in (1, 8, 16, 32, 64):
        rate = bench_sim(scene, b, args.steps, args.repeat)
        print(f"NavSim.step  batch {b:3d}: {rate:10,.0f} local actions/s (mapping on)")
    rate = bench_sim(scene, 32, args.steps, args.repeat, mapping=False)
    print(f"NavSim.step  batch  32: {rate:10,.0f} local actions/s (mapping off)")
    print(f"WirelessNavEnv (gym, B=1): {bench_env(scene, args.steps, args.repeat):10,.0f} steps/s")
    rate = bench_episodes(scene, max(1, args.repeat - 1))
    print(f"hierarchical episodes (vslam + A* planner, 20 seeds batched): {rate:10,.0f} actions/s")
    print(f"DenseRayCaster: {bench_rays(scene, 100_000, args.repeat):12,.0f} rays/s")


if __name__ == "__main__":
    main()
