"""Transmitter (navigation target) placement.

Auto targets, a deterministic choice relative to the agent's start:
1. start = ``targets.start_xy_m`` or, by default, the RX lattice point with the largest clearance
   from walls (first in row-major order on ties) — the most open spot of the map;
2. candidates = RX lattice points at least ``min_clearance_m`` from any wall and 1 m from the start;
3. the link state of every candidate as seen from the start is traced once (by reciprocity this is
   the state of a TX at the candidate seen by an RX at the start);
4. per category (LOS, first-order NLOS, higher-order NLOS, in that order) targets are picked by
   greedy farthest-point sampling from the start and the targets already chosen, so they spread
   over the map;
5. a category with too few candidates at ``min_clearance_m`` first takes candidates of its own
   category at a relaxed clearance (half of it, then ``RELAXED_CLEARANCE_M``: narrow corridors
   are where higher-order NLOS lives); only then is it filled from the nearest category (LOS <-
   first-order, first-order <- higher-order then LOS, higher-order <- first-order). Both are
   recorded in the target report's notes (the store's attributes, and the command line).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import distance_transform_edt

from ..errors import InputError
from ..floorplan import Floorplan, RxGrid
from ..scene import Scene
from ..trace import LOS, NLOS1, NLOS2, TraceConfig, trace
from .config import TargetsConfig

CATEGORY_NAMES = {LOS: "LOS", NLOS1: "first-order NLOS", NLOS2: "higher-order NLOS"}
#: Smallest wall clearance of a relaxed target candidate [m] (one 15 cm lattice step).
RELAXED_CLEARANCE_M = 0.15
FALLBACK = {LOS: (NLOS1, NLOS2), NLOS1: (NLOS2, LOS), NLOS2: (NLOS1, LOS)}


@dataclass(frozen=True, eq=False)
class Targets:
    """positions (T, 3) [m]; category (T,) int8 link state of each target seen from the start
    (-1 for explicit targets); start_xy_m (2,) [m]; report: what was asked and what was found."""

    positions: np.ndarray
    category: np.ndarray
    start_xy_m: np.ndarray
    report: dict


def clearance_m(floorplan: Floorplan, xy: np.ndarray) -> np.ndarray:
    """(N,) distance [m] from world points to the nearest non-free cell (0 off the floor)."""
    dist = distance_transform_edt(floorplan.free) * floorplan.resolution_m
    rows, cols = floorplan.world_to_cell(xy)
    ok = (rows >= 0) & (rows < floorplan.shape[0]) & (cols >= 0) & (cols < floorplan.shape[1])
    out = np.zeros(len(rows))
    out[ok] = dist[rows[ok], cols[ok]]
    return out


def default_start(floorplan: Floorplan, rx: RxGrid) -> np.ndarray:
    """(2,) [m]: the RX lattice point with the largest clearance (first on ties)."""
    c = clearance_m(floorplan, rx.positions[:, :2])
    return rx.positions[int(np.argmax(c)), :2].copy()


def check_on_free_floor(floorplan: Floorplan, positions: np.ndarray, what: str = "TX") -> None:
    """Raise :class:`InputError` naming the position and the nearest free cell if one is off."""
    positions = np.asarray(positions, dtype=np.float64).reshape(-1, positions.shape[-1])
    ok = floorplan.is_free(positions[:, :2])
    if ok.all():
        return
    i = int(np.argmin(ok))
    p = positions[i]
    rows, cols = np.nonzero(floorplan.free)
    free_xy = floorplan.cell_to_world(rows, cols)
    j = int(np.argmin(np.sum((free_xy - p[:2]) ** 2, axis=1)))
    raise InputError(
        f"{what} {i} at ({', '.join(f'{v:g}' for v in p)}) m is not on free floor of "
        f"{floorplan.name}; the nearest free cell is at "
        f"({free_xy[j, 0]:.2f}, {free_xy[j, 1]:.2f}) m"
    )


def _farthest_points(cand: np.ndarray, anchors: np.ndarray, k: int) -> list[int]:
    """Greedy maximin selection of ``k`` indices of ``cand (N, 2)`` away from ``anchors (M, 2)``."""
    picked: list[int] = []
    if k <= 0 or len(cand) == 0:
        return picked
    d = np.min(np.linalg.norm(cand[:, None, :] - anchors[None, :, :], axis=2), axis=1)
    for _ in range(min(k, len(cand))):
        i = int(np.argmax(d))  # first index on ties: deterministic
        picked.append(i)
        d = np.minimum(d, np.linalg.norm(cand - cand[i], axis=1))
        d[picked] = -1.0
    return picked


def auto_targets(
    floorplan: Floorplan, scene: Scene, rx: RxGrid, config: TargetsConfig, trace_config: TraceConfig
) -> Targets:
    """Targets chosen relative to the start (see the module docstring)."""
    start = (
        np.asarray(config.start_xy_m, float)
        if config.start_xy_m is not None
        else default_start(floorplan, rx)
    )
    check_on_free_floor(floorplan, start[None], "start")
    xy = rx.positions[:, :2]
    clear = clearance_m(floorplan, xy)
    floor_m = min(config.min_clearance_m, RELAXED_CLEARANCE_M)
    ok = (clear >= floor_m) & (np.linalg.norm(xy - start, axis=1) >= 1.0)
    cand = np.column_stack([xy[ok], np.full(ok.sum(), config.height_m)])
    cand_clear = clear[ok]
    start3 = np.array([start[0], start[1], config.height_m])
    cfg = dataclasses.replace(trace_config, max_paths=1)  # link states use all paths anyway
    states = trace(scene, start3, cand, cfg).link_state if len(cand) else np.zeros(0, np.int8)
    want = {LOS: config.n_los, NLOS1: config.n_nlos1, NLOS2: config.n_nlos2}
    levels = sorted({config.min_clearance_m, 0.5 * config.min_clearance_m, floor_m}, reverse=True)
    levels = [c for c in levels if c >= floor_m]
    pools = {s: np.flatnonzero((states == s) & (cand_clear >= levels[0])) for s in want}
    chosen: dict[int, list[int]] = {s: [] for s in want}
    used: set[int] = set()
    anchors = [start]
    notes = []

    def pick(s: int, pool: np.ndarray, need: int) -> list[int]:
        pool = np.array([i for i in pool if i not in used], dtype=np.int64)
        picks = _farthest_points(
            cand[pool, :2],
            np.array(anchors + [cand[i, :2] for c in chosen.values() for i in c]),
            need,
        )
        got = [int(pool[p]) for p in picks]
        chosen[s] += got
        used.update(got)
        return got

    for s in (LOS, NLOS1, NLOS2):
        pick(s, pools[s], want[s])
        for level in levels[1:]:  # the same category, closer to walls
            need = want[s] - len(chosen[s])
            if need <= 0:
                break
            got = pick(s, np.flatnonzero((states == s) & (cand_clear >= level)), need)
            if got:
                notes.append(
                    f"{len(got)} {CATEGORY_NAMES[s]} target(s) at a relaxed wall clearance of "
                    f"{level:g} m"
                )
        for src in FALLBACK[s]:
            need = want[s] - len(chosen[s])
            if need <= 0:
                break
            got = pick(s, np.flatnonzero((states == src) & (cand_clear >= floor_m)), need)
            if got:
                notes.append(
                    f"{len(got)} {CATEGORY_NAMES[s]} target(s) filled from {CATEGORY_NAMES[src]}"
                )
        if len(chosen[s]) < want[s]:
            notes.append(f"only {len(chosen[s])} of {want[s]} {CATEGORY_NAMES[s]} targets found")
    idx = [i for s in (LOS, NLOS1, NLOS2) for i in chosen[s]]
    if not idx:
        raise InputError(
            f"{floorplan.name}: no target candidates at least {floor_m} m "
            "from walls; "
            "lower targets.min_clearance_m or give --tx positions"
        )
    pools = {s: np.flatnonzero(states == s) for s in want}
    report = {
        "mode": "auto",
        "start_xy_m": [float(v) for v in start],
        "requested": {CATEGORY_NAMES[s]: want[s] for s in want},
        "available": {CATEGORY_NAMES[s]: int(len(pools[s])) for s in want},
        "notes": notes,
    }
    return Targets(
        positions=cand[idx], category=states[idx].astype(np.int8), start_xy_m=start, report=report
    )


def explicit_targets(floorplan: Floorplan, config: TargetsConfig, rx: RxGrid) -> Targets:
    pos = np.asarray(config.positions, dtype=np.float64).reshape(-1, 3)
    check_on_free_floor(floorplan, pos, "TX")
    start = (
        np.asarray(config.start_xy_m, float)
        if config.start_xy_m is not None
        else default_start(floorplan, rx)
    )
    return Targets(
        positions=pos,
        category=np.full(len(pos), -1, np.int8),
        start_xy_m=start,
        report={"mode": "explicit", "start_xy_m": [float(v) for v in start], "notes": []},
    )


def read_tx_csv(path) -> np.ndarray:
    """(T, 3) [m] from a CSV with columns x, y, z and an optional leading index column
    (the layout of the published ``Bowlus_tx_pos.csv``)."""
    import csv
    from pathlib import Path

    path = Path(path)
    try:
        rows = list(csv.reader(path.read_text().splitlines()))
    except OSError as exc:
        raise InputError(f"cannot read TX file {path}: {exc.strerror}") from None
    except UnicodeDecodeError as exc:
        raise InputError(
            f"{path} is not a text CSV file (byte {exc.start} is not UTF-8); expected a header "
            "x,y,z and one row of numbers [m] per TX"
        ) from None
    if not rows:
        raise InputError(f"{path}: empty TX file; expected a header x,y,z and one row per TX")
    header = [h.strip().lower() for h in rows[0]]
    try:
        cols = [header.index(c) for c in ("x", "y", "z")]
    except ValueError:
        raise InputError(f"{path}: header {rows[0]} lacks columns x, y, z") from None
    try:
        out = np.array([[float(r[c]) for c in cols] for r in rows[1:] if any(v.strip() for v in r)])
    except (ValueError, IndexError):
        raise InputError(f"{path}: every row needs numeric x, y, z values") from None
    if out.size == 0:
        raise InputError(f"{path}: no TX rows after the header")
    return out
