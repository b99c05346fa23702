"""The PIRL training protocol: sequential tasks, PPO updates, checkpoints, exact resume, CSV logs.

Protocol of the study:
1. tasks = for each training map in order, its targets (up to ``targets_per_map``) sorted by
   category LOS, first-order NLOS, higher-order NLOS (stable in target index);
2. on a task, episodes run in batches of ``n_envs`` robots in one batched
   :class:`~wdtgen.nav.hierarchy.HierarchicalNav` (the product's global-step environment: mapping,
   planner, actuation and odometry noise, the sensors of evaluation); PPO updates whenever
   ``rollout_steps`` (H_g) global steps of whole episodes have been collected and when the task
   ends; a task ends when at least ``success_needed`` of the last ``success_window`` episodes
   succeeded, or after ``max_episodes`` episodes; the episodes needed are logged (tasks.csv);
3. rotation training (default for ``nprl``): after task k, retrain (same criterion) on a random
   half (floor((k+1)/2)) of the finished tasks 0..k.

The whole schedule, every episode seed and the minibatch order are functions of the run seed, and
checkpoints are written only between updates (no half-collected rollout), so training resumed from
a checkpoint continues bit-identically (``tests/test_pirl_checkpoint.py``).

Outputs in ``out_dir``: ``checkpoint.pt`` (latest, resumable), ``<reward>.pt`` (e.g.
``pirl.pt``: network + config for ``wdtgen evaluate --policy``), ``episodes.csv``,
``updates.csv``, ``tasks.csv``, ``config.json`` and ``config.toml`` (every setting, the nav and
planner sections included).
"""

from __future__ import annotations

import csv
import json
import time
from pathlib import Path

import numpy as np
import torch

from ..atomic import atomic_path
from ..configuration import to_toml
from ..constants import CATEGORY_NAMES
from ..errors import ConfigError, InputError
from ..nav.hierarchy import HierarchicalNav
from .env import TaskGeometry, observation_aoa_rad
from .features import encode_wireless, wireless_array
from .logs import EPISODE_FIELDS, TASK_FIELDS, UPDATE_FIELDS, task_key
from .model import PolicyNet
from .ppo import Episode, ppo_update
from .rewards import StepPhysics, step_reward
from .tasks import build_schedule, episode_seed, load_scene, task_order
from .train_config import TrainConfig


