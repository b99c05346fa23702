"""Pictures of a store: link-state map, strongest-path SNR heat map, AoA arrows, traced paths.

All plots draw the store's ``floor_map`` in world coordinates with the RX lattice values on top
(each RX point as a 15 cm square), the TX as a star.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import ConfigError

WHAT = ("link-state", "snr", "aoa", "paths")
LINK_COLOURS = ("#2ca02c", "#ff7f0e", "#d62728", "#7f7f7f")  # LOS, NLOS1, NLOS2, outage


def _base(ax, ds):
    grid = np.asarray(ds["floor_map"].values)
    res = float(ds["floor_map"].attrs["resolution_m"])
    ox, oy = ds["floor_map"].attrs["origin_xy_m"]
    img = np.full(grid.shape + (3,), 0.85)
    img[grid == 1] = 1.0
    img[grid == 2] = 0.55
    h = 0.5 * res
    extent = (ox - h, ox - h + grid.shape[1] * res, oy + h - grid.shape[0] * res, oy + h)
    ax.imshow(img, extent=extent, origin="upper", interpolation="nearest")
    rows, cols = np.nonzero(grid)
    xs, ys = ox + cols * res, oy - rows * res
    ax.set_xlim(xs.min() - 0.5, xs.max() + 0.5)
    ax.set_ylim(ys.min() - 0.5, ys.max() + 0.5)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def _lattice_image(ax, ds, values: np.ndarray, **imshow):
    """Draw per-RX ``values (R,)`` as one square per lattice cell (NaN elsewhere)."""
    idx = np.asarray(ds["rx_grid_index"].values).astype(np.int64)
    pos = np.asarray(ds["rx_position"].values)
    r0, c0 = idx.min(axis=0)
    r1, c1 = idx.max(axis=0)
    img = np.full((r1 - r0 + 1, c1 - c0 + 1), np.nan)
    img[idx[:, 0] - r0, idx[:, 1] - c0] = values
    # spacing from any two lattice points: x = col * s
    j = int(np.argmax(idx[:, 1]))
    s = (
        pos[j, 0] / idx[j, 1]
        if idx[j, 1]
        else float(ds.attrs["config"]["build"]["rx"]["spacing_m"])
    )
    extent = ((c0 - 0.5) * s, (c1 + 0.5) * s, -(r1 + 0.5) * s, -(r0 - 0.5) * s)
    return ax.imshow(img, extent=extent, origin="upper", interpolation="nearest", **imshow), s


def plot_store(ds, tx: int, what: str, out: str | Path, rx: int | None = None, scene=None) -> Path:
    """Write a PNG of ``what`` for transmitter ``tx`` of the dataset ``ds`` (see :data:`WHAT`).

    ``paths`` needs ``rx`` (RX index) and the traced ``Paths`` of that link (``scene`` argument:
    a callable returning the Paths, so the caller decides how to re-trace).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if what not in WHAT:
        raise ConfigError(f"--what must be one of {', '.join(WHAT)}, got {what!r}")
    n_tx = ds.sizes["tx"]
    if not 0 <= tx < n_tx:
        raise ConfigError(f"--tx must be in 0..{n_tx - 1} for this store, got {tx}")
    pos = np.asarray(ds["rx_position"].values)
    txp = np.asarray(ds["tx_position"].values)[tx]
    fig, ax = plt.subplots(figsize=(8, 7))
    _base(ax, ds)
    title = f"{ds.attrs.get('map_name', '')} TX {tx}"
    if what == "link-state":
        ls = np.asarray(ds["link_state"].values[tx])
        from matplotlib.colors import ListedColormap

        _lattice_image(
            ax,
            ds,
            ls.astype(float),
            cmap=ListedColormap(LINK_COLOURS),
            vmin=-0.5,
            vmax=3.5,
            alpha=0.85,
        )
        from matplotlib.patches import Patch

        names = ("LOS", "1st-order NLOS", "higher-order NLOS", "outage")
        counts = np.bincount(ls.astype(np.int64), minlength=4)
        ax.legend(
            handles=[
                Patch(color=c, label=f"{n} ({k})") for c, n, k in zip(LINK_COLOURS, names, counts)
            ],
            loc="upper right",
            fontsize=8,
        )
        title += ": link state"
    elif what in ("snr", "aoa"):
        snr = np.asarray(ds["est_snr_db"].values[tx, :, 0], dtype=np.float64)
        sc, spacing = _lattice_image(ax, ds, snr, cmap="viridis")
        fig.colorbar(sc, ax=ax, label="strongest estimated path SNR [dB]", shrink=0.8)
        title += ": strongest-path SNR"
        if what == "aoa":
            aoa = np.radians(np.asarray(ds["est_aoa_az_deg"].values[tx, :, 0], dtype=np.float64))
            step = max(1, int(round(0.6 / spacing)))
            idx = np.asarray(ds["rx_grid_index"].values)
            keep = (idx[:, 0] % step == 0) & (idx[:, 1] % step == 0) & np.isfinite(aoa)
            ax.quiver(
                pos[keep, 0],
                pos[keep, 1],
                np.cos(aoa[keep]),
                np.sin(aoa[keep]),
                angles="xy",
                scale_units="xy",
                scale=1 / (0.8 * step * spacing),
                width=0.003,
                color="k",
            )
            title += " and AoA (arrows point to where it arrives from)"
    else:
        if rx is None or scene is None:
            raise ConfigError("--what paths needs --rx INDEX (the receiver whose paths to draw)")
        paths = scene()
        k_valid = np.flatnonzero(paths.valid[0])
        gains = paths.gain_db[0, k_valid]
        cmap = plt.get_cmap("plasma")
        lo, hi = (gains.min(), gains.max()) if len(gains) else (0, 1)
        rxp = np.asarray(paths.rx_position[0])
        for k in k_valid[::-1]:
            n = int(paths.n_interactions[0, k])
            pts = np.vstack([txp, paths.points[0, k, :n].astype(np.float64), rxp])
            c = cmap(0.15 + 0.8 * (paths.gain_db[0, k] - lo) / max(hi - lo, 1e-9))
            ax.plot(
                pts[:, 0],
                pts[:, 1],
                color=c,
                lw=0.6 + 1.4 * (paths.gain_db[0, k] - lo) / max(hi - lo, 1e-9),
            )
        ax.plot(*rxp[:2], "o", color="tab:blue", ms=7)
        title += f" -> RX {rx}: {len(k_valid)} paths ({lo:.0f} to {hi:.0f} dB)"
    grid = np.asarray(ds["floor_map"].values)
    res = float(ds["floor_map"].attrs["resolution_m"])
    ox, oy = ds["floor_map"].attrs["origin_xy_m"]
    ax.contour(
        ox + np.arange(grid.shape[1]) * res,
        oy - np.arange(grid.shape[0]) * res,
        (grid == 1).astype(float),
        levels=[0.5],
        colors="k",
        linewidths=0.8,
    )
    ax.plot(txp[0], txp[1], "*", color="k", ms=14, mec="w")
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=150)
    plt.close(fig)
    return Path(out)
