"""Procedural Gibson-like apartments, deterministic by name.

Algorithm (all randomness from ``numpy.random.default_rng(SeedSequence(sha256(name)))``):
1. Footprint: a rectangle of 6-13 m x 5-10 m, sometimes with one corner cut out (L shape).
2. Rooms: binary space partition of the footprint; every split becomes an interior wall
   (12 cm thick) with one door (0.9-1.1 m, >= 0.8 m free once rasterised); the first split of a
   large footprint may be a corridor (two parallel walls 1.1-1.5 m apart, doors into it from
   both sides).
3. Furniture: rectangular obstacles (0.4-1.6 m) inside rooms, clear of walls.
4. The free polygon (footprint shrunk by half a wall, minus walls and furniture, plus doors) is
   rotated by a random global angle and rasterised onto a 5 cm Habitat-style grid with the world
   origin at cell (0, 0) (x right, y negative downwards, as the Gibson top-down maps).
5. Accept when the free floor is one connected region of 30-110 m^2 and no door is clipped by
   the footprint's cut-out corner; otherwise redraw (the retries are seeded too, so the map is
   still a pure function of its name).
"""

from __future__ import annotations

import hashlib
import string

import numpy as np
import shapely
from shapely import affinity
from shapely.geometry import Polygon, box

from ..errors import ConfigError
from .model import Floorplan, with_border

WALL_T = 0.12
#: Nominal door width is MIN_DOOR_M..MIN_DOOR_M + 0.2 [m]: at least 0.8 m of free width survives
#: the rotation and rasterisation onto the 5 cm grid (tests/test_floorplan_procedural.py).
MIN_DOOR_M = 0.9
RESOLUTION_M = 0.05
MARGIN_M = 0.5
AREA_RANGE_M2 = (30.0, 110.0)
CATALOGUE = tuple(f"synth-{c}" for c in string.ascii_uppercase[:21]) + ("demo",)


def name_seed(name: str) -> np.random.SeedSequence:
    digest = hashlib.sha256(f"wdtgen-procedural-v1:{name}".encode()).digest()
    return np.random.SeedSequence(int.from_bytes(digest[:16], "little"))


def _split(rng, rect, depth, walls, doors, min_room):
    """Recursive BSP of ``rect`` (x0, y0, x1, y1); appends wall strips and door boxes."""
    x0, y0, x1, y1 = rect
    w, h = x1 - x0, y1 - y0
    can_x, can_y = w >= 2 * min_room, h >= 2 * min_room
    if depth <= 0 or not (can_x or can_y) or (depth < 3 and rng.random() < 0.2):
        return [rect]
    vertical = can_x and (not can_y or w / max(h, 1e-9) > rng.uniform(0.7, 1.4))
    lo, hi = (x0, x1) if vertical else (y0, y1)
    span_lo, span_hi = (y0, y1) if vertical else (x0, x1)

    def crosses_a_door(cut: float) -> bool:
        return any(
            (d.bounds[0] - 0.3 <= cut <= d.bounds[2] + 0.3)
            if vertical
            else (d.bounds[1] - 0.3 <= cut <= d.bounds[3] + 0.3)
            for d in doors
        )

    cut = rng.uniform(lo + min_room, hi - min_room)
    for _ in range(8):  # keep the cut clear of doors already in the parent walls
        if not crosses_a_door(cut):
            break
        cut = rng.uniform(lo + min_room, hi - min_room)
    if crosses_a_door(cut):  # no cut leaves every door open: leave the room whole
        return [rect]
    door_w = rng.uniform(MIN_DOOR_M, MIN_DOOR_M + 0.2)
    if door_w > span_hi - span_lo - 0.4:  # no room for a door of that width: leave it whole
        return [rect]
    d_at = rng.uniform(span_lo + 0.2, span_hi - 0.2 - door_w)
    if vertical:
        walls.append(box(cut - WALL_T / 2, y0, cut + WALL_T / 2, y1))
        doors.append(box(cut - WALL_T, d_at, cut + WALL_T, d_at + door_w))
        a, b = (x0, y0, cut, y1), (cut, y0, x1, y1)
    else:
        walls.append(box(x0, cut - WALL_T / 2, x1, cut + WALL_T / 2))
        doors.append(box(d_at, cut - WALL_T, d_at + door_w, cut + WALL_T))
        a, b = (x0, y0, x1, cut), (x0, cut, x1, y1)
    return _split(rng, a, depth - 1, walls, doors, min_room) + _split(
        rng, b, depth - 1, walls, doors, min_room
    )


