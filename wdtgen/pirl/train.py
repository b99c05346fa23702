"""The PIRL training protocol: sequential tasks, PPO updates, checkpoints, exact resume, CSV logs.

Protocol of the study:
1. tasks = for each training map in order, its targets (up to ``targets_per_map``) sorted by
   category LOS, first-order NLOS, higher-order NLOS (stable in target index);
2. on a task, episodes run in batches of ``n_envs`` parallel environments; PPO updates whenever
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
``updates.csv``, ``tasks.csv``, ``config.json``.
"""

from __future__ import annotations

import csv
import json
import os
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np
import torch

from ..errors import ConfigError, InputError, StoreError
from .env import NavGlobalEnv, StandinGlobalEnv, TaskGeometry, observation_aoa_rad
from .features import encode_wireless, wireless_array
from .model import NetConfig, PolicyNet
from .ppo import Episode, PPOConfig, ppo_update
from .rewards import RewardConfig, StepPhysics, step_reward

EPISODE_FIELDS = ("stage", "phase", "task", "map", "tx", "category", "episode", "seed", "success",
                  "n_actions", "n_global", "return", "cost_dist", "cost_ls", "cost_aoa",
                  "cost_snr")  # fmt: skip
UPDATE_FIELDS = ("update", "stage", "episodes_total", "transitions", "policy_loss", "value_loss",
                 "entropy", "ls_loss", "approx_kl", "clip_frac", "ls_acc", "seconds")  # fmt: skip
TASK_FIELDS = ("stage", "phase", "task", "map", "tx", "category", "episodes", "solved",
               "success_last10")  # fmt: skip
CATEGORY_NAMES = ("LOS", "NLOS1", "NLOS2", "outage")
#: ``nav``: the full hierarchical task of wdtgen.nav; ``standin``: the fast minimal stand-in.
TRAIN_ENVS = ("nav", "standin")


@dataclass(frozen=True)
class TrainConfig:
    """Everything a training run depends on (written to config.json and the checkpoint).

    maps               training map names (resolved, e.g. ``synth-A``)
    stores_dir         directory of ``<map>.zarr`` stores; None with ``test_field``
    test_field         use the geometric TEST field of :mod:`wdtgen.nav.testfield` (no store)
    env                ``nav`` (:class:`~wdtgen.pirl.env.NavGlobalEnv`, the full task) or
                       ``standin`` (:class:`~wdtgen.pirl.env.StandinGlobalEnv`, fast, no noise)
    targets_per_map    targets per map (10)
    max_episodes       episode cap per task (1000)
    success_window / success_needed  the task-end criterion (6 of the last 10)
    n_envs             parallel environments (episodes per batch)
    rotation           rotation training; None = on for ``nprl`` only
    max_actions        local-action cap of an episode (2000)
    random_start       episodes start at a seeded random free position and heading
                       instead of the map's fixed start (the fixed start lets the recurrent
                       policy memorise one trajectory per task instead of reading W(p))
    seed               run seed
    checkpoint_every   also checkpoint after every N updates (tasks always end with one)
    """

    maps: tuple[str, ...] = ("synth-A",)
    stores_dir: str | None = None
    test_field: bool = False
    env: str = "nav"
    targets_per_map: int = 10
    max_episodes: int = 1000
    success_window: int = 10
    success_needed: int = 6
    n_envs: int = 4
    rotation: bool | None = None
    max_actions: int = 2000
    random_start: bool = False
    seed: int = 0
    checkpoint_every: int = 10
    reward: RewardConfig = field(default_factory=RewardConfig)
    ppo: PPOConfig = field(default_factory=PPOConfig)
    net: NetConfig = field(default_factory=NetConfig)

    def __post_init__(self) -> None:
        if not self.maps:
            raise ConfigError("training needs at least one map")
        if self.env not in TRAIN_ENVS:
            raise ConfigError(
                f"unknown training env {self.env!r}; choose {' or '.join(TRAIN_ENVS)}"
            )
        if not self.test_field and not self.stores_dir:
            raise ConfigError("give --stores DIR (with DIR/<map>.zarr) or --test-field")
        if not 1 <= self.success_needed <= self.success_window:
            raise ConfigError("need 1 <= success_needed <= success_window")
        for name in (
            "targets_per_map",
            "max_episodes",
            "n_envs",
            "max_actions",
            "checkpoint_every",
        ):
            if getattr(self, name) < 1:
                raise ConfigError(f"{name} must be >= 1, got {getattr(self, name)}")

    @property
    def use_rotation(self) -> bool:
        return self.reward.kind == "nprl" if self.rotation is None else bool(self.rotation)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["maps"] = list(self.maps)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> TrainConfig:
        d = dict(d)
        d["maps"] = tuple(d["maps"])
        d["reward"] = RewardConfig(**d["reward"])
        d["ppo"] = PPOConfig(**d["ppo"])
        d["net"] = NetConfig(**d["net"])
        return cls(**d)


