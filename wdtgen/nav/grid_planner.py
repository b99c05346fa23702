"""Fast-marching planner on a fixed grid (:class:`GridPlanner`, the oracle's true floorplan)."""

from __future__ import annotations

import numpy as np

from ..lattice import Lattice
from .goals import string_pull
from .grid import descent_table, geodesic_distance


class GridPlanner:
    """Fast-marching planner on a *fixed* grid (the oracle's true floorplan).

    ``plan(passable, goal)`` computes the distance field and descent table; ``short_term_goal``
    walks the descent path from a position and string-pulls it.
    """

    def __init__(self, lattice: Lattice):
        self.lattice = lattice
        self.shape, self.res = lattice.shape, lattice.resolution_m
        self.dist: np.ndarray | None = None
        self.next: np.ndarray | None = None
        self.passable: np.ndarray | None = None

    def cell(self, xy: np.ndarray) -> tuple[int, int]:
        r, c = self.lattice.clipped_cell(np.asarray(xy, np.float64)[:2])
        return int(r), int(c)

    def plan(self, passable: np.ndarray, goal_mask: np.ndarray, hard: np.ndarray | None = None):
        """Distance field to ``goal_mask`` through ``passable``; ``hard`` (default passable) is
        the wider free space within which short-term goals may cut corners."""
        self.passable = np.asarray(passable, bool)
        self.hard = self.passable if hard is None else np.asarray(hard, bool) | self.passable
        goal = np.asarray(goal_mask, bool) & self.passable
        self.dist = geodesic_distance(self.passable, goal, self.res)
        self.next = descent_table(self.dist).ravel()

    def distance(self, xy: np.ndarray) -> float:
        """Geodesic distance [m] from ``xy`` to the goal (via :meth:`entry_cell`), inf if none."""
        if self.dist is None:
            return np.inf
        cell = self.entry_cell(xy)
        return np.inf if cell is None else float(self.dist.flat[cell])

    def entry_cell(self, xy: np.ndarray, radius_cells: int = 3) -> int | None:
        """Flat index of the cell of ``xy``, or when that cell is unreachable the nearest
        reachable cell within ``radius_cells``."""
        r, c = self.cell(xy)
        if np.isfinite(self.dist[r, c]):
            return r * self.shape[1] + c
        H, W = self.shape
        r0, r1 = max(r - radius_cells, 0), min(r + radius_cells + 1, H)
        c0, c1 = max(c - radius_cells, 0), min(c + radius_cells + 1, W)
        rr, cc = np.nonzero(np.isfinite(self.dist[r0:r1, c0:c1]))
        if rr.size == 0:
            return None
        k = int(np.argmin((rr + r0 - r) ** 2 + (cc + c0 - c) ** 2))
        return int((rr[k] + r0) * W + (cc[k] + c0))

    def path(self, xy: np.ndarray, max_cells: int) -> np.ndarray:
        """Flat cell indices of the descent path from the cell of ``xy``."""
        r, c = self.cell(xy)
        cur = self.entry_cell(xy)
        if cur is None:
            return np.zeros(0, np.int64)
        out = [cur] if cur != r * self.shape[1] + c else []
        nxt = self.next
        for _ in range(max_cells):
            n = int(nxt[cur])
            if n == cur:
                break
            out.append(n)
            cur = n
        return np.asarray(out, np.int64)

    def short_term_goal(self, xy: np.ndarray, stg_m: float, lookahead_m: float):
        """(stg (2,), path cells) or (None, path) when no path leads on from ``xy``."""
        path = self.path(xy, max(2, int(np.ceil(lookahead_m / self.res * 1.5))))
        if path.size == 0:
            return None, path
        return string_pull(
            self.lattice, self.passable, self.hard, xy, self.lattice.flat_centre(path), stg_m
        ), path
