"""``wdtgen/WIN-v0``: the wireless indoor navigation task as a Gymnasium environment.

One local action per ``step`` (0 forward 0.25 m, 1 turn left 10 deg, 2 turn right 10 deg). The
observation is a dict (the true pose, map and link state are hidden):

* ``wireless`` (5, 3) float32 W(p): SNR [dB], AoA [deg], AoD [deg]; invalid paths are 0 with
  ``wireless_valid`` (5,) int8 = 0 (Gymnasium spaces cannot hold NaN);
* ``pose`` (3,) float32 odometry estimate (x [m], y [m], heading [rad]);
* ``map`` (2, h, w) float32 estimated map (obstacle probability, explored);
* ``ranges`` (n_rays,) float32 range scan [m];
* ``target`` (3,) float32 (seen 0/1, range [m], bearing [rad]), zero unless the target is in the
  range sensor's unobstructed view.

Reward (for RL on the local level): the decrease of the true geodesic distance to the target's
success disc [m], -0.01 per action, +10 on success. An episode terminates on success and is
truncated at ``max_actions``. :class:`HierarchicalNav` is the same task one global step at a time.
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..errors import ConfigError
from .agents import GlobalObservation, HierarchicalAgent, global_observation, oracle_planner
from .planning import PlannerConfig
from .scene import WirelessScene
from .sim import NavConfig, NavSim


def load_scenes(scenes) -> list[WirelessScene]:
    """``scenes``: a :class:`WirelessScene`, a store path, or a list of either."""
    items = scenes if isinstance(scenes, list | tuple) else [scenes]
    out = []
    for s in items:
        if isinstance(s, WirelessScene):
            out.append(s)
        elif isinstance(s, str | Path):
            from ..store import open_dataset

            out.append(WirelessScene.from_dataset(open_dataset(s)))
        else:
            raise ConfigError(f"expected a WirelessScene or a store path, got {type(s).__name__}")
    if not out:
        raise ConfigError("the navigation environment needs at least one scene")
    return out


#: |SNR| [dB] bound of the wireless observation (values are clipped to it).
WIRELESS_BOUND = (200.0,)


class WirelessNavEnv(gym.Env):
    """Gymnasium environment over one or more scenes; each episode picks a scene and a target
    (``reset(options={"scene": i, "target": t})`` fixes them, otherwise drawn from the seed)."""

    metadata = {"render_modes": []}

    def __init__(self, scenes, config: NavConfig | None = None):
        self.scenes = load_scenes(scenes)
        self.config = config or NavConfig()
        self.sims = [NavSim(s, self.config, batch=1) for s in self.scenes]
        shapes = {sim.geom.shape for sim in self.sims}
        h = max(s[0] for s in shapes)
        w = max(s[1] for s in shapes)
        self.map_shape = (h, w)
        n, rmax = self.config.n_rays, float(self.config.range_m)
        big = np.float32(1e4)
        wlo = np.tile(np.array([-WIRELESS_BOUND[0], -180, -180], np.float32), (5, 1))
        self.action_space = spaces.Discrete(3)
        self.observation_space = spaces.Dict(
            {
                "wireless": spaces.Box(wlo, -wlo, dtype=np.float32),
                "wireless_valid": spaces.MultiBinary(5),
                "pose": spaces.Box(
                    np.array([-big, -big, -np.pi], np.float32),
                    np.array([big, big, np.pi], np.float32),
                ),
                "map": spaces.Box(0.0, 1.0, (2, h, w), np.float32),
                "ranges": spaces.Box(0.0, rmax, (n,), np.float32),
                "target": spaces.Box(
                    np.array([0, 0, -np.pi], np.float32), np.array([1, rmax, np.pi], np.float32)
                ),
            }
        )
        self.sim: NavSim = self.sims[0]
        self.scene_index = 0
        self._geo = None

    def _obs(self) -> dict:
        sim = self.sim
        w = sim.wireless(np.array([0]))[0]
        valid = np.isfinite(w).all(axis=1)
        m = np.zeros((2, *self.map_shape), np.float32)
        h, wd = sim.geom.shape
        m[0, :h, :wd] = sim.obstacle_prob(0)
        m[1, :h, :wd] = sim.explored[0]
        m[0, h:, :] = 0.5
        m[0, :, wd:] = 0.5
        seen = bool(sim.target_seen[0])
        tgt = np.zeros(3, np.float32)
        if seen:
            tgt[:] = (1.0, min(sim.target_polar[0, 0], self.config.range_m), sim.target_polar[0, 1])
        return {
            "wireless": np.clip(
                np.where(valid[:, None], w, 0.0),
                self.observation_space["wireless"].low,
                self.observation_space["wireless"].high,
            ).astype(np.float32),
            "wireless_valid": valid.astype(np.int8),
            "pose": sim.est_pose[0].astype(np.float32),
            "map": m,
            "ranges": sim.ranges[0].astype(np.float32),
            "target": np.clip(tgt, [0, 0, -np.pi], [1, self.config.range_m, np.pi]).astype(
                np.float32
            ),
        }

    def _geodesic(self) -> float:
        return self._geo.distance(self.sim.true_pose[0, :2])

    def _info(self) -> dict:
        sim = self.sim
        return {
            "map_name": sim.scene.name,
            "target": int(sim.target[0]),
            "n_actions": int(sim.n_actions[0]),
            "collided": bool(sim.collided[0]),
            "success": bool(sim.success(np.array([0]))[0]),
            "path_length_m": float(sim.path_length_m[0]),
        }

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = options or {}
        i = options.get("scene")
        i = int(self.np_random.integers(len(self.sims))) if i is None else int(i)
        self.scene_index, self.sim = i, self.sims[i]
        t = options.get("target")
        t = int(self.np_random.integers(self.sim.scene.n_tx)) if t is None else int(t)
        episode_seed = int(self.np_random.integers(2**31))
        self.sim.reset(np.array([t]), np.array([episode_seed]))
        self._geo = oracle_planner(self.sim, t)[1]
        self._last_geo = self._geodesic()
        return self._obs(), self._info()

    def step(self, action):
        if not self.action_space.contains(action):
            raise ConfigError(f"action must be 0 (forward), 1 (left) or 2 (right), got {action!r}")
        self.sim.step(np.array([int(action)]), np.array([0]))
        geo = self._geodesic()
        progress = self._last_geo - geo if np.isfinite(geo) and np.isfinite(self._last_geo) else 0.0
        self._last_geo = geo
        success = bool(self.sim.success(np.array([0]))[0])
        reward = float(progress) - 0.01 + (10.0 if success else 0.0)
        truncated = not success and int(self.sim.n_actions[0]) >= self.config.max_actions
        return self._obs(), reward, success, truncated, self._info()


class HierarchicalNav:
    """The task one global step at a time, for global policies trained by RL (e.g. PIRL).

    ``reset(target, seed, scene)`` -> :class:`GlobalObservation`; ``step(heading, link)`` places
    the long-term goal and runs local actions until ``H_l`` actions, the goal is reached, or the
    episode ends -> (observation, n_actions, terminated, truncated, info).
    """

    def __init__(
        self, scenes, config: NavConfig | None = None, planner: PlannerConfig | None = None
    ):
        self.scenes = load_scenes(scenes)
        self.config = config or NavConfig()
        self.planner = planner or PlannerConfig()
        self.sims = [NavSim(s, self.config, batch=1) for s in self.scenes]
        self.sim = self.sims[0]
        self._agent = HierarchicalAgent(_Fixed(), self.planner)

    def reset(
        self, target: int = 0, seed: int = 0, scene: int = 0, start_pose=None
    ) -> GlobalObservation:
        """Start an episode (at ``start_pose`` (3,) x, y [m], heading [rad] if given, else at the
        scene's start pose)."""
        self.sim = self.sims[int(scene)]
        poses = None if start_pose is None else np.asarray(start_pose, np.float64)[None]
        self.sim.reset(np.array([int(target)]), np.array([int(seed)]), start_poses=poses)
        self._agent.reset(self.sim, 0)
        return global_observation(self.sim, 0)

    def step(self, heading_rad: float, link_state: int):
        sim, agent = self.sim, self._agent
        agent.policy.value = (float(heading_rad), int(link_state))
        agent._call_global(sim, 0)
        n = 0
        while True:
            a = agent.navigator.act(sim.est_pose[0], sim.logodds[0], bool(sim.collided[0]))
            if a is None and n > 0:
                break
            sim.step(np.array([1 if a is None else a]), np.array([0]))
            n += 1
            success = bool(sim.success(np.array([0]))[0])
            truncated = int(sim.n_actions[0]) >= self.config.max_actions
            if success or truncated or n >= self.planner.global_interval:
                break
        success = bool(sim.success(np.array([0]))[0])
        truncated = not success and int(sim.n_actions[0]) >= self.config.max_actions
        info = {"n_actions": int(sim.n_actions[0]), "success": success}
        return global_observation(sim, 0), n, success, truncated, info


class _Fixed:
    """A global policy returning a preset action (used by :class:`HierarchicalNav`)."""

    value = (0.0, 0)

    def reset(self) -> None:
        pass

    def act(self, observation) -> tuple[float, int]:
        return self.value
