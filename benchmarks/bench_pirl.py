"""PIRL throughput: policy forward, environments, PPO update, per-episode cost, and the
extrapolated full-protocol training time (15 maps x 10 targets) on this machine.

    python benchmarks/bench_pirl.py [--map synth-A] [--episodes 6] [--repeat 2]

Scenes come from the geometric TEST field (no store needed). The per-episode cost is measured
with two stand-ins for a policy: an untrained network (long, wandering episodes: the cost of an
early task) and an AoA-following heuristic (short episodes: the cost once the policy has learned
to use the wireless field). The full-protocol figure is an extrapolation, not a measurement.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from wdtgen.pirl.env import NavGlobalEnv, StandinGlobalEnv
from wdtgen.pirl.features import encode_wireless, strongest_aoa_deg, wireless_array
from wdtgen.pirl.model import PolicyNet
from wdtgen.pirl.ppo import Episode, PPOConfig, ppo_update
from wdtgen.pirl.tasks import task_order
from wdtgen.testing.navfield import geometric_scene


def best_of(fn, repeat):
    out = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        r = fn()
        dt = time.perf_counter() - t0
        if out is None or dt < out[0]:
            out = (dt, r)
    return out


def run_episodes(env, tx, policy, n, seed=0):
    steps = actions = 0
    for i in range(n):
        obs = env.reset(tx, seed + i)
        while True:
            res = env.step(*policy(obs))
            obs = res.observation
            steps += 1
            actions += res.n_actions
            if res.done:
                break
    return steps, actions


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--map", default="synth-A")
    ap.add_argument("--episodes", type=int, default=6)
    ap.add_argument("--repeat", type=int, default=2)
    args = ap.parse_args()
    torch.set_num_threads(1)
    scene = geometric_scene(args.map)
    tasks = task_order(scene, 10)
    net = PolicyNet()
    rng = np.random.default_rng(0)
    bins = net.bin_centres_rad().numpy()

    # 1. policy forward, batched
    for B in (1, 4):
        x = torch.from_numpy(rng.standard_normal((B, 1, 30)).astype(np.float32))
        h = net.initial_state(B)

        def fwd(x=x, h=h):
            with torch.no_grad():
                for _ in range(200):
                    net(x, h)

        dt, _ = best_of(fwd, args.repeat)
        print(f"policy forward  B={B}: {dt / 200 * 1e3:.3f} ms per call")

    # 2. PPO update on 100 transitions (the H_g rollout)
    eps = []
    for _ in range(10):
        e = Episode()
        for _ in range(10):
            e.features.append(rng.standard_normal(30).astype(np.float32))
            e.actions.append(int(rng.integers(36)))
            e.logp.append(float(np.log(1 / 36)))
            e.values.append(0.0)
            e.rewards.append(float(rng.normal()))
            e.link_states.append(int(rng.integers(3)))
        eps.append(e)
    opt = torch.optim.Adam(net.parameters(), lr=3e-4)
    gen = torch.Generator().manual_seed(0)
    dt_upd, _ = best_of(lambda: ppo_update(net, opt, eps, PPOConfig(), gen), args.repeat)
    print(f"PPO update (100 transitions, 10 epochs, minibatch 64): {dt_upd:.3f} s")

    fresh = PolicyNet()

    def untrained(obs):
        x = torch.from_numpy(encode_wireless(wireless_array(obs)))[None, None]
        with torch.no_grad():
            logits, ls, _, _ = fresh(x, fresh.initial_state(1))
        k = int(torch.multinomial(torch.softmax(logits[0, 0], -1), 1)[0])
        return float(bins[k]), int(ls[0, 0].argmax())

    def aoa_follow(obs):
        a = strongest_aoa_deg(wireless_array(obs))
        return (float(np.radians(a)) if np.isfinite(a) else float(rng.uniform(0, 2 * np.pi))), 0

    # 3./4. environments and episodes
    results = {}
    for env_name, make in (("standin", StandinGlobalEnv), ("nav", NavGlobalEnv)):
        env = make(scene)
        for pol_name, pol in (("untrained", untrained), ("aoa-follow", aoa_follow)):
            per_task = []
            for tx, _cat in tasks[:: max(1, len(tasks) // 3)][:3]:
                n = args.episodes if pol_name == "aoa-follow" else max(2, args.episodes // 3)
                t0 = time.perf_counter()
                steps, actions = run_episodes(env, tx, pol, n)
                dt = time.perf_counter() - t0
                per_task.append((dt / n, steps / n, actions / n, actions / dt))
            a = np.array(per_task)
            results[(env_name, pol_name)] = a[:, 0].mean()
            print(
                f"{env_name:8s} {pol_name:10s}: {a[:, 0].mean():.3f} s/episode, "
                f"{a[:, 1].mean():.1f} global steps, {a[:, 2].mean():.0f} actions, "
                f"{a[:, 3].mean():.0f} actions/s"
            )

    # 5. extrapolation of the full protocol (15 maps x 10 targets)
    n_tasks = 150
    print("\nFull protocol extrapolation (15 maps x 10 targets = 150 tasks, nav env, 1 core):")
    for label, e_task, cost in (
        (
            "best case: every task solved in 6 episodes, short episodes",
            6,
            results[("nav", "aoa-follow")],
        ),
        ("10 episodes per task, short episodes", 10, results[("nav", "aoa-follow")]),
        (
            "30 episodes per task, half of them wandering",
            30,
            0.5 * (results[("nav", "aoa-follow")] + results[("nav", "untrained")]),
        ),
        ("1000-episode cap on every task, wandering", 1000, results[("nav", "untrained")]),
    ):
        episodes = n_tasks * e_task
        updates = episodes * 10 / 100  # ~10 global steps per episode, one update per H_g = 100
        hours = (episodes * cost + updates * dt_upd) / 3600
        print(f"  {label}: {episodes} episodes -> {hours:.2f} h")


if __name__ == "__main__":
    main()
