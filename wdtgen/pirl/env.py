"""Training-time knowledge of a task from the digital twin: :class:`TaskGeometry` (the true
geodesic distance to each target, true link states along a path, the best-SNR direction nu and
seeded random starts), used by the rewards and never observed by the policy. PIRL trains in the
product's own global-step environment, :class:`wdtgen.nav.hierarchy.HierarchicalNav` (mapping,
planner, actuation and odometry noise, the sensors of evaluation): there is no second
environment.
"""

from __future__ import annotations

import numpy as np

from ..errors import ConfigError
from .features import strongest_aoa_deg, wireless_array
from .rewards import best_snr_direction


class TaskGeometry:
    """True geodesic distance to each target and the best-SNR direction, cached per target."""

    def __init__(
        self,
        scene,
        snr_range_m: float = 7.5,
        snr_step_deg: float = 10.0,
        snr_floor_db: float = -10.0,
    ):
        self.scene = scene
        self.snr_args = (snr_range_m, snr_step_deg, snr_floor_db)
        self._dist: dict[int, np.ndarray] = {}
        self._starts: dict[tuple[int, float], tuple[np.ndarray, np.ndarray]] = {}

    def distance_field(self, tx: int) -> np.ndarray:
        """(H, W) geodesic distance [m] to target ``tx`` on the true floorplan (inf unreachable)."""
        if tx not in self._dist:
            from ..nav.grid import geodesic_distance

            sc = self.scene
            r, c = sc.world_to_cell(sc.tx_position[tx, :2])
            goal = np.zeros(sc.shape, bool)
            H, W = sc.shape
            goal[int(np.clip(r, 0, H - 1)), int(np.clip(c, 0, W - 1))] = True
            if not (sc.free & goal).any():  # target on a wall cell: nearest free cell
                rr, cc = np.nonzero(sc.free)
                k = np.argmin((rr - r) ** 2 + (cc - c) ** 2)
                goal[:] = False
                goal[rr[k], cc[k]] = True
            self._dist[tx] = geodesic_distance(sc.free, goal, sc.resolution_m)
        return self._dist[tx]

    def distance(self, tx: int, xy) -> np.ndarray:
        """(...,) geodesic distance [m] from world points ``xy (..., 2)`` to target ``tx``."""
        d = self.distance_field(tx)
        r, c = self.scene.world_to_cell(np.asarray(xy, np.float64))
        H, W = d.shape
        return d[np.clip(r, 0, H - 1), np.clip(c, 0, W - 1)]

    def link_states(self, tx: int, xy) -> np.ndarray:
        """(...,) true link state at the RX points nearest ``xy (..., 2)``."""
        return self.scene.link_state[tx, self.scene.nearest_rx(np.asarray(xy, np.float64))]

    def start_cells(self, tx: int, radius_m: float) -> tuple[np.ndarray, np.ndarray]:
        """(rows, cols) of the random-start cells of target ``tx``: free, with ``radius_m``
        clearance (the robot's required clearance plus a margin), the target reachable and more
        than 1 m away (geodesic)."""
        key = (int(tx), float(radius_m))
        if key not in self._starts:
            sc = self.scene
            d = self.distance_field(tx)
            ok = sc.free & (sc.clearance_m >= radius_m) & np.isfinite(d) & (d > 1.0)
            if not ok.any():
                raise ConfigError(f"{sc.name}: no free start cell reaches target {tx}")
            self._starts[key] = np.nonzero(ok)
        return self._starts[key]

    def random_start(self, tx: int, seed: int, radius_m: float) -> np.ndarray:
        """(3,) start pose (x [m], y [m], heading [rad]) drawn from ``seed`` among
        :meth:`start_cells`."""
        rng = np.random.default_rng(np.random.SeedSequence([int(seed) % 2**63, 0x57A2]))
        rows, cols = self.start_cells(tx, radius_m)
        k = int(rng.integers(rows.size))
        xy = self.scene.cell_to_world(rows[k], cols[k]).astype(np.float64)
        return np.array([xy[0], xy[1], rng.uniform(-np.pi, np.pi)])

    def nu(self, tx: int, xy) -> float:
        """Best-SNR direction [rad] at ``xy (2,)``."""
        r, s, f = self.snr_args
        return float(best_snr_direction(self.scene, tx, np.asarray(xy)[None], r, s, f)[0][0])


def observation_aoa_rad(observation) -> float:
    """Strongest estimated AoA [rad] of an observation (NaN when no path)."""
    return float(np.radians(strongest_aoa_deg(wireless_array(observation))))
