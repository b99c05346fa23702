"""Scene preprocessing for the tracer: wall arrays, materials, diffracting wedges, Embree queries.

The scene is 2.5D (:mod:`wdtgen.scene.model`): walls are vertical rectangles over 2D segments from
the floor to the ceiling. Two consequences used throughout the tracer:

1. A straight 3D leg between two points inside the room (0 < z < H) is blocked exactly when its
   horizontal projection crosses a wall segment, so every occlusion query is a *horizontal* Embree
   ray at mid height against the walls-only mesh (the floor and ceiling cannot block an interior
   leg). One query answers for every vertical variant of a 2D path.
2. The horizontal projection of a specular path is a 2D path reflecting on wall segments; floor and
   ceiling bounces only change the path's height profile (unfolded analytically, ``specular.py``).
"""

from __future__ import annotations

import atexit
import time
import weakref
from dataclasses import dataclass

import numpy as np

from ..constants import SPEED_OF_LIGHT
from ..scene.model import WALL, Scene
from .config import MIN_WEDGE_TURN_RAD, OCCLUSION_EPS_M, RASTER_WEDGE_TOLERANCE_M
from .ray_kernels import _leg_rays, _segment_rays


@dataclass(frozen=True, eq=False)
class Geometry:
    """Arrays the tracer needs, derived once per scene.

    a, b          (W, 2) float64 [m] wall start / end; u (W, 2) unit direction a -> b;
    n             (W, 2) unit normal into the free side; length (W,) [m]
    wall_eta      (W,) complex128 relative permittivity (face layer); wall_thickness (W,) [m]
    floor_eta, ceiling_eta, floor_thickness, ceiling_thickness   the horizontal facets
    Material table (every interaction coefficient comes from it, layer stacks included):
    mat_eta (M, Lmax) complex128 layer permittivities, mat_d (M, Lmax) [m] layer thicknesses,
    mat_nl (M,) int64 layers per material; wall_mat (W,) int64, floor_mat, ceiling_mat indices
    height_m      ceiling height H [m]; frequency_hz, wavelength_m, wavenumber (k [rad/m])
    Wedges (vertical edges where the free-space angle exceeds pi, see ``wedges``):
    wedge_pos     (E, 2) [m] edge position; wedge_u0 (E, 2) unit direction of the 0-face
    wedge_n       (E,) exterior (free-space) angle / pi, in (1, 2]
    wedge_wall0, wedge_walln  (E,) int32: the walls forming the 0-face and the n-face
    """

    a: np.ndarray
    b: np.ndarray
    u: np.ndarray
    n: np.ndarray
    length: np.ndarray
    wall_eta: np.ndarray
    wall_thickness: np.ndarray
    floor_eta: complex
    ceiling_eta: complex
    floor_thickness: float
    ceiling_thickness: float
    height_m: float
    frequency_hz: float
    wavelength_m: float
    wavenumber: float
    wedge_pos: np.ndarray
    wedge_u0: np.ndarray
    wedge_n: np.ndarray
    wedge_wall0: np.ndarray
    wedge_walln: np.ndarray
    mat_eta: np.ndarray
    mat_d: np.ndarray
    mat_nl: np.ndarray
    wall_mat: np.ndarray
    floor_mat: int
    ceiling_mat: int

    @property
    def n_walls(self) -> int:
        return int(self.a.shape[0])

    @classmethod
    def from_scene(cls, scene: Scene) -> Geometry:
        a = np.asarray(scene.wall_start, dtype=np.float64)
        b = np.asarray(scene.wall_end, dtype=np.float64)
        d = b - a
        length = np.hypot(d[:, 0], d[:, 1])
        u = d / length[:, None]
        n = np.stack([-u[:, 1], u[:, 0]], axis=1)  # left of a -> b = free side
        mats = scene.materials
        eta = np.array([m.complex_permittivity() for m in mats], dtype=np.complex128)
        thick = np.array([m.thickness_m for m in mats], dtype=np.float64)
        wm = np.asarray(scene.wall_material, dtype=np.int64)
        freq = float(scene.frequency_hz)
        lam = SPEED_OF_LIGHT / freq
        nxt = np.asarray(scene.wall_next, dtype=np.int64)
        walls_cfg = scene.metadata.get("config", {}).get("walls", {})
        if walls_cfg.get("simplify_tolerance_m", None) == 0:
            pos, u0, nw, w0, wn = raster_wedges(a, b, nxt, RASTER_WEDGE_TOLERANCE_M)
        else:
            pos, u0, nw, w0, wn = wedges(a, b, u, nxt)
        stacks = [m.layer_stack() for m in mats]
        n_l = max(len(e) for e, _ in stacks)
        mat_eta = np.ones((len(mats), n_l), dtype=np.complex128)
        mat_d = np.zeros((len(mats), n_l))
        for i, (e, t) in enumerate(stacks):
            mat_eta[i, : len(e)], mat_d[i, : len(t)] = e, t
        return cls(
            a=a,
            b=b,
            u=u,
            n=n,
            length=length,
            wall_eta=eta[wm],
            wall_thickness=thick[wm],
            floor_eta=complex(eta[scene.floor_material]),
            ceiling_eta=complex(eta[scene.ceiling_material]),
            floor_thickness=float(thick[scene.floor_material]),
            ceiling_thickness=float(thick[scene.ceiling_material]),
            height_m=float(scene.height_m),
            frequency_hz=freq,
            wavelength_m=lam,
            wavenumber=2.0 * np.pi / lam,
            wedge_pos=pos,
            wedge_u0=u0,
            wedge_n=nw,
            wedge_wall0=w0,
            wedge_walln=wn,
            mat_eta=mat_eta,
            mat_d=mat_d,
            mat_nl=np.array([len(e) for e, _ in stacks], dtype=np.int64),
            wall_mat=wm,
            floor_mat=int(scene.floor_material),
            ceiling_mat=int(scene.ceiling_material),
        )