class Trainer:
    """Runs :class:`TrainConfig` in ``out_dir``; ``resume=True`` continues from checkpoint.pt."""

    def __init__(
        self,
        cfg: TrainConfig,
        out_dir: str | Path,
        resume: bool = False,
        progress=None,
        scenes: dict | None = None,
        test_scene=None,
    ):
        self.out = Path(out_dir)
        self.test_scene = test_scene  # the TEST field's scene factory (``cfg.test_field``)
        self.progress = progress or (lambda msg: None)
        ckpt_path = self.out / "checkpoint.pt"
        if resume and ckpt_path.exists():
            ckpt = torch.load(ckpt_path, weights_only=False)
            saved = TrainConfig.from_dict(ckpt["config"])
            if saved != cfg:
                raise ConfigError(
                    f"{ckpt_path} was written by another configuration; use the "
                    "same options to resume or a new -o directory"
                )
        elif ckpt_path.exists() and not resume:
            raise InputError(
                f"{self.out} already holds a training run; pass --resume to continue "
                "it or choose another -o directory"
            )
        else:
            ckpt = None
        self.cfg = cfg
        torch.manual_seed(cfg.seed)
        self.net = PolicyNet(cfg.net)
        self.opt = torch.optim.Adam(self.net.parameters(), lr=cfg.ppo.lr, eps=1e-5)
        self.gen = torch.Generator().manual_seed(cfg.seed)
        self.scenes: dict[str, object] = {}
        self.geoms: dict[str, TaskGeometry] = {}
        for m, sc in (scenes or {}).items():  # injected scenes (tests, demos)
            self._add_scene(m, sc)
        self.tasks: list[tuple[str, int, int]] = []
        for m in cfg.maps:
            sc = self._scene(m)
            self.tasks += [(m, t, c) for t, c in task_order(sc, cfg.targets_per_map)]
        self.schedule = build_schedule(
            len(self.tasks), cfg.use_rotation, cfg.seed, cfg.rotation_max
        )
        self.state = {
            "stage": 0,
            "episodes": 0,
            "history": [],
            "updates": 0,
            "episodes_total": 0,
            "rows": {"episodes": 0, "updates": 0, "tasks": 0},
            "seconds": 0.0,
        }
        if ckpt is not None:
            self.net.load_state_dict(ckpt["model"])
            self.opt.load_state_dict(ckpt["optimizer"])
            self.gen.set_state(ckpt["generator"])
            self.state = ckpt["state"]
            self._truncate_logs()
        else:
            self.out.mkdir(parents=True, exist_ok=True)
            for name in ("episodes", "updates", "tasks"):
                (self.out / f"{name}.csv").unlink(missing_ok=True)
            (self.out / "config.json").write_text(json.dumps(cfg.to_dict(), indent=2))
            (self.out / "config.toml").write_text(to_toml(cfg, "wdtgen train-pirl configuration"))
        self.buffer: list[Episode] = []
        self._env_cache: dict[tuple[str, int], HierarchicalNav] = {}

    # --- io -----------------------------------------------------------------------------------
    def _add_scene(self, m: str, scene) -> None:
        r = self.cfg.reward
        self.scenes[m] = scene
        self.geoms[m] = TaskGeometry(scene, r.snr_range_m, r.direction_step_deg, r.snr_floor_db)

    def _scene(self, m: str):
        if m not in self.scenes:
            self._add_scene(
                m,
                load_scene(m, self.cfg.stores_dir, self.cfg.test_field, test_scene=self.test_scene),
            )
        return self.scenes[m]

    def _truncate_logs(self) -> None:
        """Drop log rows written after the checkpoint (they will be produced again)."""
        for name, fields in (
            ("episodes", EPISODE_FIELDS),
            ("updates", UPDATE_FIELDS),
            ("tasks", TASK_FIELDS),
        ):
            p = self.out / f"{name}.csv"
            keep = self.state["rows"][name]
            rows = list(csv.reader(p.open())) if p.exists() else []
            with p.open("w", newline="") as f:
                w = csv.writer(f)
                w.writerows(rows[: keep + 1] if rows else [fields])

    def _log(self, name: str, fields, row: dict) -> None:
        p = self.out / f"{name}.csv"
        new = not p.exists() or p.stat().st_size == 0
        with p.open("a", newline="") as f:
            w = csv.DictWriter(f, fieldnames=fields)
            if new:
                w.writeheader()
            w.writerow({k: row.get(k, "") for k in fields})
        self.state["rows"][name] += 1

    @property
    def policy_file(self) -> Path:
        """``<out>/<reward kind>.pt``: the network for ``wdtgen evaluate --policy`` (the file
        stem names the policy in the result tables)."""
        return self.out / f"{self.cfg.reward.kind}.pt"

    def save_checkpoint(self) -> None:
        """Atomically write checkpoint.pt and the evaluation file :attr:`policy_file`."""
        ckpt = {
            "format": "wdtgen-pirl-checkpoint/1",
            "config": self.cfg.to_dict(),
            "model": self.net.state_dict(),
            "optimizer": self.opt.state_dict(),
            "generator": self.gen.get_state(),
            "state": self.state,
        }
        policy = {
            "format": "wdtgen-pirl-policy/1",
            "net": self.cfg.net.to_dict(),
            "model": self.net.state_dict(),
            "reward": self.cfg.reward.to_dict(),
            "ppo": self.cfg.ppo.to_dict(),
            "maps": list(self.cfg.maps),
            "updates": self.state["updates"],
        }
        for name, obj in (("checkpoint.pt", ckpt), (self.policy_file.name, policy)):
            with atomic_path(self.out / name) as tmp:
                torch.save(obj, tmp)

    # --- rollout ------------------------------------------------------------------------------
    def _nav(self, m: str, n: int) -> HierarchicalNav:
        """The batched environment of map ``m`` with ``n`` robots (kept; every episode resets its
        robot from the episode's seed)."""
        key = (m, n)
        if key not in self._env_cache:
            self._env_cache[key] = HierarchicalNav(
                self._scene(m), self.cfg.nav, self.cfg.nav_planner, batch=n, record_trajectory=False
            )
        return self._env_cache[key]

    def run_batch(self, stage: int, first_episode: int, n: int) -> list[dict]:
        """Run ``n`` episodes of the current stage's task side by side in one batched
        :class:`HierarchicalNav`; returns their summaries and appends the episodes to the PPO
        buffer. Each robot's global steps end at different times: the network acts for the
        robots awaiting a decision, then the environment runs until some step ends."""
        task, phase = self.schedule[stage]
        m, tx, cat = self.tasks[task]
        geom = self.geoms[m]
        rc = self.cfg.reward
        nav = self._nav(m, n)
        seeds = [episode_seed(self.cfg.seed, stage, first_episode + i) for i in range(n)]
        starts = None
        if self.cfg.random_start:
            radius = nav.sim.required_clearance_m + 0.05
            starts = np.stack([geom.random_start(tx, s, radius) for s in seeds])
        obs = nav.reset(np.full(n, tx), np.asarray(seeds) % 2**31, start_poses=starts)
        pending = dict(enumerate(obs))
        eps = [Episode() for _ in range(n)]
        info = [
            {
                "success": False,
                "n_actions": 0,
                "return": 0.0,
                "dist": 0.0,
                "ls": 0.0,
                "aoa": 0.0,
                "snr": 0.0,
            }
            for _ in range(n)
        ]
        h = self.net.initial_state(n)
        made: dict[int, tuple] = {}
        while not nav.done.all():
            live = sorted(pending)
            if live:
                x = np.stack([encode_wireless(wireless_array(pending[i])) for i in live])
                with torch.no_grad():
                    logits, ls_logits, value, h_new = self.net(
                        torch.from_numpy(x)[:, None], h[:, live]
                    )
                    dist = torch.distributions.Categorical(logits=logits[:, 0])
                    a = torch.multinomial(dist.probs, 1, generator=self.gen)[:, 0]
                    logp = dist.log_prob(a)
                    headings = self.net.headings(torch.from_numpy(x)[:, None])[:, 0].numpy()
                h[:, live] = h_new
                ls_est = ls_logits[:, 0].argmax(-1).numpy()
                decisions = {}
                for j, i in enumerate(live):
                    heading = float(headings[j, int(a[j])])
                    decisions[i] = (heading, int(ls_est[j]))
                    made[i] = (
                        x[j],
                        int(a[j]),
                        float(logp[j]),
                        float(value[j, 0]),
                        heading,
                        observation_aoa_rad(pending[i]),
                    )
            pending = {}
            for rec in nav.step(decisions if live else {}):
                i = rec.robot
                xj, aj, lpj, vj, heading, aoa = made.pop(i)
                states = geom.link_states(tx, rec.path_xy)
                ls0 = int(states[0])
                xy0 = rec.path_xy[0]
                nu = geom.nu(tx, xy0) if (ls0 >= 2 and rc.uses_snr) else np.nan
                phys = StepPhysics(
                    heading,
                    float(geom.distance(tx, xy0)),
                    float(geom.distance(tx, rec.path_xy[-1])),
                    states,
                    aoa,
                    nu,
                    rec.success,
                )
                r, terms = step_reward(rc, phys)
                e = eps[i]
                e.features.append(xj)
                e.actions.append(aj)
                e.logp.append(lpj)
                e.values.append(vj)
                e.rewards.append(r)
                e.link_states.append(min(ls0, 2))
                info[i]["return"] += r
                for k in ("dist", "ls", "aoa", "snr"):
                    info[i][k] += terms[k]
                info[i]["n_actions"] = int(nav.sim.n_actions[i])
                if rec.done:
                    info[i]["success"] = rec.success
                    if not rec.success:  # cut by the action cap: bootstrap
                        xf = encode_wireless(wireless_array(rec.observation))[None, None]
                        with torch.no_grad():
                            _, _, vf, _ = self.net(torch.from_numpy(xf), h[:, [i]])
                        e.bootstrap = float(vf[0, 0])
                else:
                    pending[i] = rec.observation
            decisions = {}
        self.buffer += eps
        out = []
        for i in range(n):
            out.append(
                {
                    **task_key(stage, phase, task, m, tx, cat),
                    "episode": first_episode + i,
                    "seed": seeds[i],
                    "success": int(info[i]["success"]),
                    "n_actions": info[i]["n_actions"],
                    "n_global": len(eps[i]),
                    "return": round(info[i]["return"], 6),
                    "cost_dist": round(info[i]["dist"], 6),
                    "cost_ls": info[i]["ls"],
                    "cost_aoa": round(info[i]["aoa"], 6),
                    "cost_snr": round(info[i]["snr"], 6),
                }
            )
        return out

    def update(self, stage: int, t0: float) -> None:
        if not self.buffer:
            return
        stats = ppo_update(self.net, self.opt, self.buffer, self.cfg.ppo, self.gen)
        self.state["updates"] += 1
        n = sum(len(e) for e in self.buffer)
        self.buffer = []
        self._log(
            "updates",
            UPDATE_FIELDS,
            {
                "update": self.state["updates"],
                "stage": stage,
                "episodes_total": self.state["episodes_total"],
                "transitions": n,
                "seconds": round(self.state["seconds"] + time.perf_counter() - t0, 3),
                **{k: round(v, 6) for k, v in stats.items()},
            },
        )

    # --- protocol -----------------------------------------------------------------------------
    def train(self, max_updates: int | None = None) -> dict:
        """Run (or continue) the schedule; stop early after ``max_updates`` updates in this call
        (a checkpoint is written there, as after an interruption). Returns the state."""
        cfg, st = self.cfg, self.state
        done_updates = 0
        t0 = time.perf_counter()
        while st["stage"] < len(self.schedule):
            stage = st["stage"]
            task, phase = self.schedule[stage]
            m, tx, cat = self.tasks[task]
            if st["episodes"] == 0:
                self.progress(
                    f"stage {stage + 1}/{len(self.schedule)} ({phase}): map {m} target "
                    f"{tx} ({CATEGORY_NAMES[cat]})"
                )
            n = min(cfg.n_envs, cfg.max_episodes - st["episodes"])
            for row in self.run_batch(stage, st["episodes"], n):
                self._log("episodes", EPISODE_FIELDS, row)
                st["history"].append(row["success"])
            st["episodes"] += n
            st["episodes_total"] += n
            last = st["history"][-cfg.success_window :]
            solved = sum(last) >= cfg.success_needed
            task_over = solved or st["episodes"] >= cfg.max_episodes
            if task_over or sum(len(e) for e in self.buffer) >= cfg.ppo.rollout_steps:
                self.update(stage, t0)
                done_updates += 1
            if task_over:
                self._log(
                    "tasks",
                    TASK_FIELDS,
                    {
                        **task_key(stage, phase, task, m, tx, cat),
                        "episodes": st["episodes"],
                        "solved": int(solved),
                        "success_last10": sum(last),
                    },
                )
                self.progress(
                    f"  done after {st['episodes']} episodes "
                    f"({'solved' if solved else 'cap reached'})"
                )
                st.update(stage=stage + 1, episodes=0, history=[])
            if task_over or (self.buffer == [] and st["updates"] % cfg.checkpoint_every == 0):
                if not self.buffer:
                    st["seconds"] += time.perf_counter() - t0
                    t0 = time.perf_counter()
                    self.save_checkpoint()
            if max_updates is not None and done_updates >= max_updates and not self.buffer:
                self.save_checkpoint()
                break
        if st["stage"] >= len(self.schedule):
            st["seconds"] += time.perf_counter() - t0
            self.save_checkpoint()
        return st
