"""TEST DATA, not product data: a geometric stand-in for a store's wireless field.

For tests, benchmarks and demos without a built store, :func:`geometric_scene` puts transmitters on
a procedural floorplan and derives a physically plausible field from geometry alone:

1. LOS: the segment RX -> TX is unobstructed on the floorplan.
2. First-order NLOS: the RX sees a *corner point* s of the TX's visibility region (a TX-visible
   free cell bordering TX-shadowed floor), the stand-in for one reflection / diffraction.
3. Higher-order NLOS: neither; outage beyond ``outage_m`` of geodesic distance (or disconnected).
4. Strongest path: AoA = direction to the TX (LOS), to the best corner point (first order), or the
   direction of steepest descent of the fast-marching geodesic distance to the TX (higher order);
   AoD likewise from the TX; SNR falls with the geodesic distance and the order. Four weaker
   paths with random angles follow; all values get seeded noise. Invalid paths are NaN.

Nothing here comes from ray tracing; stores built by ``wdtgen build`` replace it.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from ..floorplan import load_floorplan, rx_grid
from ..nav.grid import cells, geodesic_distance, line_of_sight
from ..nav.scene import LOS, NLOS1, NLOS2, OUTAGE, WirelessScene


def _wrap_deg(a: np.ndarray) -> np.ndarray:
    return (np.asarray(a) + 180.0) % 360.0 - 180.0


def _azimuth_deg(frm: np.ndarray, to: np.ndarray) -> np.ndarray:
    d = np.asarray(to) - np.asarray(frm)
    return np.degrees(np.arctan2(d[..., 1], d[..., 0]))


def corner_points(free, res, origin, tx_xy: np.ndarray, max_points: int = 32) -> np.ndarray:
    """(S, 2) world points [m]: TX-visible free cells (10 cm sub-lattice) next to shadowed floor."""
    from scipy.ndimage import binary_dilation

    sub = 2
    rr, cc = np.nonzero(free[::sub, ::sub])
    rr, cc = rr * sub, cc * sub
    xy = np.stack([origin[0] + cc * res, origin[1] - rr * res], axis=1)
    vis = line_of_sight(free, res, origin, tx_xy[None, :], xy, step_m=res)
    grid_vis = np.zeros(free[::sub, ::sub].shape, bool)
    grid_shadow = np.zeros_like(grid_vis)
    grid_vis[rr // sub, cc // sub] = vis
    grid_shadow[rr // sub, cc // sub] = ~vis
    edge = grid_vis & binary_dilation(grid_shadow, np.ones((3, 3), bool))
    er, ec = np.nonzero(edge)
    pts = np.stack([origin[0] + ec * sub * res, origin[1] - er * sub * res], axis=1)
    if len(pts) > max_points:
        pts = pts[np.linspace(0, len(pts) - 1, max_points).round().astype(int)]
    return pts


def geometric_field(
    free: np.ndarray,
    res: float,
    origin: tuple[float, float],
    rx_xy: np.ndarray,
    tx_xy: np.ndarray,
    seed: int = 0,
    outage_m: float = 40.0,
    n_est: int = 5,
) -> dict[str, np.ndarray]:
    """The test field for transmitters ``tx_xy (T, 2)`` at receivers ``rx_xy (R, 2)`` [m].

    Returns link_state (T, R) int8 and est_snr_db / est_aoa_az_deg / est_aod_az_deg (T, R, 5)
    float32 (NaN invalid), following the module docstring.
    """
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0x7E57]))
    T, R = len(tx_xy), len(rx_xy)
    ls = np.empty((T, R), np.int8)
    snr = np.full((T, R, n_est), np.nan, np.float32)
    aoa = np.full_like(snr, np.nan)
    aod = np.full_like(snr, np.nan)
    ring = 0.15 * np.stack(
        [
            np.cos(np.linspace(0, 2 * np.pi, 24, endpoint=False)),
            np.sin(np.linspace(0, 2 * np.pi, 24, endpoint=False)),
        ],
        axis=1,
    )
    for t, txy in enumerate(tx_xy):
        r0, c0 = cells(txy, res, origin)
        goal = np.zeros(free.shape, bool)
        goal[int(r0), int(c0)] = True
        dist = geodesic_distance(free, goal, res)
        rows, cols = cells(rx_xy, res, origin)
        dgeo = dist[rows, cols]
        los = line_of_sight(free, res, origin, txy[None, :], rx_xy, step_m=res)
        corners = corner_points(free, res, origin, txy)
        first = np.zeros(R, bool)
        best_len = np.full(R, np.inf)
        best_pt = np.zeros((R, 2))
        nlos = np.flatnonzero(~los)
        for s in corners:
            seen = line_of_sight(free, res, origin, s[None, :], rx_xy[nlos], step_m=1.5 * res)
            length = np.hypot(*(rx_xy[nlos] - s).T) + np.hypot(*(s - txy))
            better = seen & (length < best_len[nlos])
            best_len[nlos[better]], best_pt[nlos[better]] = length[better], s
            first[nlos[seen]] = True
        state = np.where(los, LOS, np.where(first, NLOS1, NLOS2)).astype(np.int8)
        state[~np.isfinite(dgeo) | (dgeo > outage_m)] = OUTAGE
        ls[t] = state
        # strongest path direction
        a0 = _azimuth_deg(rx_xy, txy[None, :])
        d0 = _azimuth_deg(txy[None, :], rx_xy)
        a0 = np.where(state == NLOS1, _azimuth_deg(rx_xy, best_pt), a0)
        d0 = np.where(state == NLOS1, _azimuth_deg(txy[None, :], best_pt), d0)
        hi = state == NLOS2
        if hi.any():
            pts = rx_xy[hi, None, :] + ring[None, :, :]
            pr, pc = cells(pts, res, origin)
            pr, pc = np.clip(pr, 0, free.shape[0] - 1), np.clip(pc, 0, free.shape[1] - 1)
            k = np.argmin(dist[pr, pc], axis=1)
            a0[hi] = np.degrees(np.arctan2(ring[k, 1], ring[k, 0]))
            # departure toward the corner point closest to the straight line
            if len(corners):
                via = np.hypot(*(rx_xy[hi, None, :] - corners[None]).transpose(2, 0, 1))
                via = via + np.hypot(*(corners - txy).T)[None, :]
                d0[hi] = _azimuth_deg(txy[None, :], corners[np.argmin(via, axis=1)])
        order = np.minimum(state, 2).astype(np.float64)
        d = np.where(np.isfinite(dgeo), np.maximum(dgeo, 0.5), outage_m)
        s0 = 40.0 - 20.0 * np.log10(d) - 7.0 * order + rng.normal(0, 1.0, R)
        n_valid = np.where(state == LOS, 5, np.where(state == NLOS1, 4, 3))
        n_valid = np.minimum(n_valid, rng.integers(1, 6, R) + 1)
        n_valid[state == OUTAGE] = 0
        drops = np.sort(rng.uniform(2.0, 18.0, (R, n_est - 1)), axis=1)
        s = np.concatenate([s0[:, None], s0[:, None] - drops], axis=1)
        a = np.concatenate([a0[:, None], rng.uniform(-180, 180, (R, n_est - 1))], axis=1)
        dd = np.concatenate([d0[:, None], rng.uniform(-180, 180, (R, n_est - 1))], axis=1)
        a[:, 0] += rng.normal(0, 3.0, R)
        dd[:, 0] += rng.normal(0, 3.0, R)
        valid = np.arange(n_est)[None, :] < n_valid[:, None]
        snr[t] = np.where(valid, s, np.nan)
        aoa[t] = np.where(valid, _wrap_deg(a), np.nan)
        aod[t] = np.where(valid, _wrap_deg(dd), np.nan)
    return {"link_state": ls, "est_snr_db": snr, "est_aoa_az_deg": aoa, "est_aod_az_deg": aod}


def pick_targets(
    free,
    res,
    origin,
    start_xy,
    n_tx: int,
    seed: int = 0,
    min_clear_m: float = 0.35,
    min_dist_m: float = 2.0,
) -> np.ndarray:
    """(n_tx, 2) seeded target positions [m] on free floor with clearance >= ``min_clear_m``,
    at least ``min_dist_m`` from the start and from each other (relaxed if the map is small)."""
    from scipy.ndimage import distance_transform_edt

    clear = distance_transform_edt(np.pad(free, 1))[1:-1, 1:-1] * res
    rr, cc = np.nonzero(clear >= min_clear_m)
    xy = np.stack([origin[0] + cc * res, origin[1] - rr * res], axis=1)
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0x7A26]))
    order = rng.permutation(len(xy))
    chosen: list[np.ndarray] = []
    for gap in (min_dist_m, 0.5 * min_dist_m, 0.0):
        for i in order:
            p = xy[i]
            if np.hypot(*(p - start_xy)) < min_dist_m:
                continue
            if all(np.hypot(*(p - q)) >= gap for q in chosen):
                chosen.append(p)
            if len(chosen) == n_tx:
                return np.array(chosen)
    return np.array(chosen)


@lru_cache(maxsize=32)
def geometric_scene(map_name: str = "synth-A", n_tx: int = 10, seed: int = 0) -> WirelessScene:
    """A :class:`WirelessScene` of a built-in (procedural) or file floorplan with the geometric
    TEST field of this module and ``n_tx`` seeded targets (TX height 1.5 m). Cached: treat the
    returned scene as read-only."""
    fp, rx, start, tx_xy = _floorplan_targets(map_name, n_tx, seed)
    free, res, origin = fp.free, fp.resolution_m, fp.origin_xy_m
    field = geometric_field(free, res, origin, rx.positions[:, :2], tx_xy, seed)
    return _scene(fp, rx, start, tx_xy, "test-field", seed, field)


def _floorplan_targets(map_name: str, n_tx: int, seed: int):
    """(floorplan, RX grid, start pose (3,), target positions (n, 2) [m]) of a map: the build's
    start rule (the most open RX point) and ``n_tx`` seeded targets."""
    fp = load_floorplan(map_name)
    rx = rx_grid(fp)
    from ..pipeline.targets import default_start

    start = np.array([*default_start(fp, rx), 0.0])
    tx_xy = pick_targets(fp.free, fp.resolution_m, fp.origin_xy_m, start[:2], n_tx, seed)
    return fp, rx, start, tx_xy


def _scene(fp, rx, start, tx_xy, kind: str, seed: int, field: dict) -> WirelessScene:
    """The TEST scene of a floorplan with targets ``tx_xy`` at 1.5 m and the per-link ``field``
    arrays; ``kind`` names the double in the scene's source."""
    return WirelessScene(
        name=fp.name,
        free=fp.free,
        resolution_m=fp.resolution_m,
        origin_xy_m=fp.origin_xy_m,
        rx_position=rx.positions,
        rx_grid_index=rx.index,
        tx_position=np.hstack([tx_xy, np.full((len(tx_xy), 1), 1.5)]),
        start_pose=start,
        navigable_margin_m=_margin(fp.source),
        source=f"{kind}:{fp.source}",
        metadata={"test_data": True, "seed": seed},
        **field,
    )


