"""``wdtgen build``: one floorplan -> one complete, reproducible Zarr store.

Steps per map:
1. floorplan -> scene, RX grid (15 cm), navigation grid (25 cm);
2. targets: explicit positions (validated on free floor) or auto targets relative to the start
   (:mod:`wdtgen.pipeline.targets`);
3. the store is created (or reopened to resume: same configuration, same static arrays);
   (after one link was computed as a preflight, so no setting fails only once the store
   exists);
4. work units (tx, rx block) run through :func:`wdtgen.pipeline.runner.run_units`: each traces
   its links, synthesises the beam-sweep measurement with per-link seeds from (run seed, map, tx,
   rx), extracts the top-5 paths and returns the store arrays;
5. the store is marked complete with counts, per-stage timings and the target report
   (:func:`wdtgen.pipeline.orchestrate.run_build` does steps 3-5).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import __version__
from ..antenna import load_device
from ..channel import link_seeds, synthesize
from ..errors import MapNotFoundError
from ..extract import estimate
from ..floorplan import Floorplan, free_region, load_floorplan, nav_grid, rx_grid
from ..scene import Scene, build_scene, scene_from_region
from ..store import (
    TIMING_PREFIX,
    StaticData,
    StoreLayout,
    check_unit_arrays,
    map_attrs,
    open_group,
    unit_arrays_for_layout,
)
from ..trace import Tracer
from .config import BuildConfig
from .orchestrate import BuildSummary, run_build
from .targets import Targets, auto_targets, explicit_targets
from .units import Unit

_TRACERS: dict[int, Tracer] = {}


@dataclass(frozen=True, eq=False)
class BuildCompute:
    """The picklable per-unit computation: trace -> channel -> extract -> store arrays."""

    scene: Scene
    rx_positions: np.ndarray
    tx_positions: np.ndarray
    config: BuildConfig
    layout: StoreLayout
    map_name: str
    token: int = field(default_factory=lambda: time.monotonic_ns())

    def _tracer(self) -> Tracer:
        tracer = _TRACERS.get(self.token)
        if tracer is None:  # one Embree scene per process and build
            _TRACERS.clear()
            tracer = _TRACERS[self.token] = Tracer(self.scene, self.config.trace)
        return tracer

    def preflight(self) -> None:
        """Run the whole computation for one link (TX 0, RX 0) and check its arrays against the
        layout, so that a setting that fails only at compute time (an unknown antenna device, a
        tracer or estimator limit) is reported before the store is created."""
        out = self(Unit(0, 0, 0, 1, self.map_name, self.config.seed))
        check_unit_arrays(self.layout, 1, out)

    def __call__(self, unit: Unit) -> dict[str, np.ndarray]:
        cfg = self.config
        t0 = time.perf_counter()
        paths = self._tracer().trace(self.tx_positions[unit.tx], self.rx_positions[unit.rx_slice])
        t1 = time.perf_counter()
        rx_dev, tx_dev = load_device(cfg.channel.rx_device), load_device(cfg.channel.tx_device)
        seeds = link_seeds(cfg.seed, self.map_name, unit.tx, np.arange(unit.rx_start, unit.rx_stop))
        meas = synthesize(paths, rx_dev, tx_dev, cfg.channel, seeds)
        t2 = time.perf_counter()
        est = estimate(meas, rx_dev, tx_dev, cfg.extract)
        t3 = time.perf_counter()
        out = unit_arrays_for_layout(paths, est, self.layout)
        out[TIMING_PREFIX + "trace"] = np.float64(t1 - t0)
        out[TIMING_PREFIX + "channel"] = np.float64(t2 - t1)
        out[TIMING_PREFIX + "extract"] = np.float64(t3 - t2)
        return out


def default_workers() -> int:
    """The default number of local worker processes: all cores (``os.cpu_count()``)."""
    import os

    return os.cpu_count() or 1


def prepare(floorplan: Floorplan, config: BuildConfig) -> tuple[Scene, object, object, Targets]:
    """Scene, RX grid, nav grid and targets of a map (steps 1-2)."""
    region = free_region(floorplan, config.scene.walls)
    scene = scene_from_region(region, config.scene, name=floorplan.name)
    rx = rx_grid(floorplan, config.rx, region=region)
    nav = nav_grid(floorplan, config.nav_resolution_m)
    if config.targets.mode == "explicit":
        targets = explicit_targets(floorplan, config.targets, rx)
    else:
        targets = auto_targets(floorplan, scene, rx, config.targets, config.trace)
    return scene, rx, nav, targets


def build_store(
    map_spec: str | Floorplan,
    out: str | Path,
    config: BuildConfig = BuildConfig(),
    maps_dir=None,
    workers: int | None = None,
    scheduler=None,
    overwrite: bool = False,
    progress: bool = True,
) -> BuildSummary:
    """Build (or resume) the store of one map at ``out`` (see the module docstring).

    ``workers``: local worker processes, default all cores (as ``wdtgen build``); the store is
    bitwise the same for any number. A complete store of the same configuration is left as it
    is (``summary.already_complete``).
    """
    if workers is None:
        workers = default_workers()
    t0 = time.perf_counter()
    floorplan = map_spec if isinstance(map_spec, Floorplan) else load_floorplan(map_spec, maps_dir)
    t1 = time.perf_counter()
    scene, rx, nav, targets = prepare(floorplan, config)
    t2 = time.perf_counter()
    layout = StoreLayout(
        n_tx=len(targets.positions),
        n_rx=len(rx),
        floor_shape=floorplan.shape,
        nav_shape=nav.free.shape,
        n_path=config.store.n_path,
        n_est=config.extract.n_paths,
        n_hop=config.trace.max_depth,
        rx_per_unit=config.store.rx_per_unit,
    )
    static = StaticData.from_stages(floorplan, rx, nav, targets.positions)
    attrs = {
        **map_attrs(floorplan, config.seed),
        "wdtgen_version": __version__,
        "targets": {**targets.report, "category": targets.category.tolist()},
        "scene": {"n_walls": scene.n_walls, "n_faces": scene.n_faces},
    }
    store_config = {"build": config.to_dict(), "map": floorplan.source or floorplan.name}
    compute = BuildCompute(scene, rx.positions, targets.positions, config, layout, floorplan.name)
    compute.preflight()  # a setting that fails at compute time fails here, before any store
    summary = run_build(
        out,
        layout,
        store_config,
        attrs,
        static,
        compute,
        workers=workers,
        scheduler=scheduler,
        overwrite=overwrite,
        progress=progress,
        timings_s={"floorplan": t1 - t0, "scene_grids_targets": t2 - t1},
    )
    # The target report's notes (e.g. a category filled from another) go to the caller too.
    summary.extra["target_notes"] = list(targets.report.get("notes", []))
    return summary


def retrace_link(store_path, tx: int, rx: int, maps_dir=None):
    """Re-trace one stored link from the store's own configuration (for path plots).

    The map is found from the store's ``map_source`` (a built-in name or a file path), else by
    ``map_name`` in ``maps_dir``. Returns the one-link :class:`~wdtgen.trace.Paths`.
    """
    group = open_group(store_path)
    attrs = group.attrs.asdict()
    config = BuildConfig.from_dict(attrs["config"]["build"])
    spec = attrs.get("map_source") or attrs["map_name"]
    try:
        floorplan = load_floorplan(spec, maps_dir)
    except MapNotFoundError:  # the file moved: look the name up instead
        floorplan = load_floorplan(attrs["map_name"], maps_dir)
    tx_pos = np.asarray(group["tx_position"][tx])
    rx_pos = np.asarray(group["rx_position"][rx : rx + 1])
    scene = build_scene(floorplan, config.scene)
    return Tracer(scene, config.trace).trace(tx_pos, rx_pos)
