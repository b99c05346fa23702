"""The store-to-navigation contract: :class:`WirelessScene`, a frozen struct of plain arrays.

A scene is one map with its transmitters (targets) and the store's estimated paths at every
receiver-grid point. It is loaded from a store in exactly one place, :func:`load_scene` /
:meth:`WirelessScene.from_dataset`, with the schema's variable names:

* the start pose is the store's ``targets.start_xy_m`` attribute (the start the build chose the
  targets from), heading 0 rad (+x);
* each target's category is the store's ``targets.category`` (the link state seen from that
  start when the targets were chosen); explicit targets (category -1) take the link state of the
  stored field at the start; evaluation uses the study's three categories, a target in outage
  counting as higher-order NLOS (:func:`wdtgen.constants.category_of`);
* ``navigable_margin_m``: by how much the floorplan's free cells are already eroded for an agent
  (Habitat top-down maps mark the navigable area of an agent of radius 0.1 m; procedural and mesh
  floorplans mark the true floor, margin 0), so the robot's radius is not counted twice.

Tests build scenes from procedural floorplans with :func:`wdtgen.testing.navfield.geometric_scene`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from scipy.ndimage import distance_transform_edt

from ..constants import CATEGORY_NAMES, LOS, NLOS1, NLOS2, OUTAGE, category_of
from ..errors import ConfigError, StoreError
from ..lattice import Lattice

#: Store variables the navigation reads (checked for damage before an evaluation).
NAV_VARIABLES = (
    "tx_position",
    "rx_position",
    "rx_grid_index",
    "link_state",
    "est_snr_db",
    "est_aoa_az_deg",
    "est_aod_az_deg",
    "floor_map",
)

__all__ = [
    "CATEGORY_NAMES",
    "LOS",
    "NLOS1",
    "NLOS2",
    "OUTAGE",
    "WirelessScene",
    "load_scene",
    "test_field_scene",
]

#: Radius [m] of the agent the Habitat navigation meshes (and so the Gibson top-down maps' free
#: cells) are eroded for.
HABITAT_AGENT_RADIUS_M = 0.1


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
    category        (T,) int8 evaluation category of each target: 0 LOS, 1 NLOS1, 2 NLOS2
                    (outage counted as NLOS2); default: the link state at the start
    navigable_margin_m  erosion [m] the free mask already has for an agent (module docstring)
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
    category: np.ndarray | None = None
    navigable_margin_m: float = 0.0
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
        if not self.is_free(pose[:2]):
            raise StoreError(
                f"{self.name}: the start ({pose[0]:.2f}, {pose[1]:.2f}) m is not on free floor; "
                "rebuild the store with `wdtgen build --start X,Y` on a free cell"
            )
        if self.category is None:
            cat = category_of(ls[:, self.nearest_rx(pose[:2])])
        else:
            cat = np.asarray(self.category, np.int64).reshape(-1)
            if cat.shape != (T,):
                raise ConfigError(f"{self.name}: category has {cat.size} entries for {T} targets")
            cat = np.where(cat < 0, ls[:, self.nearest_rx(pose[:2])], cat)
        object.__setattr__(self, "category", category_of(cat).astype(np.int8))
        object.__setattr__(self, "navigable_margin_m", float(self.navigable_margin_m))

    # --- geometry -----------------------------------------------------------------------------
    @property
    def n_tx(self) -> int:
        return int(self.tx_position.shape[0])

    @property
    def shape(self) -> tuple[int, int]:
        return self.free.shape  # type: ignore[return-value]

    @cached_property
    def lattice(self) -> Lattice:
        """The floorplan lattice (world <-> cell)."""
        return Lattice(self.shape, self.resolution_m, self.origin_xy_m)

    def world_to_cell(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Nearest floorplan cell (rows, cols) int64 of world points ``xy (..., 2)`` [m]."""
        return self.lattice.cell(xy)

    def cell_to_world(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """(..., 2) world (x, y) [m] of cell centres."""
        return self.lattice.centre(rows, cols)

    def is_free(self, xy: np.ndarray) -> np.ndarray:
        """(...,) bool: points on free floor (False outside the grid)."""
        return self.lattice.lookup(self.free, xy, outside=False)

    def extent_xy_m(self) -> tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max) [m] of the grid's outer cell edges."""
        return self.lattice.extent_xy_m()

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

    def category_of(self, tx: int) -> int:
        """Evaluation category of target ``tx`` (0 LOS, 1 NLOS1, 2 NLOS2)."""
        return int(self.category[tx])

    # --- construction -------------------------------------------------------------------------
    @classmethod
    def from_dataset(cls, ds, name: str | None = None) -> WirelessScene:
        """From an ``xarray.Dataset`` of a wdtgen store (``wdtgen.store.open_dataset(path)``).

        Reads ``tx_position (tx, xyz)``, ``rx_position (rx, xyz)``, ``rx_grid_index (rx, 2)``,
        ``link_state (tx, rx)``, ``est_snr_db`` / ``est_aoa_az_deg`` / ``est_aod_az_deg``
        ``(tx, rx, est)``, ``floor_map`` with its ``resolution_m`` / ``origin_xy_m`` attributes,
        and the root attribute ``targets`` (``start_xy_m``, ``category``).
        """
        map_name = name or str(ds.attrs.get("map_name", "map"))
        missing = [v for v in NAV_VARIABLES if v not in ds.variables]
        if missing:
            raise StoreError(
                f"{map_name}: the store lacks the variables {missing} a navigation scene needs"
            )
        start_xy, category = targets_attrs(ds.attrs, map_name, int(ds.sizes["tx"]))
        fm = ds["floor_map"]
        try:
            res = float(fm.attrs["resolution_m"])
            origin = tuple(float(v) for v in fm.attrs["origin_xy_m"])
        except KeyError as exc:
            raise StoreError(
                f"{map_name}: floor_map lacks the attribute {exc}; not a wdtgen store?"
            ) from exc
        free = np.asarray(fm.values) == 1
        values = {v: np.asarray(ds[v].values) for v in NAV_VARIABLES if v != "floor_map"}
        if np.any(values["link_state"] < 0):
            raise StoreError(
                f"{map_name}: link_state holds -1 (links not computed yet): the store is "
                "incomplete; finish it with the same `wdtgen build` command"
            )
        source = str(ds.attrs.get("map_source", ""))
        margin = ds.attrs.get("navigable_margin_m")
        margin = navigable_margin_of(source) if margin is None else float(margin)
        return cls(
            name=map_name,
            free=free,
            resolution_m=res,
            origin_xy_m=origin,
            start_pose=np.array([start_xy[0], start_xy[1], 0.0]),
            category=category,
            navigable_margin_m=margin,
            source=source,
            **values,
        )


