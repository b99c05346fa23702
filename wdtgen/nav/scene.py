"""The navigation input contract: :class:`WirelessScene`, a frozen struct of plain arrays.

A scene is one map with its transmitters (targets) and the store's estimated paths at every
receiver-grid point. :meth:`WirelessScene.from_dataset` builds it from a wdtgen Zarr store opened by
:func:`wdtgen.store.open_dataset`, using exactly the schema's variable names; tests build scenes
from procedural floorplans with :func:`wdtgen.nav.testfield.geometric_scene`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from scipy.ndimage import distance_transform_edt

from ..errors import ConfigError, StoreError

#: Link-state codes of the store (``wdtgen.store.schema.LINK_STATE_CODES``).
LOS, NLOS1, NLOS2, OUTAGE = 0, 1, 2, 3
CATEGORY_NAMES = {LOS: "LOS", NLOS1: "NLOS1", NLOS2: "NLOS2", OUTAGE: "outage"}


@dataclass(frozen=True, eq=False)
class WirelessScene:
    """One map, its targets and the wireless field seen by the robot.

    name            map name
    free            (H, W) bool free floor of the native floorplan grid
    resolution_m    floorplan cell size [m]
    origin_xy_m     world (x, y) [m] of the centre of cell (0, 0); cell (r, c) is at
                    x = ox + c * res, y = oy - r * res
    rx_position     (R, 3) float64 receiver-grid points [m]
    rx_grid_index   (R, 2) int32 (row, col) on the world-anchored RX lattice
    tx_position     (T, 3) float64 transmitter (target) positions [m]
    est_snr_db      (T, R, 5) float32 SNR of the estimated paths [dB], NaN invalid
    est_aoa_az_deg  (T, R, 5) float32 azimuth of arrival, world frame [deg], NaN invalid
    est_aod_az_deg  (T, R, 5) float32 azimuth of departure, world frame [deg], NaN invalid
    link_state      (T, R) int8 true link state (0 LOS, 1 NLOS1, 2 NLOS2, 3 outage); used only for
                    the target category and for training the link-state classifier, never observed
    start_pose      (3,) float64 (x [m], y [m], heading [rad]) fixed start of every episode
    """

    name: str
    free: np.ndarray
    resolution_m: float
    origin_xy_m: tuple[float, float]
    rx_position: np.ndarray
    rx_grid_index: np.ndarray
    tx_position: np.ndarray
    est_snr_db: np.ndarray
    est_aoa_az_deg: np.ndarray
    est_aod_az_deg: np.ndarray
    link_state: np.ndarray
    start_pose: np.ndarray
    source: str = ""
    metadata: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        free = np.ascontiguousarray(self.free, dtype=bool)
        if free.ndim != 2 or not free.any():
            raise ConfigError(f"{self.name}: the free mask must be a 2D grid with a free cell")
        object.__setattr__(self, "free", free)
        object.__setattr__(self, "resolution_m", float(self.resolution_m))
        object.__setattr__(self, "origin_xy_m", tuple(float(v) for v in self.origin_xy_m))
        rx = np.asarray(self.rx_position, np.float64).reshape(-1, 3)
        tx = np.asarray(self.tx_position, np.float64).reshape(-1, 3)
        T, R = len(tx), len(rx)
        if R == 0 or T == 0:
            raise ConfigError(
                f"{self.name}: a scene needs receivers and transmitters, got {R}, {T}"
            )
        object.__setattr__(self, "rx_position", rx)
        object.__setattr__(self, "tx_position", tx)
        object.__setattr__(self, "rx_grid_index", np.asarray(self.rx_grid_index, np.int32))
        for name in ("est_snr_db", "est_aoa_az_deg", "est_aod_az_deg"):
            arr = np.asarray(getattr(self, name), np.float32)
            if arr.ndim != 3 or arr.shape[:2] != (T, R):
                raise ConfigError(
                    f"{self.name}: {name} has shape {arr.shape}, expected ({T}, {R}, E)"
                )
            object.__setattr__(self, name, arr)
        ls = np.asarray(self.link_state, np.int8)
        if ls.shape != (T, R):
            raise ConfigError(f"{self.name}: link_state has shape {ls.shape}, expected ({T}, {R})")
        object.__setattr__(self, "link_state", ls)
        pose = np.asarray(self.start_pose, np.float64).reshape(3)
        object.__setattr__(self, "start_pose", pose)

    # --- geometry -----------------------------------------------------------------------------
    @property
    def n_tx(self) -> int:
        return int(self.tx_position.shape[0])

    @property
    def shape(self) -> tuple[int, int]:
        return self.free.shape  # type: ignore[return-value]

    def world_to_cell(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Nearest floorplan cell (rows, cols) int64 of world points ``xy (..., 2)`` [m]."""
        xy = np.asarray(xy, np.float64)
        cols = np.rint((xy[..., 0] - self.origin_xy_m[0]) / self.resolution_m).astype(np.int64)
        rows = np.rint((self.origin_xy_m[1] - xy[..., 1]) / self.resolution_m).astype(np.int64)
        return rows, cols

    def cell_to_world(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """(..., 2) world (x, y) [m] of cell centres."""
        x = self.origin_xy_m[0] + np.asarray(cols, np.float64) * self.resolution_m
        y = self.origin_xy_m[1] - np.asarray(rows, np.float64) * self.resolution_m
        return np.stack([x, y], axis=-1)

    def is_free(self, xy: np.ndarray) -> np.ndarray:
        """(...,) bool: points on free floor (False outside the grid)."""
        r, c = self.world_to_cell(xy)
        H, W = self.shape
        inside = (r >= 0) & (r < H) & (c >= 0) & (c < W)
        out = np.zeros(r.shape, bool)
        out[inside] = self.free[r[inside], c[inside]]
        return out

    def extent_xy_m(self) -> tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max) [m] of the grid's outer cell edges."""
        h = 0.5 * self.resolution_m
        x0, y1 = self.origin_xy_m[0] - h, self.origin_xy_m[1] + h
        H, W = self.shape
        return (x0, x0 + W * self.resolution_m, y1 - H * self.resolution_m, y1)

    @cached_property
    def clearance_m(self) -> np.ndarray:
        """(H, W) float64 distance [m] from each cell centre to the nearest non-free cell centre
        (cells outside the grid count as non-free)."""
        padded = np.pad(self.free, 1, constant_values=False)
        return distance_transform_edt(padded)[1:-1, 1:-1] * self.resolution_m

    # --- wireless lookup ----------------------------------------------------------------------
    @cached_property
    def rx_spacing_m(self) -> float:
        """Pitch [m] of the RX lattice, from positions and lattice indices."""
        idx = self.rx_grid_index.astype(np.float64)
        col_ok = idx[:, 1] != 0
        row_ok = idx[:, 0] != 0
        est = np.concatenate(
            [
                self.rx_position[col_ok, 0] / idx[col_ok, 1],
                -self.rx_position[row_ok, 1] / idx[row_ok, 0],
            ]
        )
        if est.size == 0:
            return 0.15
        return float(np.median(est))

    @cached_property
    def _rx_table(self) -> tuple[np.ndarray, int, int]:
        """(table, row0, col0): nearest receiver of every lattice point of the bounding box."""
        idx = self.rx_grid_index.astype(np.int64)
        r0, c0 = idx.min(axis=0)
        r1, c1 = idx.max(axis=0)
        occ = np.full((r1 - r0 + 1, c1 - c0 + 1), -1, np.int64)
        occ[idx[:, 0] - r0, idx[:, 1] - c0] = np.arange(len(idx))
        _, (ir, ic) = distance_transform_edt(occ < 0, return_indices=True)
        return occ[ir, ic], int(r0), int(c0)

    def nearest_rx(self, xy: np.ndarray) -> np.ndarray:
        """(...,) int64 index of the receiver-grid point nearest to world points ``xy (..., 2)``."""
        table, r0, c0 = self._rx_table
        s = self.rx_spacing_m
        xy = np.asarray(xy, np.float64)
        r = np.clip(np.rint(-xy[..., 1] / s).astype(np.int64) - r0, 0, table.shape[0] - 1)
        c = np.clip(np.rint(xy[..., 0] / s).astype(np.int64) - c0, 0, table.shape[1] - 1)
        return table[r, c]

    def wireless(self, tx: np.ndarray, xy: np.ndarray) -> np.ndarray:
        """(..., 5, 3) float32 W(p): (SNR [dB], AoA [deg], AoD [deg]) of the estimated paths of
        transmitter ``tx (...)`` at the RX point nearest ``xy (..., 2)``; NaN where invalid."""
        rx = self.nearest_rx(xy)
        tx = np.asarray(tx, np.int64)
        return np.stack(
            [self.est_snr_db[tx, rx], self.est_aoa_az_deg[tx, rx], self.est_aod_az_deg[tx, rx]],
            axis=-1,
        )

    def category(self, tx: int) -> int:
        """Link state of target ``tx`` seen from the start position (the target category)."""
        return int(self.link_state[tx, self.nearest_rx(self.start_pose[:2])])

    # --- construction -------------------------------------------------------------------------
    @classmethod
    def from_dataset(cls, ds, start_pose: np.ndarray | None = None, name: str | None = None):
        """From an ``xarray.Dataset`` of a wdtgen store (``wdtgen.store.open_dataset(path)``).

        Reads ``tx_position (tx, xyz)``, ``rx_position (rx, xyz)``, ``rx_grid_index (rx, 2)``,
        ``link_state (tx, rx)``, ``est_snr_db`` / ``est_aoa_az_deg`` / ``est_aod_az_deg``
        ``(tx, rx, est)`` and ``floor_map`` with its ``resolution_m`` / ``origin_xy_m`` attributes.
        ``start_pose`` defaults to :func:`default_start_pose` of the floorplan.
        """
        need = (
            "tx_position",
            "rx_position",
            "rx_grid_index",
            "link_state",
            "est_snr_db",
            "est_aoa_az_deg",
            "est_aod_az_deg",
            "floor_map",
        )
        missing = [v for v in need if v not in ds.variables]
        if missing:
            raise StoreError(f"the dataset lacks the variables {missing} a navigation scene needs")
        fm = ds["floor_map"]
        try:
            res = float(fm.attrs["resolution_m"])
            origin = tuple(float(v) for v in fm.attrs["origin_xy_m"])
        except KeyError as exc:
            raise StoreError(f"floor_map lacks the attribute {exc}; not a wdtgen store?") from exc
        free = np.asarray(fm.values) == 1
        values = {v: np.asarray(ds[v].values) for v in need if v != "floor_map"}
        if np.any(values["link_state"] < 0):
            raise StoreError(
                "link_state holds -1 (links not computed yet): the store is incomplete"
            )
        if start_pose is None:
            start_pose = default_start_pose(free, res, origin)
        map_name = name or str(ds.attrs.get("map_name", "map"))
        return cls(
            name=map_name,
            free=free,
            resolution_m=res,
            origin_xy_m=origin,
            start_pose=start_pose,
            source=str(ds.attrs.get("map_source", "")),
            **values,
        )


def default_start_pose(
    free: np.ndarray, resolution_m: float, origin_xy_m: tuple[float, float]
) -> np.ndarray:
    """The fixed start pose of a map: the free cell farthest from any obstacle (the first in
    row-major order on ties), heading 0 rad (+x). (3,) float64 (x [m], y [m], heading [rad])."""
    padded = np.pad(np.asarray(free, bool), 1, constant_values=False)
    edt = distance_transform_edt(padded)[1:-1, 1:-1]
    r, c = np.unravel_index(int(np.argmax(edt)), edt.shape)
    return np.array([origin_xy_m[0] + c * resolution_m, origin_xy_m[1] - r * resolution_m, 0.0])
