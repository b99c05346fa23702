"""Pictures of floorplans: the grid, the extracted walls and the RX grid (matplotlib, Agg)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..atomic import save_figure
from .grids import RxGrid
from .model import FREE, Floorplan
from .walls import Walls


def draw_floorplan(ax, floorplan: Floorplan, walls: Walls | None = None, rx: RxGrid | None = None):
    """Draw ``floorplan`` on a matplotlib axis in world coordinates [m]."""
    img = np.full(floorplan.shape + (3,), 0.85)
    img[floorplan.free] = 1.0
    img[floorplan.grid > FREE] = 0.6
    ax.imshow(img, extent=floorplan.extent_xy_m(), origin="upper", interpolation="nearest")
    if walls is not None:
        segs = np.stack([walls.start, walls.end], axis=1)
        from matplotlib.collections import LineCollection

        ax.add_collection(LineCollection(segs, colors="k", linewidths=1.2))
    if rx is not None:
        ax.scatter(rx.positions[:, 0], rx.positions[:, 1], s=0.3, c="tab:blue", linewidths=0)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal")


def save_floorplan_png(
    floorplan: Floorplan,
    path: str | Path,
    walls: Walls | None = None,
    rx: RxGrid | None = None,
    title: str | None = None,
    dpi: int = 150,
) -> Path:
    """Write a PNG of the floorplan with walls and RX grid, cropped to the free region."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 7))
    draw_floorplan(ax, floorplan, walls, rx)
    rows, cols = np.nonzero(floorplan.grid)
    xy = floorplan.cell_to_world(rows, cols)
    pad = 0.5
    ax.set_xlim(xy[:, 0].min() - pad, xy[:, 0].max() + pad)
    ax.set_ylim(xy[:, 1].min() - pad, xy[:, 1].max() + pad)
    ax.set_title(title or f"{floorplan.name}: {floorplan.free_area_m2:.1f} m² free")
    fig.tight_layout()
    return save_figure(fig, path, dpi=dpi)
