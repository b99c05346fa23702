"""Pictures of a store: link states, SNR, AoA arrows, radio maps and the stored paths of a link.

Every view draws the store's ``floor_map`` in world coordinates (outside the map, free floor and
walls in distinct colours) with one square per RX lattice point on top, the TX as a star, and a
legend entry for every colour that carries meaning: link states, outage, receivers without a
value ("no data"), walls. Continuous views have a colour bar with units. ``paths`` draws the
stored paths of one link (``path_vertices``) coloured by path gain.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..atomic import save_figure
from ..errors import ConfigError

#: Views: name -> (variable read, colour-bar label or None for categorical views).
VIEWS = {
    "link-state": "link state of every receiver",
    "snr": "SNR of the strongest estimated path [dB]",
    "aoa": "strongest estimated path: SNR and angle of arrival",
    "gain": "path gain, incoherent sum over the stored paths [dB]",
    "rss": "received signal strength, isotropic antennas [dBm]",
    "delay-spread": "RMS delay spread [ns]",
    "angular-spread": "RMS angular spread of the azimuth of arrival [deg]",
    "paths": "the stored paths of one link (--rx), coloured by path gain",
}

LINK_COLOURS = ("#2ca02c", "#ff7f0e", "#d62728", "#ff69b4")  # LOS, NLOS1, NLOS2, outage
LINK_NAMES = ("LOS", "first-order NLOS", "higher-order NLOS", "outage")
OUTAGE_COLOUR = LINK_COLOURS[3]
NO_DATA_COLOUR = "#00bfff"  # a receiver whose link is not in outage but has no value
WALL_COLOUR = "#303030"
OUTSIDE_COLOUR = "#dcdcdc"
FLOOR_COLOUR = "#ffffff"

#: Variables each view reads (checked by the CLI before plotting).
VIEW_VARIABLES = {
    "link-state": ("link_state",),
    "snr": ("link_state", "est_snr_db"),
    "aoa": ("link_state", "est_snr_db", "est_aoa_az_deg"),
    "gain": ("link_state", "path_gain_db"),
    "rss": ("link_state", "path_gain_db"),
    "delay-spread": ("link_state", "path_gain_db", "path_delay_s"),
    "angular-spread": ("link_state", "path_gain_db", "path_aoa_az_deg"),
    "paths": ("link_state", "path_gain_db", "path_interactions", "path_kinds", "path_vertices"),
}
_STATIC = ("floor_map", "rx_position", "rx_grid_index", "tx_position")


def view_variables(what: str) -> tuple[str, ...]:
    return (*_STATIC, *VIEW_VARIABLES[what])


def _rgb(hex_colour: str) -> np.ndarray:
    h = hex_colour.lstrip("#")
    return np.array([int(h[i : i + 2], 16) / 255 for i in (0, 2, 4)])


def _base(ax, ds):
    grid = np.asarray(ds["floor_map"].values)
    res = float(ds["floor_map"].attrs["resolution_m"])
    ox, oy = ds["floor_map"].attrs["origin_xy_m"]
    img = np.empty(grid.shape + (3,))
    img[...] = _rgb(OUTSIDE_COLOUR)
    img[grid == 1] = _rgb(FLOOR_COLOUR)
    img[grid == 2] = _rgb(WALL_COLOUR)
    h = 0.5 * res
    extent = (ox - h, ox - h + grid.shape[1] * res, oy + h - grid.shape[0] * res, oy + h)
    ax.imshow(img, extent=extent, origin="upper", interpolation="nearest", zorder=0)
    rows, cols = np.nonzero(grid)
    xs, ys = ox + cols * res, oy - rows * res
    ax.set_xlim(xs.min() - 0.5, xs.max() + 0.5)
    ax.set_ylim(ys.min() - 0.5, ys.max() + 0.5)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def _walls_outline(ax, ds):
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
        zorder=3,
    )


def _lattice_image(ax, ds, values: np.ndarray, **imshow):
    """Draw per-RX ``values (R,)`` as one square per lattice cell (transparent elsewhere)."""
    idx = np.asarray(ds["rx_grid_index"].values).astype(np.int64)
    r0, c0 = idx.min(axis=0)
    r1, c1 = idx.max(axis=0)
    img = np.full((r1 - r0 + 1, c1 - c0 + 1), np.nan)
    img[idx[:, 0] - r0, idx[:, 1] - c0] = values
    from .lattice import lattice_spacing_m

    s = lattice_spacing_m(ds)
    extent = ((c0 - 0.5) * s, (c1 + 0.5) * s, -(r1 + 0.5) * s, -(r0 - 0.5) * s)
    im = ax.imshow(img, extent=extent, origin="upper", interpolation="nearest", zorder=1, **imshow)
    return im, s


def _mask_image(ax, ds, mask: np.ndarray, colour: str):
    """Cells where ``mask (R,)`` in one solid colour."""
    from matplotlib.colors import ListedColormap

    vals = np.where(mask, 1.0, np.nan)
    _lattice_image(ax, ds, vals, cmap=ListedColormap([colour]), vmin=0, vmax=2)


def _legend(ax, extra=(), ncol: int = 1):
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles = list(extra)
    handles += [
        Patch(facecolor=WALL_COLOUR, edgecolor="k", label="wall"),
        Patch(facecolor=OUTSIDE_COLOUR, edgecolor="0.6", label="outside the map"),
        Line2D([], [], marker="*", color="k", mec="w", ls="", ms=12, label="TX"),
    ]
    ax.legend(
        handles=handles,
        loc="upper center",
        bbox_to_anchor=(0.5, -0.09),
        fontsize=8,
        framealpha=0.95,
        ncol=max(ncol, min(4, len(handles))),
    )


def _continuous(fig, ax, ds, tx: int, values: np.ndarray, label: str, cmap="viridis"):
    """A heat map of ``values (R,)`` with outage and no-data cells in their own colours."""
    from matplotlib.patches import Patch

    ls = np.asarray(ds["link_state"].values[tx])
    outage = ls == 3
    nodata = ~np.isfinite(values) & ~outage
    im, _ = _lattice_image(ax, ds, np.where(np.isfinite(values), values, np.nan), cmap=cmap)
    fig.colorbar(im, ax=ax, label=label, shrink=0.8, pad=0.02)
    if outage.any():
        _mask_image(ax, ds, outage, OUTAGE_COLOUR)
    if nodata.any():
        _mask_image(ax, ds, nodata, NO_DATA_COLOUR)
    no_data = f"no data: link without a value ({int(nodata.sum())})"
    return [
        Patch(color=OUTAGE_COLOUR, label=f"outage, no path ({int(outage.sum())})"),
        Patch(color=NO_DATA_COLOUR, label=no_data),
    ]


def plot_store(ds, tx: int, what: str, out: str | Path, rx: int | None = None, scene=None) -> Path:
    """Write a PNG of view ``what`` (:data:`VIEWS`) of transmitter ``tx`` of the dataset ``ds``.

    ``paths`` needs ``rx`` (receiver index); it draws the stored paths (``path_vertices``). For
    a store without vertices (schema 1) ``scene`` may be a callable returning the re-traced
    ``Paths`` of that link, whose strongest ``n_path`` paths are drawn instead.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if what not in VIEWS:
        raise ConfigError(f"--what must be one of {', '.join(VIEWS)}, got {what!r}")
    n_tx = ds.sizes["tx"]
    if not 0 <= tx < n_tx:
        raise ConfigError(f"--tx must be in 0..{n_tx - 1} for this store, got {tx}")
    if what == "paths" and (rx is None or not 0 <= rx < ds.sizes["rx"]):
        raise ConfigError(
            f"--what paths needs --rx in 0..{ds.sizes['rx'] - 1} (the receiver whose paths to draw)"
        )
    pos = np.asarray(ds["rx_position"].values)
    txp = np.asarray(ds["tx_position"].values)[tx]
    fig, ax = plt.subplots(figsize=(9, 8))
    _base(ax, ds)
    title = f"{ds.attrs.get('map_name', '')}, TX {tx} at ({txp[0]:.2f}, {txp[1]:.2f}) m: "
    extra: list = []
    if what == "link-state":
        from matplotlib.colors import ListedColormap
        from matplotlib.patches import Patch

        ls = np.asarray(ds["link_state"].values[tx])
        _lattice_image(
            ax, ds, ls.astype(float), cmap=ListedColormap(LINK_COLOURS), vmin=-0.5, vmax=3.5
        )
        counts = np.bincount(np.clip(ls.astype(np.int64), 0, 3), minlength=4)
        extra = [
            Patch(color=c, label=f"{n} ({k})") for c, n, k in zip(LINK_COLOURS, LINK_NAMES, counts)
        ]
        title += "link state"
    elif what in ("snr", "aoa"):
        snr = np.asarray(ds["est_snr_db"].values[tx, :, 0], dtype=np.float64)
        extra = _continuous(fig, ax, ds, tx, snr, VIEWS["snr"])
        title += "strongest estimated path SNR"
        if what == "aoa":
            from matplotlib.lines import Line2D

            from .lattice import lattice_spacing_m

            spacing = lattice_spacing_m(ds)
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
                zorder=4,
            )
            extra.append(
                Line2D(
                    [],
                    [],
                    marker=r"$\rightarrow$",
                    color="k",
                    ls="",
                    ms=12,
                    label="AoA: points to where the\nstrongest path arrives from",
                )
            )
            title += " and AoA"
    elif what in ("gain", "rss", "delay-spread", "angular-spread"):
        from ..channel.maps import radio_map

        values = np.asarray(radio_map(ds, tx, what).values, dtype=np.float64)
        if what == "delay-spread":
            values = values * 1e9
        extra = _continuous(fig, ax, ds, tx, values, VIEWS[what])
        title += {
            "gain": "path gain",
            "rss": "RSS",
            "delay-spread": "RMS delay spread",
            "angular-spread": "RMS angular spread (AoA)",
        }[what]
    else:
        extra = _draw_paths(fig, ax, ds, tx, rx, scene)
        title += f"stored paths to RX {rx}"
    _walls_outline(ax, ds)
    ax.plot(txp[0], txp[1], "*", color="k", ms=16, mec="w", zorder=6)
    _legend(ax, extra)
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    return save_figure(fig, out, dpi=150)