def wedges(a, b, u, wall_next) -> tuple[np.ndarray, ...]:
    """Diffracting vertical wedges of the wall rings.

    At the vertex ``v = b[i] = a[j]`` (``j = wall_next[i]``) the free side turns by the signed angle
    ``turn`` from ``u[i]`` to ``u[j]``; the free-space (exterior) angle is ``pi - turn``. A right
    turn by more than ``MIN_WEDGE_TURN_RAD`` makes a wedge with the 0-face along ``u[j]`` (angles
    are measured counter-clockwise from it through free space) and the n-face along ``-u[i]``.
    Returns pos (E, 2), u0 (E, 2), n (E,), wall0 (E,) int32, walln (E,) int32.
    """
    i = np.arange(len(a))
    j = wall_next
    ui, uj = u[i], u[j]
    turn = np.arctan2(ui[:, 0] * uj[:, 1] - ui[:, 1] * uj[:, 0], (ui * uj).sum(axis=1))
    # Antiparallel (a wall end of zero thickness) gives turn = +-pi: treat it as a half plane.
    turn = np.where(np.abs(np.abs(turn) - np.pi) < 1e-12, -np.pi, turn)
    keep = turn < -MIN_WEDGE_TURN_RAD
    ext = np.pi - turn[keep]
    return (
        b[i[keep]].copy(),
        uj[keep].copy(),
        np.clip(ext / np.pi, 1.0, 2.0),
        j[keep].astype(np.int32),
        i[keep].astype(np.int32),
    )


