"""TEST DATA, not product data: tiny synthetic wireless scenes for the PIRL tests and benchmark.

:func:`open_room_scene` is a walled rectangular room (optionally with an interior wall segment)
whose field is analytic: every RX point sees each target in line of sight, the strongest path
arrives from the target's direction with free-space SNR ``snr0_db - 20 log10(d)``; one path, the
others missing (NaN). ``link_state`` is LOS (0) unless ``link_state_fn`` overrides it and
``snr_fn`` may replace the SNR field (e.g. for the best-SNR-direction tests).
"""

from __future__ import annotations

import numpy as np


def open_room_scene(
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
    from ..nav.scene import WirelessScene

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
    cell_r = np.rint((origin[1] - xy[:, 1]) / resolution_m).astype(int)
    cell_c = np.rint(xy[:, 0] / resolution_m).astype(int)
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
        name=name, free=free, resolution_m=resolution_m, origin_xy_m=origin,
        rx_position=np.hstack([xy, np.full((R, 1), 1.0)]),
        rx_grid_index=np.stack([gr, gc], axis=1).astype(np.int32),
        tx_position=np.hstack([tx, np.full((T, 1), 1.5)]), est_snr_db=snr,
        est_aoa_az_deg=aoa, est_aod_az_deg=aod, link_state=ls,
        start_pose=np.array([start_xy[0], start_xy[1], 0.0]),
        metadata={"test_data": True},
    )  # fmt: skip