def smoke_config(**overrides) -> TrainConfig:
    """A tiny budget for CI: one small procedural map, 2 targets, 6 episodes per task at most."""
    base = TrainConfig(
        maps=("synth-A",),
        test_field=True,
        env="nav",
        targets_per_map=2,
        max_episodes=6,
        n_envs=2,
        max_actions=400,
        checkpoint_every=1,
        ppo=PPOConfig(rollout_steps=32, epochs=2),
    )
    return replace(base, **overrides)


# --- scenes and tasks -----------------------------------------------------------------------
def load_scene(map_name: str, stores_dir: str | None, test_field: bool, n_tx: int = 10):
    """The :class:`~wdtgen.nav.scene.WirelessScene` of a map: from ``stores_dir/<map>.zarr`` or,
    with ``test_field``, the geometric TEST field (not ray-traced data)."""
    from ..nav.scene import WirelessScene

    if test_field:
        from ..nav.testfield import geometric_scene

        return geometric_scene(map_name, n_tx=n_tx, seed=0)
    path = Path(stores_dir) / f"{map_name}.zarr"
    if not path.exists():
        raise StoreError(f"no store {path}; build it with `wdtgen build --map {map_name}` or pass "
                         "--test-field for the geometric test field")  # fmt: skip
    from ..store import open_dataset

    return WirelessScene.from_dataset(open_dataset(path), name=map_name)


def task_order(scene, limit: int) -> list[tuple[int, int]]:
    """[(tx, category)] of a scene: LOS first, then first-order, then higher-order NLOS targets
    (outage targets last), stable in target index. With ``limit`` below the number of targets,
    ``limit`` of them evenly spaced over that order (so a reduced budget still spans the
    categories)."""
    cats = sorted((scene.category(t), t) for t in range(scene.n_tx))
    if limit < len(cats):
        pick = np.unique(np.round(np.linspace(0, len(cats) - 1, limit)).astype(int))
        cats = [cats[i] for i in pick]
    return [(t, c) for c, t in cats]


