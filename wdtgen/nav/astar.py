"""Grid path search for the online planner (numba): A* with a fallback to the nearest reachable
cell, and goal projection.

The estimated map changes every few actions, so the planner searches from the robot instead of
computing a whole distance field (fast marching on a 5 cm map of a Gibson house, 520 x 520 cells,
takes 50-400 ms; an A* search toward a goal a few metres away settles a few thousand cells in
about a millisecond). Moves are 8-connected with octile costs (1 and sqrt 2 cells); the
octile-distance heuristic is consistent, so the first time the goal is settled its cost is the
shortest 8-connected path length.

:func:`astar` algorithm:

1. settle cells from ``start`` in order of cost + heuristic, through ``passable`` cells only;
2. stop when ``goal`` is settled: the path follows the parent pointers back to ``start``;
3. when the heap runs dry first (the goal lies in another connected component of the passable
   cells), the search has settled the whole component of ``start``: the path leads to the settled
   cell nearest (Euclidean) to the goal instead. A goal that cannot be reached is thereby moved
   to the nearest reachable cell, never to the robot's own cell unless nothing else is reachable.

Cells are flat indices ``r * W + c`` of an ``(H, W)`` grid.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .distance import _distances
from .frontier import _frontier_search
from .heap import (
    _SQRT2,
    _neighbours,
    _octile,
    _open,
    _pop,
    _push_grow,
    _reset,
    _unpadded_path,
)
from .reach import _ray_reach


@nb.njit(cache=True)
def _astar(blocked, penalty, W, start, goal, g, parent, closed, touched):
    """A* on the padded flat grid ``blocked`` (row length ``W``, a blocked border all around, so
    no bounds checks; entering cell i costs the step length x (1 + ``penalty[i]``)); ``g`` (inf),
    ``parent`` (-1), ``closed`` (False) are work arrays of the
    same size in their reset state, ``touched`` an int64 scratch list; all are reset before
    returning, so one allocation serves every search on the grid."""
    gr, gc = goal // W, goal % W
    sr, sc = start // W, start % W
    heap_k, heap_v, n = _open(start, _octile(sr, sc, gr, gc), g, touched)
    n_touched = 1
    off, odr, odc = _neighbours(W)
    reached = -1
    while n > 0:
        _, cur, n = _pop(heap_k, heap_v, n)
        if closed[cur]:
            continue
        closed[cur] = True
        if cur == goal:
            reached = cur
            break
        r = cur // W
        c = cur - r * W
        gcur = g[cur]
        for k in range(8):
            nb_ = cur + off[k]
            if blocked[nb_] or closed[nb_]:
                continue
            if k == 0 or k == 2 or k == 5 or k == 7:
                # no diagonal squeeze between two blocked cells
                if blocked[cur + odc[k]] and blocked[cur + odr[k] * W]:
                    continue
                cand = gcur + _SQRT2 * (1.0 + penalty[nb_])
            else:
                cand = gcur + 1.0 + penalty[nb_]
            if cand < g[nb_]:
                if g[nb_] == np.inf:
                    touched[n_touched] = nb_
                    n_touched += 1
                g[nb_] = cand
                parent[nb_] = cur
                heap_k, heap_v, n = _push_grow(
                    heap_k, heap_v, n, cand + _octile(r + odr[k], c + odc[k], gr, gc), nb_
                )
    if reached < 0:  # goal in another component: the settled cell nearest to it
        best = np.inf
        for j in range(n_touched):
            i = touched[j]
            if closed[i]:
                d = (i // W - gr) ** 2 + (i % W - gc) ** 2
                if d < best:
                    best = d
                    reached = i
    path = _unpadded_path(parent, reached, W)
    cost = g[reached]
    _reset(touched, n_touched, g, parent, closed)
    return path, cost


class AStar:
    """A* searches on grids of one shape (work arrays allocated once; see the module docstring).

    ``search(passable, start, goal) -> (path (n,) int64 flat cells from start to the goal or its
    replacement, cost [cells])``; ``start`` must be passable (the caller clears the robot's cell).
    """

    def __init__(self, shape: tuple[int, int]):
        self.shape = (int(shape[0]), int(shape[1]))
        n = (self.shape[0] + 2) * (self.shape[1] + 2)
        self._blocked = np.ones((self.shape[0] + 2, self.shape[1] + 2), np.bool_)
        self._penalty = np.zeros((self.shape[0] + 2, self.shape[1] + 2), np.float64)
        self._g = np.full(n, np.inf)
        self._parent = np.full(n, -1, np.int64)
        self._closed = np.zeros(n, np.bool_)
        self._touched = np.empty(n, np.int64)
        self._mark = np.full(n, -1, np.int64)

    def prepare(
        self,
        obstacles: np.ndarray,
        inflated: np.ndarray,
        narrow_penalty: float,
        robot_cell: tuple[int, int],
    ) -> None:
        """Load the grid of the next searches in one pass (``search(None, ...)``): mapped
        ``obstacles`` block; the rest of the ``inflated`` zone costs ``narrow_penalty`` extra per
        cell (blocked when the penalty is <= 0); the robot's 3 x 3 neighbourhood is free of the
        inflation (its own cell always passable)."""
        _prepare(
            obstacles,
            inflated,
            float(narrow_penalty),
            int(robot_cell[0]),
            int(robot_cell[1]),
            self._blocked,
            self._penalty,
        )

    @property
    def passable(self) -> np.ndarray:
        """(H, W) the passable cells of the grid in force."""
        return ~self._blocked[1:-1, 1:-1]

    @property
    def penalty(self) -> np.ndarray:
        """(H, W) copy of the per-cell extra cost in force."""
        return self._penalty[1:-1, 1:-1].copy()

    def set_penalty(self, penalty: np.ndarray | None) -> None:
        """Per-cell extra cost (H, W) >= 0: entering a cell costs its step length x (1 +
        penalty); None clears it. Used for a soft zone near obstacles."""
        if penalty is None:
            self._penalty[:] = 0.0
        else:
            self._penalty[1:-1, 1:-1] = penalty

    def search(
        self, passable: np.ndarray | None, start: int, goal: int
    ) -> tuple[np.ndarray, float]:
        if passable is not None:
            if passable.shape != self.shape:
                raise ValueError(
                    f"grid shape {passable.shape} differs from the planner's {self.shape}"
                )
            np.logical_not(passable, out=self._blocked[1:-1, 1:-1])
        W = self.shape[1]
        Wp = W + 2
        s = (int(start) // W + 1) * Wp + int(start) % W + 1
        t = (int(goal) // W + 1) * Wp + int(goal) % W + 1
        path, cost = _astar(
            self._blocked.ravel(),
            self._penalty.ravel(),
            Wp,
            s,
            t,
            self._g,
            self._parent,
            self._closed,
            self._touched,
        )
        return path, float(cost)

    def along_ray(
        self,
        passable: np.ndarray,
        start: int,
        ray: np.ndarray,
        ray_t: np.ndarray,
        slope: float,
        offset: float,
        t_min: float,
        ray_ok: np.ndarray | None = None,
    ) -> tuple[int, np.ndarray]:
        """(k, path): the farthest sample ``k`` of ``ray`` (flat cells at distances ``ray_t``
        [cells] from ``start`` along a straight line) that is reachable by a path of at most
        ``slope * t + offset`` cells (a short detour) with ``t >= t_min`` (and ``ray_ok[k]``
        when given), and the path to it; (-1, empty) when no sample qualifies."""
        if passable is not None:
            np.logical_not(passable, out=self._blocked[1:-1, 1:-1])
        W = self.shape[1]
        Wp = W + 2
        ray = np.asarray(ray, np.int64)
        rp = (ray // W + 1) * Wp + ray % W + 1
        s = (int(start) // W + 1) * Wp + int(start) % W + 1
        t = np.asarray(ray_t, np.float64)
        limit = float(slope * (t.max(initial=0.0)) + offset)
        ok = np.ones(len(ray), np.bool_) if ray_ok is None else np.asarray(ray_ok, np.bool_)
        k, path = _ray_reach(
            self._blocked.ravel(),
            self._penalty.ravel(),
            Wp,
            s,
            limit,
            rp,
            t,
            ok,
            float(slope),
            float(offset),
            float(t_min),
            self._g,
            self._parent,
            self._closed,
            self._touched,
            self._mark,
        )
        return int(k), path

    def distances(
        self, passable: np.ndarray, start: int, queries: np.ndarray, limit_cells: float
    ) -> np.ndarray:
        """(k,) 8-connected path lengths [cells] from ``start`` to the flat cells ``queries``
        through ``passable`` (inf when unreachable or beyond ``limit_cells``)."""
        np.logical_not(passable, out=self._blocked[1:-1, 1:-1])
        W = self.shape[1]
        Wp = W + 2
        q = np.asarray(queries, np.int64)
        qp = (q // W + 1) * Wp + q % W + 1
        s = (int(start) // W + 1) * Wp + int(start) % W + 1
        return _distances(
            self._blocked.ravel(),
            Wp,
            s,
            qp,
            float(limit_cells),
            self._g,
            self._closed,
            self._touched,
        )

    def nearest_frontier(
        self,
        passable: np.ndarray,
        start: int,
        frontier: np.ndarray,
        res: float,
        prefer_rad: float | None = None,
        prefer_weight_m: float = 2.0,
        min_dist_m: float = 1.0,
    ) -> np.ndarray:
        """Path (n,) int64 flat cells from ``start`` to the cheapest ``frontier`` cell, empty
        when none is reachable. The cost of a frontier is its 8-connected path length [m] plus
        ``prefer_weight_m`` x (1 - cos(bearing - ``prefer_rad``)) / 2; frontiers closer than
        ``min_dist_m`` count only when no other is reachable. Dijkstra from the robot stops as
        soon as the settled distance exceeds the best cost found (the bearing term is >= 0)."""
        np.logical_not(passable, out=self._blocked[1:-1, 1:-1])
        fr = np.zeros_like(self._blocked)
        fr[1:-1, 1:-1] = frontier
        W = self.shape[1]
        Wp = W + 2
        s = (int(start) // W + 1) * Wp + int(start) % W + 1
        target, path = _frontier_search(
            self._blocked.ravel(),
            Wp,
            s,
            fr.ravel(),
            float(res),
            0.0 if prefer_rad is None else float(prefer_rad),
            float(prefer_weight_m),
            float(min_dist_m),
            prefer_rad is not None,
            self._g,
            self._parent,
            self._closed,
            self._touched,
        )
        return path if target >= 0 else np.zeros(0, np.int64)


@nb.njit(cache=True)
def _prepare(obstacles, inflated, narrow, r0, c0, blocked, penalty):
    H, W = obstacles.shape
    for r in range(H):
        for c in range(W):
            near = abs(r - r0) <= 1 and abs(c - c0) <= 1
            if obstacles[r, c] and not (r == r0 and c == c0):
                blocked[r + 1, c + 1] = True
                penalty[r + 1, c + 1] = 0.0
            elif inflated[r, c] and not near:
                if narrow > 0:
                    blocked[r + 1, c + 1] = False
                    penalty[r + 1, c + 1] = narrow
                else:
                    blocked[r + 1, c + 1] = True
                    penalty[r + 1, c + 1] = 0.0
            else:
                blocked[r + 1, c + 1] = False
                penalty[r + 1, c + 1] = 0.0