def _draw_house(rng) -> tuple[Polygon, dict]:
    w, h = rng.uniform(6.0, 13.0), rng.uniform(5.0, 10.0)
    footprint = box(0, 0, w, h)
    info = {"size_m": [round(w, 3), round(h, 3)]}
    if rng.random() < 0.4:  # L shape
        cw, ch = rng.uniform(0.25, 0.45) * w, rng.uniform(0.25, 0.45) * h
        cx = 0.0 if rng.random() < 0.5 else w - cw
        cy = 0.0 if rng.random() < 0.5 else h - ch
        footprint = footprint.difference(box(cx, cy, cx + cw, cy + ch))
        info["l_shape"] = True
    walls: list[Polygon] = []
    doors: list[Polygon] = []
    rects = []
    if w * h > 60 and rng.random() < 0.6:  # corridor along the long axis
        cw = rng.uniform(1.1, 1.5)
        along_x = w >= h
        c0 = rng.uniform(0.35, 0.65) * (h if along_x else w) - cw / 2
        for line in (c0, c0 + cw):
            if along_x:
                walls.append(box(0, line - WALL_T / 2, w, line + WALL_T / 2))
            else:
                walls.append(box(line - WALL_T / 2, 0, line + WALL_T / 2, h))
        halves = (
            [(0, 0, w, c0), (0, c0 + cw, w, h)] if along_x else [(0, 0, c0, h), (c0 + cw, 0, w, h)]
        )
        for half, line in zip(halves, (c0, c0 + cw)):
            sub = _split(rng, half, 2, walls, doors, 2.4)
            for r in sub:  # every room touching the corridor gets a door into it
                rx0, ry0, rx1, ry1 = r
                lo_, hi_ = (rx0, rx1) if along_x else (ry0, ry1)
                touches = np.isclose(ry1 if along_x else rx1, line) or np.isclose(
                    ry0 if along_x else rx0, line
                )
                if touches and hi_ - lo_ > 1.3:
                    dw = rng.uniform(MIN_DOOR_M, MIN_DOOR_M + 0.2)
                    at = rng.uniform(lo_ + 0.2, hi_ - 0.2 - dw)
                    doors.append(
                        box(at, line - WALL_T, at + dw, line + WALL_T)
                        if along_x
                        else box(line - WALL_T, at, line + WALL_T, at + dw)
                    )
            rects += sub
        info["corridor"] = True
    else:
        rects = _split(rng, (0, 0, w, h), 3, walls, doors, 2.4)
    furniture = []
    for r in rects:
        rx0, ry0, rx1, ry1 = r
        for _ in range(rng.integers(0, 3)):
            fw, fh = rng.uniform(0.4, 1.6), rng.uniform(0.4, 1.2)
            if rx1 - rx0 < fw + 1.4 or ry1 - ry0 < fh + 1.4:
                continue
            fx = rng.uniform(rx0 + 0.7, rx1 - 0.7 - fw)
            fy = rng.uniform(ry0 + 0.7, ry1 - 0.7 - fh)
            furniture.append(box(fx, fy, fx + fw, fy + fh))
    inner = footprint.buffer(-WALL_T / 2, join_style="mitre")
    blocked = shapely.union_all(walls).difference(shapely.union_all(doors)) if walls else Polygon()
    free = inner.difference(blocked)
    if furniture:
        free = free.difference(shapely.union_all(furniture))
    # a door the footprint's cut-out corner clips is narrower than a door: the house is redrawn;
    # a door wholly outside the footprint leads nowhere and is dropped
    share = [d.intersection(free).area / d.area for d in doors]
    info.update(
        rooms=len(rects),
        furniture=len(furniture),
        doors=[[round(v, 4) for v in d.bounds] for d, a in zip(doors, share) if a > 0],
        clipped_doors=sum(1e-9 < a < 0.999 for a in share),
    )
    return free, info


def rasterise(free: Polygon, resolution_m: float = RESOLUTION_M) -> np.ndarray:
    """Free mask of a world polygon placed in x >= 0, y <= 0 (cell (0, 0) at the origin)."""
    xmin, ymin, xmax, ymax = free.bounds
    n_cols = int(np.ceil((xmax + MARGIN_M) / resolution_m)) + 1
    n_rows = int(np.ceil((-ymin + MARGIN_M) / resolution_m)) + 1
    rr, cc = np.mgrid[0:n_rows, 0:n_cols]
    shapely.prepare(free)
    return shapely.contains_xy(free, cc * resolution_m, -rr * resolution_m)


def procedural_floorplan(name: str, max_tries: int = 50) -> Floorplan:
    """The procedural apartment called ``name`` (any string; the catalogue is ``CATALOGUE``)."""
    if not name:
        raise ConfigError("a procedural map needs a non-empty name")
    from scipy.ndimage import label

    rng = np.random.default_rng(name_seed(name))
    for attempt in range(max_tries):
        free, info = _draw_house(rng)
        angle = float(rng.uniform(0.0, 360.0))
        free = affinity.rotate(free, angle, origin=(0, 0))
        xmin, _, _, ymax = free.bounds
        free = affinity.translate(free, MARGIN_M - xmin, -MARGIN_M - ymax)
        a = np.radians(angle)
        centres = []
        for x0, y0, x1, y1 in info.pop("doors"):
            cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
            centres.append(
                [
                    round(cx * np.cos(a) - cy * np.sin(a) + MARGIN_M - xmin, 4),
                    round(cx * np.sin(a) + cy * np.cos(a) - MARGIN_M - ymax, 4),
                ]
            )
        info["door_centres_xy_m"] = centres
        mask = rasterise(free)
        labels, n = label(mask)
        area = mask.sum() * RESOLUTION_M**2
        clipped = info.pop("clipped_doors")
        if n == 1 and AREA_RANGE_M2[0] <= area <= AREA_RANGE_M2[1] and not clipped:
            info.update(rotation_deg=round(angle, 6), attempt=attempt)
            recipe = f"wdtgen-procedural-v1:{name}"
            return Floorplan(
                grid=with_border(mask),
                resolution_m=RESOLUTION_M,
                origin_xy_m=(0.0, 0.0),
                name=name,
                source=f"procedural:{name}",
                sha256=hashlib.sha256(recipe.encode()).hexdigest(),
                metadata=info,
            )
    raise RuntimeError(
        f"procedural generator found no valid house for {name!r} in {max_tries} tries"
    )