def targets_attrs(attrs, map_name: str, n_tx: int) -> tuple[np.ndarray, np.ndarray]:
    """(start_xy_m (2,), category (T,) int64, -1 unknown) from a store's ``targets`` attribute;
    :class:`StoreError` naming what is missing otherwise."""
    t = attrs.get("targets")
    if isinstance(t, str):  # JSON-encoded attributes (flat formats such as netCDF)
        import json

        t = json.loads(t)
    if not isinstance(t, dict) or "start_xy_m" not in t:
        raise StoreError(
            f"{map_name}: the store has no `targets` attribute with the start position "
            "(`targets.start_xy_m`) the navigation task starts from; rebuild it with a current "
            "`wdtgen build`"
        )
    start = np.asarray(t["start_xy_m"], np.float64).reshape(-1)
    if start.shape != (2,) or not np.all(np.isfinite(start)):
        raise StoreError(
            f"{map_name}: targets.start_xy_m must be (x, y) [m], got {t['start_xy_m']}"
        )
    cat = np.asarray(t.get("category", [-1] * n_tx), np.int64).reshape(-1)
    if cat.shape != (n_tx,):
        raise StoreError(
            f"{map_name}: targets.category has {cat.size} entries for {n_tx} transmitters"
        )
    return start, cat


def navigable_margin_of(source: str) -> float:
    """Erosion [m] of the free cells of a floorplan source: Habitat top-down maps
    (``*.glb_topdownmap.out`` and their ``.npy`` / ``.png`` forms) mark where an agent of radius
    :data:`HABITAT_AGENT_RADIUS_M` may stand; anything else (procedural houses, sliced meshes)
    marks the floor itself."""
    s = str(source).lower()
    if s.startswith("procedural:") or s.endswith((".glb", ".gltf", ".obj", ".ply")):
        return 0.0
    if "topdownmap" in s or s.endswith((".out", ".npy", ".png")):
        return HABITAT_AGENT_RADIUS_M
    return 0.0


def test_field_scene(test_scene, map_name: str, n_tx: int) -> WirelessScene:
    """``test_scene(map_name, n_tx=n_tx)``: the scene of a map on the geometric TEST field (not
    ray-traced data). The field is a test double (:func:`wdtgen.testing.navfield.geometric_scene`)
    that no stage imports; the caller passes it in, as the ``--test-field`` options of the CLI do.
    """
    if test_scene is None:
        raise ConfigError(
            "test_field needs the test double: pass test_scene="
            "wdtgen.testing.navfield.geometric_scene (the CLI's --test-field does)"
        )
    return test_scene(map_name, n_tx=n_tx)


def load_scene(path, name: str | None = None) -> WirelessScene:
    """The :class:`WirelessScene` of the store at ``path`` (``DIR/<map>.zarr``); the one loader
    of the navigation code. :class:`StoreError` (exit 2) when it is missing or unusable."""
    from pathlib import Path

    from ..store import open_dataset

    path = Path(path)
    if not path.exists():
        raise StoreError(
            f"no store at {path}; build it with `wdtgen build --map {path.stem} -o {path.parent}`"
        )
    return WirelessScene.from_dataset(open_dataset(path), name=name or path.stem)