def build_schedule(n_tasks: int, rotation: bool, seed: int) -> list[tuple[int, str]]:
    """[(task index, phase 'main' | 'rotation')] of the whole run (deterministic in ``seed``)."""
    out: list[tuple[int, str]] = []
    for k in range(n_tasks):
        out.append((k, "main"))
        if rotation and k >= 1:
            rng = np.random.default_rng(np.random.SeedSequence([seed, k, 0x0207]))
            pick = rng.choice(k + 1, size=(k + 1) // 2, replace=False)
            out += [(int(j), "rotation") for j in pick]
    return out


def episode_seed(seed: int, stage: int, episode: int) -> int:
    """Integer environment seed of one episode (a function of run seed, stage, episode)."""
    return int(np.random.SeedSequence([seed, stage, episode, 0xE915]).generate_state(1)[0])


# --- the trainer ------------------------------------------------------------------------------
class Trainer:
    """Runs :class:`TrainConfig` in ``out_dir``; ``resume=True`` continues from checkpoint.pt."""

    def __init__(
        self,
        cfg: TrainConfig,
        out_dir: str | Path,
        resume: bool = False,
        progress=None,
        scenes: dict | None = None,
    ):
        self.out = Path(out_dir)
        self.progress = progress or (lambda msg: None)
        ckpt_path = self.out / "checkpoint.pt"
        if resume and ckpt_path.exists():
            ckpt = torch.load(ckpt_path, weights_only=False)
            saved = TrainConfig.from_dict(ckpt["config"])
            if saved != cfg:
                raise ConfigError(f"{ckpt_path} was written by another configuration; use the "
                                  "same options to resume or a new -o directory")  # fmt: skip
        elif ckpt_path.exists() and not resume:
            raise InputError(f"{self.out} already holds a training run; pass --resume to continue "
                             "it or choose another -o directory")  # fmt: skip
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
        self.schedule = build_schedule(len(self.tasks), cfg.use_rotation, cfg.seed)
        self.state = {"stage": 0, "episodes": 0, "history": [], "updates": 0,
                      "episodes_total": 0, "rows": {"episodes": 0, "updates": 0, "tasks": 0},
                      "seconds": 0.0}  # fmt: skip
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
        self.buffer: list[Episode] = []
        self._env_cache: dict[str, list] = {}

    # --- io -----------------------------------------------------------------------------------
    def _add_scene(self, m: str, scene) -> None:
        r = self.cfg.reward
        self.scenes[m] = scene
        self.geoms[m] = TaskGeometry(scene, r.snr_range_m, r.direction_step_deg, r.snr_floor_db)

    def _scene(self, m: str):
        if m not in self.scenes:
            self._add_scene(m, load_scene(m, self.cfg.stores_dir, self.cfg.test_field))
        return self.scenes[m]

    def _truncate_logs(self) -> None:
        """Drop log rows written after the checkpoint (they will be produced again)."""
        for name, fields in (("episodes", EPISODE_FIELDS), ("updates", UPDATE_FIELDS),
                             ("tasks", TASK_FIELDS)):  # fmt: skip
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
        ckpt = {"format": "wdtgen-pirl-checkpoint/1", "config": self.cfg.to_dict(),
                "model": self.net.state_dict(), "optimizer": self.opt.state_dict(),
                "generator": self.gen.get_state(), "state": self.state}  # fmt: skip
        policy = {"format": "wdtgen-pirl-policy/1", "net": self.cfg.net.to_dict(),
                  "model": self.net.state_dict(), "reward": self.cfg.reward.to_dict(),
                  "ppo": self.cfg.ppo.to_dict(), "maps": list(self.cfg.maps),
                  "updates": self.state["updates"]}  # fmt: skip
        for name, obj in (("checkpoint.pt", ckpt), (self.policy_file.name, policy)):
            tmp = self.out / f".{name}.tmp"
            torch.save(obj, tmp)
            os.replace(tmp, self.out / name)

    # --- rollout ------------------------------------------------------------------------------
    def _envs(self, m: str, n: int) -> list:
        """``n`` environments of map ``m`` (kept; every episode resets them from its seed)."""
        envs = self._env_cache.setdefault(m, [])
        while len(envs) < n:
            envs.append(self._make_env(m))
        return envs[:n]

    def _make_env(self, m: str):
        scene = self._scene(m)
        if self.cfg.env == "nav":
            try:
                return NavGlobalEnv(scene, self.cfg.ppo.local_steps, self.cfg.max_actions,
                                    random_start=self.cfg.random_start,
                                    geometry=self.geoms[m])  # fmt: skip
            except ImportError as exc:
                raise ConfigError(f"--env nav needs the nav extra ({exc}); install "
                                  "'wdtgen[nav]' or train with --env standin") from exc  # fmt: skip
        return StandinGlobalEnv(scene, local_steps=self.cfg.ppo.local_steps,
                                max_actions=self.cfg.max_actions,
                                random_start=self.cfg.random_start,
                                geometry=self.geoms[m])  # fmt: skip

    def run_batch(self, stage: int, first_episode: int, n: int) -> list[dict]:
        """Run ``n`` episodes of the current stage's task in lockstep; returns their summaries
        and appends the episodes to the PPO buffer."""
        task, phase = self.schedule[stage]
        m, tx, cat = self.tasks[task]
        self._scene(m)
        geom = self.geoms[m]
        rc = self.cfg.reward
        envs = self._envs(m, n)
        seeds = [episode_seed(self.cfg.seed, stage, first_episode + i) for i in range(n)]
        obs = [e.reset(tx, s) for e, s in zip(envs, seeds, strict=True)]
        eps = [Episode() for _ in range(n)]
        info = [{"success": False, "n_actions": 0, "return": 0.0, "dist": 0.0, "ls": 0.0,
                 "aoa": 0.0, "snr": 0.0} for _ in range(n)]  # fmt: skip
        h = self.net.initial_state(n)
        live = list(range(n))
        bins = self.net.bin_centres_rad().numpy()
        while live:
            x = np.stack([encode_wireless(wireless_array(obs[i])) for i in live])
            with torch.no_grad():
                logits, ls_logits, value, h_new = self.net(torch.from_numpy(x)[:, None], h[:, live])
                dist = torch.distributions.Categorical(logits=logits[:, 0])
                probs = dist.probs
                a = torch.multinomial(probs, 1, generator=self.gen)[:, 0]
                logp = dist.log_prob(a)
            h[:, live] = h_new
            ls_est = ls_logits[:, 0].argmax(-1).numpy()
            still = []
            for j, i in enumerate(live):
                env = envs[i]
                xy0 = env.true_xy
                heading = float(bins[int(a[j])])
                aoa = observation_aoa_rad(obs[i])
                res = env.step(heading, int(ls_est[j]))
                states = geom.link_states(tx, res.path_xy)
                ls0 = int(states[0])
                nu = geom.nu(tx, xy0) if (ls0 >= 2 and rc.uses_snr) else np.nan
                phys = StepPhysics(heading, float(geom.distance(tx, xy0)),
                                   float(geom.distance(tx, res.path_xy[-1])), states, aoa, nu,
                                   res.success)  # fmt: skip
                r, terms = step_reward(rc, phys)
                e = eps[i]
                e.features.append(x[j])
                e.actions.append(int(a[j]))
                e.logp.append(float(logp[j]))
                e.values.append(float(value[j, 0]))
                e.rewards.append(r)
                e.link_states.append(min(ls0, 2))
                info[i]["return"] += r
                for k in ("dist", "ls", "aoa", "snr"):
                    info[i][k] += terms[k]
                info[i]["n_actions"] = env.n_actions
                obs[i] = res.observation
                if res.done:
                    info[i]["success"] = res.success
                    if not res.success:  # cut by the action cap: bootstrap
                        xf = encode_wireless(wireless_array(obs[i]))[None, None]
                        with torch.no_grad():
                            _, _, vf, _ = self.net(torch.from_numpy(xf), h[:, [i]])
                        e.bootstrap = float(vf[0, 0])
                else:
                    still.append(i)
            live = still
        self.buffer += eps
        out = []
        for i in range(n):
            out.append({"stage": stage, "phase": phase, "task": task, "map": m, "tx": tx,
                        "category": CATEGORY_NAMES[cat], "episode": first_episode + i,
                        "seed": seeds[i], "success": int(info[i]["success"]),
                        "n_actions": info[i]["n_actions"], "n_global": len(eps[i]),
                        "return": round(info[i]["return"], 6),
                        "cost_dist": round(info[i]["dist"], 6), "cost_ls": info[i]["ls"],
                        "cost_aoa": round(info[i]["aoa"], 6),
                        "cost_snr": round(info[i]["snr"], 6)})  # fmt: skip
        return out

    def update(self, stage: int, t0: float) -> None:
        if not self.buffer:
            return
        stats = ppo_update(self.net, self.opt, self.buffer, self.cfg.ppo, self.gen)
        self.state["updates"] += 1
        n = sum(len(e) for e in self.buffer)
        self.buffer = []
        self._log("updates", UPDATE_FIELDS, {"update": self.state["updates"], "stage": stage,
                  "episodes_total": self.state["episodes_total"], "transitions": n,
                  "seconds": round(self.state["seconds"] + time.perf_counter() - t0, 3),
                  **{k: round(v, 6) for k, v in stats.items()}})  # fmt: skip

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
                self.progress(f"stage {stage + 1}/{len(self.schedule)} ({phase}): map {m} target "
                              f"{tx} ({CATEGORY_NAMES[cat]})")  # fmt: skip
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
                self._log("tasks", TASK_FIELDS, {"stage": stage, "phase": phase, "task": task,
                          "map": m, "tx": tx, "category": CATEGORY_NAMES[cat],
                          "episodes": st["episodes"], "solved": int(solved),
                          "success_last10": sum(last)})  # fmt: skip
                self.progress(f"  done after {st['episodes']} episodes "
                              f"({'solved' if solved else 'cap reached'})")  # fmt: skip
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