def raster_wedges(a, b, wall_next, tolerance_m: float) -> tuple[np.ndarray, ...]:
    """Diffracting wedges of pixel-exact (raster) wall rings: the convex corners of each ring
    simplified by Douglas-Peucker at ``tolerance_m`` (a subset of the ring's vertices), with the
    0-face and exterior angle of the simplified ring; ``wall0`` / ``walln`` are the raster walls
    leaving / reaching the vertex. A staircase of 5 cm pixel steps along a straight or 45 degree
    wall has no wedge; a building corner has one. Same outputs as :func:`wedges`."""
    import shapely

    out = [[], [], [], [], []]
    seen = np.zeros(len(a), dtype=bool)
    for s0 in range(len(a)):
        if seen[s0]:
            continue
        ring = []
        w = s0
        while not seen[w]:
            seen[w] = True
            ring.append(w)
            w = int(wall_next[w])
        pts = a[ring]
        simple = shapely.LinearRing(pts).simplify(tolerance_m, preserve_topology=True)
        kept = np.asarray(simple.coords)[:-1]
        if len(kept) < 3:
            continue
        # Kept vertices are ring vertices: find their walls (the wall starting there).
        index = {tuple(p): i for i, p in enumerate(pts)}
        idx = [index.get(tuple(p)) for p in kept]
        if any(i is None for i in idx):
            continue
        # Orientation of the simplified ring must follow the raster ring's (free side on the left).
        for j, i in enumerate(idx):
            prev_p, next_p = kept[j - 1], kept[(j + 1) % len(kept)]
            ui = pts[i] - prev_p
            uj = next_p - pts[i]
            ui, uj = ui / np.hypot(*ui), uj / np.hypot(*uj)
            turn = np.arctan2(ui[0] * uj[1] - ui[1] * uj[0], ui @ uj)
            if turn < -MIN_WEDGE_TURN_RAD:
                wall0 = ring[i]
                walln = ring[i - 1]
                out[0].append(pts[i])
                out[1].append(uj)
                out[2].append(np.clip((np.pi - turn) / np.pi, 1.0, 2.0))
                out[3].append(wall0)
                out[4].append(walln)
    if not out[0]:
        return (
            np.zeros((0, 2)),
            np.zeros((0, 2)),
            np.zeros(0),
            np.zeros(0, np.int32),
            np.zeros(0, np.int32),
        )
    return (
        np.array(out[0]),
        np.array(out[1]),
        np.array(out[2]),
        np.array(out[3], np.int32),
        np.array(out[4], np.int32),
    )