# --- a walled room with an analytic field -----------------------------------------------------
# TEST DATA: a walled rectangular room (optionally with an interior wall segment) whose field is
# analytic: every RX point sees each target in line of sight, the strongest path arrives from the
# target's direction with free-space SNR ``snr0_db - 20 log10(d)``; one path, the others missing
# (NaN). ``link_state`` is LOS (0) unless ``link_state_fn`` overrides it and ``snr_fn`` may
# replace the SNR field.
def room_scene(
    size_m: tuple[float, float] = (6.0, 6.0),
    targets_xy=((5.0, 3.0),),
    start_xy=(1.0, 3.0),
    resolution_m: float = 0.05,
    rx_pitch_m: float = 0.15,
    snr0_db: float = 40.0,
    snr_fn=None,
    link_state_fn=None,
    wall: tuple[tuple[float, float], tuple[float, float]] | None = None,
    name: str = "test-room",
):
    """A :class:`~wdtgen.nav.scene.WirelessScene` of a ``size_m`` (x, y) room [m] with its lower
    left corner at the origin. ``snr_fn(tx, xy (R, 2)) -> (R,)`` and ``link_state_fn(tx, xy) ->
    (R,)`` override the analytic field; ``wall`` ((x0, y0), (x1, y1)) blocks a segment."""
    W = int(round(size_m[0] / resolution_m)) + 1
    H = int(round(size_m[1] / resolution_m)) + 1
    free = np.ones((H, W), bool)
    free[[0, -1], :] = False
    free[:, [0, -1]] = False
    origin = (0.0, float(size_m[1]))
    if wall is not None:
        (x0, y0), (x1, y1) = wall
        t = np.linspace(0, 1, 4 * int(np.hypot(x1 - x0, y1 - y0) / resolution_m) + 2)
        cc = np.rint((x0 + t * (x1 - x0)) / resolution_m).astype(int)
        rr = np.rint((origin[1] - (y0 + t * (y1 - y0))) / resolution_m).astype(int)
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                free[np.clip(rr + dr, 0, H - 1), np.clip(cc + dc, 0, W - 1)] = False
    cols = np.arange(1, int(size_m[0] / rx_pitch_m))
    rows = -np.arange(1, int(size_m[1] / rx_pitch_m))  # y = -row * pitch > 0
    gc, gr = np.meshgrid(cols, rows)
    xy = np.stack([gc.ravel() * rx_pitch_m, -gr.ravel() * rx_pitch_m], axis=1)
    cell_r, cell_c = cells(xy, resolution_m, origin)
    keep = free[cell_r, cell_c]
    xy, gr, gc = xy[keep], gr.ravel()[keep], gc.ravel()[keep]
    tx = np.asarray(targets_xy, np.float64).reshape(-1, 2)
    T, R = len(tx), len(xy)
    snr = np.full((T, R, 5), np.nan, np.float32)
    aoa = np.full_like(snr, np.nan)
    aod = np.full_like(snr, np.nan)
    ls = np.zeros((T, R), np.int8)
    for t in range(T):
        d = tx[t] - xy
        dist = np.maximum(np.hypot(d[:, 0], d[:, 1]), 0.1)
        snr[t, :, 0] = snr0_db - 20 * np.log10(dist) if snr_fn is None else snr_fn(t, xy)
        aoa[t, :, 0] = np.degrees(np.arctan2(d[:, 1], d[:, 0]))
        aod[t, :, 0] = np.degrees(np.arctan2(-d[:, 1], -d[:, 0]))
        if link_state_fn is not None:
            ls[t] = link_state_fn(t, xy)
    return WirelessScene(
        name=name,
        free=free,
        resolution_m=resolution_m,
        origin_xy_m=origin,
        rx_position=np.hstack([xy, np.full((R, 1), 1.0)]),
        rx_grid_index=np.stack([gr, gc], axis=1).astype(np.int32),
        tx_position=np.hstack([tx, np.full((T, 1), 1.5)]),
        est_snr_db=snr,
        est_aoa_az_deg=aoa,
        est_aod_az_deg=aod,
        link_state=ls,
        start_pose=np.array([start_xy[0], start_xy[1], 0.0]),
        metadata={"test_data": True},
    )


