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

_SQRT2 = np.sqrt(2.0)


@nb.njit(cache=True, inline="always")
def _octile(r, c, gr, gc):
    dr = abs(r - gr)
    dc = abs(c - gc)
    lo = min(dr, dc)
    hi = max(dr, dc)
    return hi + (_SQRT2 - 1.0) * lo


@nb.njit(cache=True, inline="always")
def _push(heap_k, heap_v, n, key, val):
    i = n
    heap_k[i] = key
    heap_v[i] = val
    while i > 0:
        p = (i - 1) >> 1
        if heap_k[p] <= heap_k[i]:
            break
        heap_k[p], heap_k[i] = heap_k[i], heap_k[p]
        heap_v[p], heap_v[i] = heap_v[i], heap_v[p]
        i = p
    return n + 1


@nb.njit(cache=True, inline="always")
def _pop(heap_k, heap_v, n):
    key = heap_k[0]
    val = heap_v[0]
    n -= 1
    heap_k[0] = heap_k[n]
    heap_v[0] = heap_v[n]
    i = 0
    while True:
        a = 2 * i + 1
        if a >= n:
            break
        b = a + 1
        m = a
        if b < n and heap_k[b] < heap_k[a]:
            m = b
        if heap_k[i] <= heap_k[m]:
            break
        heap_k[m], heap_k[i] = heap_k[i], heap_k[m]
        heap_v[m], heap_v[i] = heap_v[i], heap_v[m]
        i = m
    return key, val, n


