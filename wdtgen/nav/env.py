"""``wdtgen/WIN-v0``: the wireless indoor navigation task as a Gymnasium environment.

One local action per ``step`` (0 forward 0.25 m, 1 turn left 10 deg, 2 turn right 10 deg). The
observation is a dict (the true pose, map and link state are hidden):

* ``wireless`` (5, 3) float32 W(p): SNR [dB], AoA [deg], AoD [deg]; invalid paths are 0 with
  ``wireless_valid`` (5,) int8 = 0 (Gymnasium spaces cannot hold NaN);
* ``pose`` (3,) float32 pose estimate (x [m], y [m], heading [rad]);
* ``map`` (2, h, w) float32 estimated map (obstacle probability, explored);
* ``ranges`` (n_rays,) float32 range scan [m];
* ``detection`` (3,) float32 (detected 0/1, range [m], bearing [rad]) -- only when the
  configuration enables the camera-like ``target_detector``.

Reward (for RL on the local level): the decrease of the true geodesic distance to the target's
success disc [m], -0.01 per action, +10 on success. An episode terminates on success and is
truncated at ``max_actions`` (also registered as the spec's ``max_episode_steps``).
``render_mode="rgb_array"`` draws the floorplan, the estimated map, the robot and the target.
The global-step environment is :class:`wdtgen.nav.hierarchy.HierarchicalNav`.
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..errors import ConfigError
from .agents import oracle_planner
from .scene import WirelessScene, load_scene
from .sim import NavSim
from .sim_config import NavConfig


def load_scenes(scenes) -> list[WirelessScene]:
    """``scenes``: a :class:`WirelessScene`, a store path, or a list of either."""
    items = scenes if isinstance(scenes, list | tuple) else [scenes]
    out = []
    for s in items:
        if isinstance(s, WirelessScene):
            out.append(s)
        elif isinstance(s, str | Path):
            out.append(load_scene(s))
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

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, scenes, config: NavConfig | None = None, render_mode: str | None = None):
        if render_mode not in (None, "rgb_array"):
            raise ConfigError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self.scenes = load_scenes(scenes)
        self.config = config or NavConfig()
        self.sims = [NavSim(s, self.config, batch=1) for s in self.scenes]
        shapes = {sim.lattice.shape for sim in self.sims}
        h = max(s[0] for s in shapes)
        w = max(s[1] for s in shapes)
        self.map_shape = (h, w)
        n, rmax = self.config.n_rays, float(self.config.range_m)
        big = np.float32(1e4)
        wlo = np.tile(np.array([-WIRELESS_BOUND[0], -180, -180], np.float32), (5, 1))
        self.action_space = spaces.Discrete(3)
        obs = {
            "wireless": spaces.Box(wlo, -wlo, dtype=np.float32),
            "wireless_valid": spaces.MultiBinary(5),
            "pose": spaces.Box(
                np.array([-big, -big, -np.pi], np.float32),
                np.array([big, big, np.pi], np.float32),
            ),
            "map": spaces.Box(0.0, 1.0, (2, h, w), np.float32),
            "ranges": spaces.Box(0.0, rmax, (n,), np.float32),
        }
        if self.config.target_detector:
            dmax = float(self.config.detector_range_m)
            obs["detection"] = spaces.Box(
                np.array([0, 0, -np.pi], np.float32), np.array([1, dmax, np.pi], np.float32)
            )
        self.observation_space = spaces.Dict(obs)
        self.sim: NavSim = self.sims[0]
        self.scene_index = 0
        self._geo = None

    def _obs(self) -> dict:
        sim = self.sim
        w = sim.wireless(np.array([0]))[0]
        valid = np.isfinite(w).all(axis=1)
        m = np.zeros((2, *self.map_shape), np.float32)
        h, wd = sim.lattice.shape
        m[0, :h, :wd] = sim.obstacle_prob(0)
        m[1, :h, :wd] = sim.explored[0]
        m[0, h:, :] = 0.5
        m[0, :, wd:] = 0.5
        out = {
            "wireless": np.clip(
                np.where(valid[:, None], w, 0.0),
                self.observation_space["wireless"].low,
                self.observation_space["wireless"].high,
            ).astype(np.float32),
            "wireless_valid": valid.astype(np.int8),
            "pose": sim.est_pose[0].astype(np.float32),
            "map": m,
            "ranges": sim.ranges[0].astype(np.float32),
        }
        if self.config.target_detector:
            d = np.zeros(3, np.float32)
            if sim.detected[0]:
                d[:] = (1.0, sim.detection[0, 0], sim.detection[0, 1])
            space = self.observation_space["detection"]
            out["detection"] = np.clip(d, space.low, space.high).astype(np.float32)
        return out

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

    def render(self):
        """(H, W, 3) uint8 top view: floorplan (grey walls), mapped obstacles (dark red), explored
        floor (light blue), the robot's true position (blue), its estimate (cyan) and the target
        (red), at the floorplan's resolution."""
        if self.render_mode is None:
            return None
        sim, sc = self.sim, self.sim.scene
        img = np.where(sc.free[..., None], 255, 150).astype(np.uint8).repeat(3, axis=2)
        # the estimated map, resampled onto the floorplan lattice
        rows, cols = np.indices(sc.shape)
        xy = sc.cell_to_world(rows, cols)
        r, c = sim.lattice.cell(xy)
        ok = sim.lattice.inside(r, c)
        lo = np.zeros(sc.shape, np.float32)
        ex = np.zeros(sc.shape, bool)
        lo[ok] = sim.logodds[0][r[ok], c[ok]]
        ex[ok] = sim.explored[0][r[ok], c[ok]]
        img[ex & sc.free] = (215, 232, 250)
        img[lo > 0] = (140, 20, 20)

        def dot(p, colour, radius_m=0.15):
            pr, pc = sc.world_to_cell(np.asarray(p)[:2])
            k = max(1, int(round(radius_m / sc.resolution_m)))
            r0, r1 = max(pr - k, 0), min(pr + k + 1, sc.shape[0])
            c0, c1 = max(pc - k, 0), min(pc + k + 1, sc.shape[1])
            if r0 < r1 and c0 < c1:
                img[r0:r1, c0:c1] = colour

        dot(sc.tx_position[sim.target[0], :2], (220, 30, 30), 0.2)
        dot(sim.est_pose[0, :2], (0, 200, 220), 0.1)
        dot(sim.true_pose[0, :2], (30, 60, 220), 0.12)
        return img
