"""One map into one store, end to end around a compute function: create or resume, run the
units, finalise, summarise. The stage composition (what ``compute_fn`` does) lives elsewhere.

``run_build`` is what ``wdtgen build`` calls per map once it has the static data and a
compute function::

    summary = run_build(path, layout, config, attrs, static, compute_fn, workers=2)
    print(summary.format())
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from ..store import (
    StaticData,
    StoreLayout,
    create_store,
    is_complete_build,
    link_state_counts,
    mark_complete,
    open_dataset,
    read_attrs,
    store_size_bytes,
)
from ..store.lock import build_lock
from .runner import ComputeFn, RunReport, run_units
from .units import Unit, make_units


@dataclass(frozen=True)
class BuildSummary:
    """What one map's build did: links, counts, timings, size; ``already_complete`` when an
    identical finished store was found and nothing ran."""

    path: Path
    map_name: str
    links: int
    link_state_counts: dict
    stage_timings_s: dict
    size_bytes: int
    files: int
    report: RunReport | None = None
    already_complete: bool = False
    extra: dict = field(default_factory=dict)

    def format(self) -> str:
        total = max(1, sum(self.link_state_counts.values()))
        counts = ", ".join(
            f"{k} {v:,} ({100 * v / total:.1f}%)" for k, v in self.link_state_counts.items()
        )
        head = f"{self.map_name}: {self.links:,} links — {counts}"
        if self.already_complete:
            return f"{head}\n  already complete, nothing to do: {self.path}"
        r = self.report
        lines = [head]
        if r is not None:
            lines.append(
                f"  {r.units_run} units computed, {r.units_skipped} resumed, "
                f"{r.seconds:.1f} s ({r.links_per_s:,.0f} links/s)"
            )
        if self.stage_timings_s:
            lines.append(
                "  stages: " + ", ".join(f"{k} {v:.1f} s" for k, v in self.stage_timings_s.items())
            )
        lines.append(
            f"  store: {self.size_bytes / 1e6:.1f} MB in {self.files} files -> {self.path}"
        )
        return "\n".join(lines)


def run_build(
    path,
    layout: StoreLayout,
    config: Mapping,
    attrs: Mapping,
    static: StaticData,
    compute_fn: ComputeFn,
    units: Sequence[Unit] | None = None,
    workers: int = 1,
    scheduler=None,
    overwrite: bool = False,
    progress: bool = True,
    timings_s: Mapping[str, float] | None = None,
    extra_attrs: Mapping | None = None,
) -> BuildSummary:
    """Create (or resume) the store at ``path``, run the missing units, mark it complete.

    A complete store of the same configuration, seed and map is left untouched (the summary says
    ``already_complete``), so re-running a multi-map command after a failure only builds what is
    missing. A complete store of anything else needs ``overwrite`` (OutputError otherwise).
    ``timings_s`` (e.g. floorplan / scene seconds measured by the caller) are recorded with the
    per-stage seconds the units report.
    """
    path = Path(path)
    if not overwrite and is_complete_build(path, config, attrs):
        size, files = store_size_bytes(path)
        a = read_attrs(path)
        counts = a.get("link_state_counts") or link_state_counts(open_dataset(path).link_state)
        return BuildSummary(
            path=path,
            map_name=str(a.get("map_name")),
            links=layout.n_tx * layout.n_rx,
            link_state_counts=counts,
            stage_timings_s=dict(a.get("stage_timings_s") or {}),
            size_bytes=size,
            files=files,
            already_complete=True,
        )
    client = None
    if scheduler is not None:  # reachable before anything is written
        from .runner import connect_scheduler

        client = connect_scheduler(scheduler)
    try:
        with build_lock(path):
            t0 = time.perf_counter()
            create_store(path, layout, config, attrs, static, overwrite=overwrite)
            t_create = time.perf_counter() - t0
            if units is None:
                units = make_units(
                    layout.n_tx, layout.n_rx, layout.rx_per_unit, attrs["map_name"], attrs["seed"]
                )
            report = run_units(
                path, units, compute_fn, workers=workers, scheduler=client, progress=progress
            )
            return _finish(path, layout, attrs, report, timings_s, t_create, extra_attrs)
    finally:
        if client is not None and client is not scheduler:
            client.close()


def _finish(path, layout, attrs, report, timings_s, t_create, extra_attrs) -> BuildSummary:
    timings = {**dict(timings_s or {}), "store_create": t_create, **report.stage_seconds}
    timings["units_wall"] = report.seconds
    counts = mark_complete(path, timings, extra_attrs)
    size, files = store_size_bytes(path)
    return BuildSummary(
        path=path,
        map_name=str(attrs["map_name"]),
        links=layout.n_tx * layout.n_rx,
        link_state_counts=counts,
        stage_timings_s=timings,
        size_bytes=size,
        files=files,
        report=report,
    )