def _draw_paths(fig, ax, ds, tx: int, rx: int, scene) -> list:
    """The stored paths of link (tx, rx), weakest first so the strongest lie on top."""
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection
    from matplotlib.colors import Normalize
    from matplotlib.lines import Line2D

    txp = np.asarray(ds["tx_position"].values)[tx]
    rxp = np.asarray(ds["rx_position"].values)[rx]
    gain = np.asarray(ds["path_gain_db"].values[tx, rx], dtype=np.float64)
    n_int = np.asarray(ds["path_interactions"].values[tx, rx]).astype(np.int64)
    if "path_vertices" in ds.variables:
        verts = np.asarray(ds["path_vertices"].values[tx, rx], dtype=np.float64)
    else:
        verts = np.full(gain.shape + (max(int(n_int.max(initial=0)), 1), 3), np.nan)
    keep = np.isfinite(gain)
    have_vertices = np.all(np.isfinite(verts[keep][np.arange(verts.shape[1]) < n_int[keep, None]]))
    source = "stored"
    if not have_vertices:
        if scene is None:
            raise ConfigError(
                "this store holds no path vertices (written before schema 2); rebuild it to "
                "draw its paths"
            )
        paths = scene()
        k = min(len(gain), paths.max_paths)
        gain = np.where(paths.valid[0, :k], paths.gain_db[0, :k], np.nan)
        n_int = np.asarray(paths.n_interactions[0, :k]).astype(np.int64)
        verts = np.asarray(paths.points[0, :k], dtype=np.float64)
        keep = np.isfinite(gain)
        source = "re-traced"
    order = np.flatnonzero(keep)[np.argsort(gain[keep], kind="stable")]
    segs = [np.vstack([txp[:2], verts[k, : n_int[k], :2], rxp[:2]]) for k in order]
    if not len(order):
        ax.text(0.5, 0.02, "no stored path (outage)", transform=ax.transAxes, ha="center")
        ax.plot(*rxp[:2], "o", color="tab:blue", ms=8, mec="w", zorder=6)
        return [Line2D([], [], marker="o", color="tab:blue", ls="", ms=8, label=f"RX {rx}")]
    g = gain[order]
    norm = Normalize(vmin=float(g.min()), vmax=float(g.max()) if g.max() > g.min() else g.min() + 1)
    lc = LineCollection(segs, cmap=plt.get_cmap("plasma"), norm=norm, linewidths=1.8, zorder=5)
    lc.set_array(g)
    ax.add_collection(lc)
    hits = np.concatenate(
        [verts[k, : n_int[k], :2] for k in order if n_int[k] > 0] or [np.zeros((0, 2))]
    )
    if len(hits):
        ax.plot(hits[:, 0], hits[:, 1], ".", color="k", ms=4, zorder=6)
    ax.plot(*rxp[:2], "o", color="tab:blue", ms=8, mec="w", zorder=6)
    fig.colorbar(lc, ax=ax, label="path gain [dB]", shrink=0.8, pad=0.02)
    return [
        Line2D([], [], marker="o", color="tab:blue", ls="", ms=8, mec="w", label=f"RX {rx}"),
        Line2D([], [], marker=".", color="k", ls="", ms=6, label="interaction point"),
        Line2D(
            [],
            [],
            color="#b12a90",
            lw=1.8,
            label=f"{len(order)} {source} path{'s' if len(order) != 1 else ''}, "
            f"{g.min():.0f} to {g.max():.0f} dB",
        ),
    ]