def ccw_angle(u0: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Counter-clockwise angle [rad] in [0, 2 pi) from unit vectors ``u0`` to vectors ``d``."""
    ang = np.arctan2(u0[..., 0] * d[..., 1] - u0[..., 1] * d[..., 0], (u0 * d).sum(axis=-1))
    return np.where(ang < 0.0, ang + 2.0 * np.pi, ang)


def azimuth_elevation_deg(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Azimuth in (-180, 180] counter-clockwise from +x and elevation [deg] of ``v (N, 3)``."""
    az = np.degrees(np.arctan2(v[:, 1], v[:, 0]))
    az = np.where(az <= -180.0, az + 360.0, az)
    el = np.degrees(np.arctan2(v[:, 2], np.hypot(v[:, 0], v[:, 1])))
    return az, el


def image_height(z_rx: np.ndarray, k: int, up: bool, height_m: float) -> np.ndarray:
    """Unfolded RX height [m] for ``k`` floor/ceiling bounces, the first on the ceiling if up."""
    h = height_m
    if k == 0:
        return np.asarray(z_rx, dtype=np.float64)
    if up:
        return k * h + z_rx if k % 2 == 0 else (k + 1) * h - z_rx
    return -k * h + z_rx if k % 2 == 0 else -(k - 1) * h - z_rx


def crossing_heights(k: int, up: bool, height_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Unfolded heights (k,) [m] of the k bounces and their facet codes (floor / ceiling)."""
    if up:
        c = np.arange(1, k + 1)
    else:
        c = -np.arange(k)
    codes = np.where(c % 2 == 0, -1, -2)  # FLOOR_CODE, CEILING_CODE of checks.py
    return c * height_m, codes


def fold_height(z: np.ndarray, height_m: float) -> np.ndarray:
    """Fold unfolded heights back into [0, H] (mirror images across z = 0 and z = H)."""
    zz = np.mod(z, 2.0 * height_m)
    return np.where(zz > height_m, 2.0 * height_m - zz, zz)


#: Live Embree scenes. embreex crashes when a scene outlives its device during interpreter
#: teardown, so every scene still alive at exit is released first (``atexit`` runs before it).
_LIVE_RAYS: weakref.WeakSet = weakref.WeakSet()


@atexit.register
def _release_all() -> None:
    for r in list(_LIVE_RAYS):
        r.close()


class WallRays:
    """Embree (embreex) queries against the walls-only mesh, as horizontal rays at mid height.

    All inputs are 2D float64 [m]; Embree works in float32 and every leg is shortened by
    ``OCCLUSION_EPS_M`` at both ends, so a leg that starts or ends on a facet is not blocked by it.
    ``n_rays`` counts the rays sent to Embree and ``seconds`` the time spent in Embree (reports).
    """

    def __init__(self, scene: Scene) -> None:
        from embreex import rtcore_scene
        from embreex.mesh_construction import TriangleMesh

        walls = np.flatnonzero(np.asarray(scene.face_kind) == WALL)
        tri = np.asarray(scene.vertices)[np.asarray(scene.faces)[walls]]
        self._scene = rtcore_scene.EmbreeScene()
        self._tri = np.ascontiguousarray(tri, dtype=np.float32)  # Embree may share this buffer
        self._mesh = TriangleMesh(self._scene, self._tri)
        self._prim_wall = np.asarray(scene.face_wall)[walls].astype(np.int32)
        self._normal = np.asarray(scene.wall_normal, dtype=np.float64)
        self._z = np.float32(0.5 * scene.height_m)
        self.n_rays = 0
        self.seconds = 0.0  # wall time spent inside Embree
        _LIVE_RAYS.add(self)

    def close(self) -> None:
        """Release the Embree scene (also done at interpreter exit, see ``_release_all``)."""
        self.__dict__.pop("_mesh", None)
        self.__dict__.pop("_scene", None)

    def _rays(self, p: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        o = np.empty((len(p), 3), dtype=np.float32)
        o[:, :2] = p
        o[:, 2] = self._z
        dd = np.zeros((len(p), 3), dtype=np.float32)
        dd[:, :2] = d
        return o, dd

    def first_hit(self, p: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Nearest wall hit of rays from ``p (N, 2)`` along unit ``d (N, 2)``.

        Returns wall (N,) int32 (-1 on a miss) and distance t (N,) float64 [m] (inf on a miss).
        """
        if len(p) == 0:
            return np.zeros(0, np.int32), np.zeros(0)
        o, dd = self._rays(p, d)
        self.n_rays += len(p)
        t0 = time.perf_counter()
        res = self._scene.run(o, dd, output=1)
        self.seconds += time.perf_counter() - t0
        prim = res["primID"]
        hit = prim >= 0
        wall = np.where(hit, self._prim_wall[np.where(hit, prim, 0)], -1).astype(np.int32)
        t = np.where(hit, res["tfar"].astype(np.float64), np.inf)
        return wall, t

    def first_hit_raw(self, o: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``first_hit`` of prepared float32 rays ``o``, ``d`` (N, 3) (origins at mid height):
        Embree's primID (N,) int32 (-1 on a miss) and tfar (N,) float32, unconverted."""
        self.n_rays += len(o)
        t0 = time.perf_counter()
        res = self._scene.run(o, d, output=1)
        self.seconds += time.perf_counter() - t0
        return res["primID"], res["tfar"]

    def occluded(self, p: np.ndarray, q: np.ndarray, canonical: bool = False) -> np.ndarray:
        """(N,) bool: the segment ``p -> q`` (N, 2) crosses a wall (ends trimmed by the epsilon).

        ``canonical``: query every segment from its lexicographically smaller end, so the float32
        answer for a grazing leg does not depend on the direction it is traversed in (the same
        leg of a path and of its reverse get the same answer: reciprocity).
        """
        out = np.zeros(len(p), dtype=bool)
        if len(p) == 0:
            return out
        # The float32 rays of the segments longer than 2 eps, in one pass (``_segment_rays``).
        o, dd, dists, live = _segment_rays(
            np.ascontiguousarray(p, dtype=np.float64),
            np.ascontiguousarray(q, dtype=np.float64),
            canonical,
            OCCLUSION_EPS_M,
            float(self._z),
        )
        return self._occluded_rays(out, o, dd, dists, live)

    def occluded_legs(self, chain: np.ndarray, leg: int, idx: np.ndarray) -> np.ndarray:
        """``occluded(chain[idx, leg], chain[idx, leg + 1], canonical=True)`` of the rows
        ``idx`` of the polylines ``chain (N, m + 2, 2)``, without gathering their ends (the same
        rays, ``_leg_rays``)."""
        out = np.zeros(len(idx), dtype=bool)
        if len(idx) == 0:
            return out
        o, dd, dists, live = _leg_rays(
            np.ascontiguousarray(chain, dtype=np.float64),
            int(leg),
            np.ascontiguousarray(idx, dtype=np.int64),
            OCCLUSION_EPS_M,
            float(self._z),
        )
        return self._occluded_rays(out, o, dd, dists, live)

    def _occluded_rays(self, out, o, dd, dists, live) -> np.ndarray:
        """``out`` with ``out[live]`` set where the float32 rays ``o``, ``dd``, ``dists`` hit a
        wall (one Embree occlusion query, counted in ``n_rays`` / ``seconds``)."""
        if len(live) == 0:
            return out
        self.n_rays += len(o)
        t0 = time.perf_counter()
        hit = self._scene.run(o, dd, dists=dists, query="OCCLUDED")
        self.seconds += time.perf_counter() - t0
        out[live] = hit != -1
        return out

    def crossings(self, p: np.ndarray, q: np.ndarray, max_count: int) -> tuple[np.ndarray, ...]:
        """Walls whose free face the segments ``p -> q`` (N, 2) cross, in order along the leg.

        A physical wall is an obstacle bounded by wall segments; the leg enters it through a free
        face (counted, one slab transmission) and leaves through a back face (not counted).
        Returns walls (N, max_count + 1) int32 (-1 padding), entry distances from ``p`` and exit
        distances (the next back face, or the leg's end) (N, max_count + 1) float64 [m] (inf
        padding), and count (N,) int64, where ``max_count + 1`` means "too many".
        """
        n_rows = len(p)
        walls = np.full((n_rows, max_count + 1), -1, dtype=np.int32)
        dist_at = np.full((n_rows, max_count + 1), np.inf)
        exit_at = np.full((n_rows, max_count + 1), np.inf)
        count = np.zeros(n_rows, dtype=np.int64)
        v = q - p
        dist = np.hypot(v[:, 0], v[:, 1])
        act = np.flatnonzero(dist > 2.0 * OCCLUSION_EPS_M)
        d = np.zeros_like(v)
        d[act] = v[act] / dist[act, None]
        start = np.full(n_rows, OCCLUSION_EPS_M)
        for _ in range(4 * (max_count + 1) + 4):
            if len(act) == 0:
                break
            w, t = self.first_hit(p[act] + start[act, None] * d[act], d[act])
            at = start[act] + t
            hit = (w >= 0) & (at < dist[act] - OCCLUSION_EPS_M)
            act, w, at = act[hit], w[hit], at[hit]
            front = (d[act] * self._normal[w]).sum(axis=1) < 0.0
            back = act[~front]
            open_slot = np.maximum(count[back] - 1, 0)
            closing = (count[back] > 0) & np.isinf(exit_at[back, open_slot])
            exit_at[back[closing], open_slot[closing]] = at[~front][closing]
            rows = act[front]
            slot = np.minimum(count[rows], max_count)
            walls[rows, slot] = w[front]
            dist_at[rows, slot] = at[front]
            count[rows] += 1
            start[act] = at + OCCLUSION_EPS_M
            act = act[count[act] <= max_count]
        unclosed = np.isfinite(dist_at) & np.isinf(exit_at)
        exit_at[unclosed] = np.broadcast_to(dist[:, None], exit_at.shape)[unclosed]
        count[act] = max_count + 1  # still crossing walls after the iteration cap
        return walls, dist_at, exit_at, count