@nb.njit(cache=True)
def _astar(blocked, penalty, W, start, goal, g, parent, closed, touched):
    """A* on the padded flat grid ``blocked`` (row length ``W``, a blocked border all around, so
    no bounds checks; entering cell i costs the step length x (1 + ``penalty[i]``)); ``g`` (inf),
    ``parent`` (-1), ``closed`` (False) are work arrays of the
    same size in their reset state, ``touched`` an int64 scratch list; all are reset before
    returning, so one allocation serves every search on the grid."""
    n_touched = 0
    heap_k = np.empty(4096)
    heap_v = np.empty(4096, np.int64)
    gr, gc = goal // W, goal % W
    g[start] = 0.0
    touched[n_touched] = start
    n_touched += 1
    sr, sc = start // W, start % W
    n = _push(heap_k, heap_v, 0, _octile(sr, sc, gr, gc), start)
    off = np.array([-W - 1, -W, -W + 1, -1, 1, W - 1, W, W + 1], np.int64)
    odr = np.array([-1, -1, -1, 0, 0, 1, 1, 1], np.int64)
    odc = np.array([-1, 0, 1, -1, 1, -1, 0, 1], np.int64)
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
                if n == heap_k.shape[0]:  # grow the heap
                    k2 = np.empty(2 * n)
                    v2 = np.empty(2 * n, np.int64)
                    k2[:n] = heap_k
                    v2[:n] = heap_v
                    heap_k, heap_v = k2, v2
                n = _push(heap_k, heap_v, n, cand + _octile(r + odr[k], c + odc[k], gr, gc), nb_)
    if reached < 0:  # goal in another component: the settled cell nearest to it
        best = np.inf
        for j in range(n_touched):
            i = touched[j]
            if closed[i]:
                d = (i // W - gr) ** 2 + (i % W - gc) ** 2
                if d < best:
                    best = d
                    reached = i
    length = 0
    cur = reached
    while cur >= 0:
        length += 1
        cur = parent[cur]
    path = np.empty(length, np.int64)
    cur = reached
    for i in range(length - 1, -1, -1):
        # back to unpadded flat indices
        path[i] = (cur // W - 1) * (W - 2) + (cur % W - 1)
        cur = parent[cur]
    cost = g[reached]
    for j in range(n_touched):
        i = touched[j]
        g[i] = np.inf
        parent[i] = -1
        closed[i] = False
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
def _nearest_passable(passable, goal, max_radius):
    H, W = passable.shape
    gr, gc = goal // W, goal % W
    if passable[gr, gc]:
        return goal
    best = -1
    best_d = np.inf
    for rad in range(1, max_radius + 1):
        # the square ring at Chebyshev radius ``rad``; stop once a hit is closer than the ring
        if best >= 0 and best_d <= rad * rad:
            break
        for dr in range(-rad, rad + 1):
            for dc in range(-rad, rad + 1):
                if max(abs(dr), abs(dc)) != rad:
                    continue
                r = gr + dr
                c = gc + dc
                if r < 0 or r >= H or c < 0 or c >= W or not passable[r, c]:
                    continue
                d = dr * dr + dc * dc
                if d < best_d:
                    best_d = d
                    best = r * W + c
    return best


def nearest_passable(passable: np.ndarray, goal: int, max_radius: int) -> int:
    """Flat index of the passable cell nearest (Euclidean) to ``goal`` within ``max_radius``
    cells (Chebyshev), ``goal`` itself when passable, -1 when none."""
    p = np.ascontiguousarray(passable, dtype=np.bool_)
    return int(_nearest_passable(p, int(goal), int(max_radius)))


@nb.njit(cache=True)
def _small_component(passable, seed, limit, mark):
    """Flood fill (8-connected) from ``seed`` over ``passable``, marking ``mark``; stops after
    ``limit`` cells. Returns the number of cells marked (``limit`` when the fill was cut off)."""
    H, W = passable.shape
    stack = np.empty(limit + 8, np.int64)
    n_stack = 1
    stack[0] = seed
    mark[seed // W, seed % W] = True
    count = 1
    while n_stack > 0 and count < limit:
        n_stack -= 1
        cur = stack[n_stack]
        r, c = cur // W, cur % W
        for dr in range(-1, 2):
            for dc in range(-1, 2):
                rr, cc = r + dr, c + dc
                if rr < 0 or rr >= H or cc < 0 or cc >= W:
                    continue
                if mark[rr, cc] or not passable[rr, cc]:
                    continue
                mark[rr, cc] = True
                count += 1
                if n_stack < stack.shape[0]:
                    stack[n_stack] = rr * W + cc
                    n_stack += 1
                if count >= limit:
                    break
    return count


def enclosed_region(passable: np.ndarray, seed: int, limit: int) -> np.ndarray | None:
    """(H, W) bool of the passable region around ``seed`` when it has fewer than ``limit``
    cells (an enclosed pocket of the map), else None (the region is large, treated as open)."""
    p = np.ascontiguousarray(passable, dtype=np.bool_)
    mark = np.zeros(p.shape, np.bool_)
    n = _small_component(p, int(seed), int(limit), mark)
    return mark if n < limit else None


@nb.njit(cache=True)
def _inflate(obstacles, offsets_r, offsets_c, out):
    H, W = obstacles.shape
    out[:, :] = False
    for r in range(H):
        for c in range(W):
            if not obstacles[r, c]:
                continue
            for k in range(offsets_r.shape[0]):
                rr = r + offsets_r[k]
                cc = c + offsets_c[k]
                if 0 <= rr < H and 0 <= cc < W:
                    out[rr, cc] = True
    return out


@nb.njit(cache=True)
def _soft(obstacles, offsets_r, offsets_c, values, out):
    H, W = obstacles.shape
    out[:, :] = 0.0
    for r in range(H):
        for c in range(W):
            if not obstacles[r, c]:
                continue
            for k in range(offsets_r.shape[0]):
                rr = r + offsets_r[k]
                cc = c + offsets_c[k]
                if 0 <= rr < H and 0 <= cc < W and values[k] > out[rr, cc]:
                    out[rr, cc] = values[k]
    return out


def soft_penalty(obstacles: np.ndarray, radius_cells: float, weight: float) -> np.ndarray:
    """(H, W) float64 ``weight x (1 - d / radius)`` for cells at distance ``d < radius`` cells
    (centre to centre) of the nearest obstacle cell, 0 farther away: the soft zone of a costmap."""
    obstacles = np.ascontiguousarray(obstacles, dtype=np.bool_)
    out = np.zeros(obstacles.shape, np.float64)
    if radius_cells <= 0 or weight <= 0:
        return out
    dr, dc = disk_offsets(radius_cells)
    d = np.hypot(dr, dc)
    keep = d < radius_cells
    vals = weight * (1.0 - d[keep] / radius_cells)
    return _soft(obstacles, dr[keep], dc[keep], vals, out)


def disk_offsets(radius_cells: float) -> tuple[np.ndarray, np.ndarray]:
    """(rows, cols) int64 offsets of the cells whose centres lie within ``radius_cells`` of the
    origin cell's centre."""
    r = int(np.floor(radius_cells + 1e-9))
    y, x = np.mgrid[-r : r + 1, -r : r + 1]
    keep = x * x + y * y <= radius_cells * radius_cells + 1e-9
    return y[keep].astype(np.int64), x[keep].astype(np.int64)


def inflate(
    obstacles: np.ndarray, radius_cells: float, out: np.ndarray | None = None
) -> np.ndarray:
    """(H, W) bool: cells within ``radius_cells`` (centre to centre) of an obstacle cell. The
    same as a binary dilation with a disk, but linear in the (few) obstacle cells."""
    obstacles = np.ascontiguousarray(obstacles, dtype=np.bool_)
    if out is None:
        out = np.empty(obstacles.shape, np.bool_)
    if radius_cells < 1.0:
        out[:] = obstacles
        return out
    dr, dc = disk_offsets(radius_cells)
    return _inflate(obstacles, dr, dc, out)


@nb.njit(cache=True)
def _frontier_search(
    blocked,
    W,
    start,
    frontier,
    res,
    prefer,
    weight,
    min_dist,
    use_prefer,
    g,
    parent,
    closed,
    touched,
):
    """Dijkstra from ``start`` on the padded flat grid; returns (best frontier cell or -1, path)."""
    n_touched = 0
    heap_k = np.empty(4096)
    heap_v = np.empty(4096, np.int64)
    g[start] = 0.0
    touched[0] = start
    n_touched = 1
    n = _push(heap_k, heap_v, 0, 0.0, start)
    off = np.array([-W - 1, -W, -W + 1, -1, 1, W - 1, W, W + 1], np.int64)
    odr = np.array([-1, -1, -1, 0, 0, 1, 1, 1], np.int64)
    odc = np.array([-1, 0, 1, -1, 1, -1, 0, 1], np.int64)
    sr, sc = start // W, start % W
    best, best_cost = -1, np.inf  # among frontiers at least min_dist away
    near, near_cost = -1, np.inf  # the closest frontier (used only when no far one exists)
    while n > 0:
        d, cur, n = _pop(heap_k, heap_v, n)
        if closed[cur]:
            continue
        closed[cur] = True
        dm = d * res
        if dm > best_cost:
            break  # every later frontier costs at least its distance
        if frontier[cur]:
            cost = dm
            if use_prefer:
                ang = np.arctan2(-(cur // W - sr), cur % W - sc)
                cost += weight * 0.5 * (1.0 - np.cos(ang - prefer))
            if dm >= min_dist:
                if cost < best_cost:
                    best, best_cost = cur, cost
            elif cost < near_cost:
                near, near_cost = cur, cost
        gcur = g[cur]
        for k in range(8):
            nb_ = cur + off[k]
            if blocked[nb_] or closed[nb_]:
                continue
            if k == 0 or k == 2 or k == 5 or k == 7:
                if blocked[cur + odc[k]] and blocked[cur + odr[k] * W]:
                    continue
                cand = gcur + _SQRT2
            else:
                cand = gcur + 1.0
            if cand < g[nb_]:
                if g[nb_] == np.inf:
                    touched[n_touched] = nb_
                    n_touched += 1
                g[nb_] = cand
                parent[nb_] = cur
                if n == heap_k.shape[0]:
                    k2 = np.empty(2 * n)
                    v2 = np.empty(2 * n, np.int64)
                    k2[:n] = heap_k
                    v2[:n] = heap_v
                    heap_k, heap_v = k2, v2
                n = _push(heap_k, heap_v, n, cand, nb_)
    target = best if best >= 0 else near
    length = 0
    cur = target
    while cur >= 0:
        length += 1
        cur = parent[cur]
    path = np.empty(length, np.int64)
    cur = target
    for i in range(length - 1, -1, -1):
        path[i] = (cur // W - 1) * (W - 2) + (cur % W - 1)
        cur = parent[cur]
    for j in range(n_touched):
        i = touched[j]
        g[i] = np.inf
        parent[i] = -1
        closed[i] = False
    return target, path


@nb.njit(cache=True)
def _ray_reach(
    blocked,
    penalty,
    W,
    start,
    limit,
    ray,
    ray_t,
    ray_ok,
    slope,
    offset,
    t_min,
    g,
    parent,
    closed,
    touched,
    mark,
):
    """Bounded Dijkstra from ``start`` (costs in cells), then the last sample ``k`` of ``ray``
    (padded flat cells at distances ``ray_t`` [cells] from the start) whose path cost is at most
    ``slope * t + offset`` and ``t >= t_min``; returns (k or -1, path to it in unpadded flat
    cells). The search stops as soon as no later sample can still qualify."""
    n_ray = ray.shape[0]
    bound = np.empty(n_ray)
    for k in range(n_ray):
        bound[k] = slope * ray_t[k] + offset if (ray_ok[k] and ray_t[k] >= t_min) else -1.0
        if bound[k] >= 0:
            mark[ray[k]] = k  # the farthest qualifying sample of each cell
    n_touched = 0
    heap_k = np.empty(4096)
    heap_v = np.empty(4096, np.int64)
    g[start] = 0.0
    touched[0] = start
    n_touched = 1
    n = _push(heap_k, heap_v, 0, 0.0, start)
    off = np.array([-W - 1, -W, -W + 1, -1, 1, W - 1, W, W + 1], np.int64)
    odr = np.array([-1, -1, -1, 0, 0, 1, 1, 1], np.int64)
    odc = np.array([-1, 0, 1, -1, 1, -1, 0, 1], np.int64)
    best = -1
    need = limit
    pops = 0
    while n > 0:
        d, cur, n = _pop(heap_k, heap_v, n)
        if closed[cur]:
            continue
        if d > need:
            break
        closed[cur] = True
        pops += 1
        if (pops & 255) == 0:  # the largest bound a later, not yet settled sample still has
            need = -1.0
            for k in range(n_ray - 1, best, -1):
                if bound[k] > need and not closed[ray[k]]:
                    need = bound[k]
            if best >= 0 and need < 0:
                break
        gcur = g[cur]
        for k in range(8):
            nb_ = cur + off[k]
            if blocked[nb_] or closed[nb_]:
                continue
            if k == 0 or k == 2 or k == 5 or k == 7:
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
                if n == heap_k.shape[0]:
                    k2 = np.empty(2 * n)
                    v2 = np.empty(2 * n, np.int64)
                    k2[:n] = heap_k
                    v2[:n] = heap_v
                    heap_k, heap_v = k2, v2
                n = _push(heap_k, heap_v, n, cand, nb_)
        kk = mark[cur]  # a settled sample that qualifies
        if kk > best and gcur <= bound[kk]:
            best = kk
    for k in range(n_ray):
        mark[ray[k]] = -1
    length = 0
    if best >= 0:
        cur = ray[best]
        while cur >= 0:
            length += 1
            cur = parent[cur]
    path = np.empty(length, np.int64)
    if best >= 0:
        cur = ray[best]
        for i in range(length - 1, -1, -1):
            path[i] = (cur // W - 1) * (W - 2) + (cur % W - 1)
            cur = parent[cur]
    for j in range(n_touched):
        i = touched[j]
        g[i] = np.inf
        parent[i] = -1
        closed[i] = False
    return best, path


@nb.njit(cache=True)
def _visible(passable, ox, oy, inv, x0, y0, pts, step, prefix):
    """Per point: the segment (x0, y0) -> pt has every sample (spacing ``step`` [cells]) on a
    passable cell; with ``prefix`` stop at the first point out of view."""
    H, W = passable.shape
    n = pts.shape[0]
    out = np.zeros(n, np.bool_)
    c0 = (x0 - ox) * inv
    r0 = (oy - y0) * inv
    for i in range(n):
        c1 = (pts[i, 0] - ox) * inv
        r1 = (oy - pts[i, 1]) * inv
        length = np.sqrt((c1 - c0) ** 2 + (r1 - r0) ** 2)
        m = max(2, int(np.ceil(length / step)) + 1)
        ok = True
        for k in range(m):
            f = k / (m - 1)
            r = int(np.floor(r0 + (r1 - r0) * f + 0.5))
            c = int(np.floor(c0 + (c1 - c0) * f + 0.5))
            if r < 0 or r >= H or c < 0 or c >= W or not passable[r, c]:
                ok = False
                break
        out[i] = ok
        if prefix and not ok:
            break
    return out


def visible(passable, origin_xy_m, res: float, xy, pts, prefix: bool = False) -> np.ndarray:
    """(n,) bool line of sight from ``xy (2,)`` to each of ``pts (n, 2)`` [m] on ``passable``
    (samples every half cell, as :func:`wdtgen.nav.grid.line_of_sight`); with ``prefix`` the
    scan stops at the first point out of view (the rest are False)."""
    return _visible(
        np.ascontiguousarray(passable, np.bool_),
        float(origin_xy_m[0]),
        float(origin_xy_m[1]),
        1.0 / float(res),
        float(xy[0]),
        float(xy[1]),
        np.ascontiguousarray(pts, np.float64).reshape(-1, 2),
        0.5,
        bool(prefix),
    )


@nb.njit(cache=True)
def _near_any(mask, cells, radius):
    H, W = mask.shape
    for i in range(cells.shape[0]):
        r0, c0 = cells[i] // W, cells[i] % W
        for dr in range(-radius, radius + 1):
            for dc in range(-radius, radius + 1):
                r, c = r0 + dr, c0 + dc
                inside = 0 <= r < H and 0 <= c < W
                if inside and mask[r, c] and dr * dr + dc * dc <= radius * radius:
                    return True
    return False


def near_any(mask: np.ndarray, cells: np.ndarray, radius_cells: int) -> bool:
    """True when a ``mask`` cell lies within ``radius_cells`` of one of the flat ``cells``."""
    return bool(
        _near_any(
            np.ascontiguousarray(mask, np.bool_), np.asarray(cells, np.int64), int(radius_cells)
        )
    )


@nb.njit(cache=True)
def _distances(blocked, W, start, queries, limit, g, closed, touched):
    """Bounded Dijkstra (octile) from ``start``; the distances [cells] of the ``queries`` (inf
    beyond ``limit`` or unreachable). Work arrays are reset before returning."""
    n_touched = 1
    heap_k = np.empty(4096)
    heap_v = np.empty(4096, np.int64)
    g[start] = 0.0
    touched[0] = start
    n = _push(heap_k, heap_v, 0, 0.0, start)
    off = np.array([-W - 1, -W, -W + 1, -1, 1, W - 1, W, W + 1], np.int64)
    odr = np.array([-1, -1, -1, 0, 0, 1, 1, 1], np.int64)
    odc = np.array([-1, 0, 1, -1, 1, -1, 0, 1], np.int64)
    while n > 0:
        d, cur, n = _pop(heap_k, heap_v, n)
        if closed[cur]:
            continue
        if d > limit:
            break
        closed[cur] = True
        for k in range(8):
            nb_ = cur + off[k]
            if blocked[nb_] or closed[nb_]:
                continue
            if k == 0 or k == 2 or k == 5 or k == 7:
                if blocked[cur + odc[k]] and blocked[cur + odr[k] * W]:
                    continue
                cand = d + _SQRT2
            else:
                cand = d + 1.0
            if cand < g[nb_]:
                if g[nb_] == np.inf:
                    touched[n_touched] = nb_
                    n_touched += 1
                g[nb_] = cand
                if n == heap_k.shape[0]:
                    k2 = np.empty(2 * n)
                    v2 = np.empty(2 * n, np.int64)
                    k2[:n] = heap_k
                    v2[:n] = heap_v
                    heap_k, heap_v = k2, v2
                n = _push(heap_k, heap_v, n, cand, nb_)
    out = np.full(queries.shape[0], np.inf)
    for i in range(queries.shape[0]):
        q = queries[i]
        if closed[q]:
            out[i] = g[q]
    for j in range(n_touched):
        i = touched[j]
        g[i] = np.inf
        closed[i] = False
    return out


@nb.njit(cache=True)
def _new_obstacle_near(logodds, logit, bumps, known, cells, radius):
    H, W = logodds.shape
    for i in range(cells.shape[0]):
        r0, c0 = cells[i] // W, cells[i] % W
        for dr in range(-radius, radius + 1):
            for dc in range(-radius, radius + 1):
                if dr * dr + dc * dc > radius * radius:
                    continue
                r, c = r0 + dr, c0 + dc
                if r < 0 or r >= H or c < 0 or c >= W or known[r, c]:
                    continue
                if logodds[r, c] > logit or bumps[r, c]:
                    return True
    return False


def new_obstacle_near(logodds, logit: float, bumps, known, cells, radius_cells: int) -> bool:
    """True when a cell within ``radius_cells`` of the flat ``cells`` is an obstacle now
    (log-odds above ``logit`` or a bump cell) that ``known`` did not hold: the local test of
    "a newly mapped obstacle blocks the path", without thresholding the whole map."""
    return bool(
        _new_obstacle_near(
            logodds, float(logit), bumps, known, np.asarray(cells, np.int64), int(radius_cells)
        )
    )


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