@lru_cache(maxsize=8)
def geometry_only_scene(map_name: str = "synth-A", n_tx: int = 10, seed: int = 0) -> WirelessScene:
    """TEST DATA for tests of the navigation stack alone (the diagnostic ``heading-oracle``): a
    floorplan with ``n_tx`` seeded targets and no wireless field (every path missing); the link
    state is LOS where the segment RX -> TX is unobstructed, else higher-order NLOS. A hundred
    times cheaper than :func:`geometric_scene` on a Gibson map."""
    fp, rx, start, tx_xy = _floorplan_targets(map_name, n_tx, seed)
    free, res, origin = fp.free, fp.resolution_m, fp.origin_xy_m
    T, R = len(tx_xy), len(rx.positions)
    ls = np.full((T, R), NLOS2, np.int8)
    for t in range(T):
        los = line_of_sight(free, res, origin, tx_xy[t][None], rx.positions[:, :2], step_m=res)
        ls[t, los] = LOS
    nan = np.full((T, R, 5), np.nan, np.float32)
    field = {
        "est_snr_db": nan,
        "est_aoa_az_deg": nan.copy(),
        "est_aod_az_deg": nan.copy(),
        "link_state": ls,
    }
    return _scene(fp, rx, start, tx_xy, "test-geometry", seed, field)


def _margin(source: str) -> float:
    from ..nav.scene import navigable_margin_of

    return navigable_margin_of(source)
