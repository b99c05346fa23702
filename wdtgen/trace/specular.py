"""Specular paths of the Embree engine: exact 2D image method + analytic floor/ceiling unfolding.

For one TX and a block of receivers, per wall order ``m = 0 .. max_reflections``:

1. 2D candidates: LOS (m = 0) for every receiver; otherwise every discovered wall sequence is
   solved exactly for all receivers at once (``image2d.solve``: reflection points, containment).
2. Occlusion: every leg of every 2D candidate is an Embree occlusion query (last leg first, then
   the others on the survivors). Walls span floor to ceiling, so the answer holds for all vertical
   variants of the 2D path. With ``transmission`` a leg may cross walls instead (``crossings``).
3. Vertical unfolding: a 2D path of length ``L2`` with ``k = 0 .. max_reflections - m`` floor /
   ceiling bounces is a straight line in the unfolded (s, z) plane from ``z_tx`` to the RX image
   height ``z_k`` (two images for k >= 1, floor-first and ceiling-first; see ``image_height``). Its
   length is ``sqrt(L2^2 + (z_k - z_tx)^2)``, every leg has the same elevation, the bounce at
   unfolded height ``-cH`` (floor-first) or ``cH`` (ceiling-first) sits at arclength
   ``s = L2 (h - z_tx) / (z_k - z_tx)``, and wall points get the folded height of the line.
4. Field: free-space spreading over the unfolded length times the polarisation transfer through
   the slab coefficients of every interaction at its 3D incidence angle (``cos = cos_2d L2 / s``
   on walls, ``|z_k - z_tx| / s`` on the floor and ceiling). ``polarization="jones"`` tracks the
   field vector through the interactions in path order (``field.jones_gain``), which needs the
   ordering of step 5 for every candidate; ``"te-tm"`` multiplies TE wall and TM floor/ceiling
   coefficients (``field.py``).
5. Interactions in path order: wall, floor/ceiling and transmission points sorted by arclength;
   each (m, k, image) variant becomes a :class:`PathGroup` whose points and directions are handed
   to ``assemble.py`` for the kept paths. In strict mode every candidate is checked
   (``checks.py``).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from . import field
from .assemble import Detail, PathGroup
from .checks import FLOOR_CODE, check_reflection_paths, facet_normals
from .geometry import Geometry, WallRays, crossing_heights, fold_height, image_height
from .image2d import images, solve
from .paths import REFLECTION, TRANSMISSION

#: Paths shorter than this (an RX on top of the TX) are dropped [m].
_MIN_LENGTH_M = 1e-9


@dataclass(frozen=True, eq=False)
class Base2D:
    """Valid 2D paths of one wall order m: rx (N,) int64 receiver index, walls (N, m) int64,
    chain (N, m + 2, 2) [m] TX, reflection points, RX; leg_len (N, m + 1) [m]; l2 (N,) [m];
    cos2d (N, m) |cos| of the horizontal incidence angle at each wall; transmissions: tr_walls
    (N, T) int64 (-1 pad) walls crossed, tr_s (N, T) [m] their arclength along the 2D path,
    tr_exit_s (N, T) [m] where the path leaves that obstacle again, tr_cos2d (N, T) horizontal
    |cos| at each crossing."""

    rx: np.ndarray
    walls: np.ndarray
    chain: np.ndarray
    leg_len: np.ndarray
    l2: np.ndarray
    cos2d: np.ndarray
    tr_walls: np.ndarray
    tr_s: np.ndarray
    tr_exit_s: np.ndarray
    tr_cos2d: np.ndarray


def paths_2d(
    geom: Geometry,
    rays: WallRays,
    tx: np.ndarray,
    rx: np.ndarray,
    seq: np.ndarray | None,
    max_transmissions: int,
) -> Base2D:
    """Steps 1-2 for one wall order: ``seq (S, m)`` (None for LOS), ``rx (L, 3)``."""
    tx_xy, rx_xy = tx[:2], rx[:, :2]
    if seq is None:
        m = 0
        rx_idx = np.arange(len(rx), dtype=np.int64)
        walls = np.zeros((len(rx), 0), dtype=np.int64)
        pts = np.zeros((len(rx), 0, 2))
    else:
        m = seq.shape[1]
        img, ok = images(tx_xy, seq, geom.a, geom.n)
        seq = seq[ok]
        s_idx, rx_idx, pts = solve(seq, img[ok], geom.a, geom.u, geom.n, geom.length, rx_xy)
        walls = seq[s_idx].astype(np.int64)
    n = len(rx_idx)
    chain = np.empty((n, m + 2, 2))
    chain[:, 0] = tx_xy
    chain[:, 1 : m + 1] = pts
    chain[:, m + 1] = rx_xy[rx_idx]

    t_max = max_transmissions
    tr_walls = np.full((n, t_max), -1, dtype=np.int64)
    tr_s = np.full((n, t_max), np.inf)
    tr_exit = np.full((n, t_max), np.inf)
    alive = np.ones(n, dtype=bool)
    if t_max == 0:
        for leg in [m, *range(m)]:
            idx = np.flatnonzero(alive)
            occ = rays.occluded_legs(chain, leg, idx)  # (read in place, no gathers)
            alive[idx[occ]] = False
    else:
        tr_count = np.zeros(n, dtype=np.int64)
        leg_start = np.zeros(n)
        for leg in range(m + 1):
            idx = np.flatnonzero(alive)
            cw, cd, ce, cc = rays.crossings(chain[idx, leg], chain[idx, leg + 1], t_max)
            total = tr_count[idx] + cc
            bad = total > t_max
            alive[idx[bad]] = False
            for c in range(t_max):
                has = (cc > c) & ~bad
                rows = idx[has]
                slot = tr_count[rows] + c
                tr_walls[rows, slot] = cw[has, c]
                tr_s[rows, slot] = leg_start[rows] + cd[has, c]
                tr_exit[rows, slot] = leg_start[rows] + ce[has, c]
            tr_count[idx[~bad]] = total[~bad]
            seg = chain[:, leg + 1] - chain[:, leg]
            leg_start = leg_start + np.hypot(seg[:, 0], seg[:, 1])
    keep = np.flatnonzero(alive)
    rx_idx, walls, chain = rx_idx[keep], walls[keep], chain[keep]
    tr_walls, tr_s, tr_exit = tr_walls[keep], tr_s[keep], tr_exit[keep]

    seg = chain[:, 1:] - chain[:, :-1]
    leg_len = np.hypot(seg[:, :, 0], seg[:, :, 1])
    l2 = np.zeros(len(keep))
    for j in range(m + 1):
        l2 = l2 + leg_len[:, j]
    with np.errstate(invalid="ignore", divide="ignore"):
        unit = seg / leg_len[:, :, None]
    cos2d = np.abs((unit[:, :m] * geom.n[walls]).sum(axis=2))
    tr_cos2d = np.zeros(tr_walls.shape)
    if t_max:
        # Horizontal incidence at each crossing: direction of the leg holding it.
        s_end = np.cumsum(leg_len, axis=1)
        for c in range(t_max):
            has = tr_walls[:, c] >= 0
            leg = np.minimum((tr_s[:, c : c + 1] > s_end).sum(axis=1), m)
            d = unit[np.arange(len(keep)), leg]
            w = np.where(has, tr_walls[:, c], 0)
            tr_cos2d[:, c] = np.where(has, np.abs((d * geom.n[w]).sum(axis=1)), 0.0)
    return Base2D(rx_idx, walls, chain, leg_len, l2, cos2d, tr_walls, tr_s, tr_exit, tr_cos2d)


def variant_group(
    geom: Geometry,
    tx: np.ndarray,
    rx: np.ndarray,
    base: Base2D,
    k: int,
    up: bool,
    depth: int,
    strict: bool,
    polarization: str = "jones",
) -> PathGroup:
    """Steps 3-5: the (k, up) vertical variant of the 2D paths ``base`` as a :class:`PathGroup`."""
    h = geom.height_m
    m = base.walls.shape[1]
    zt = float(tx[2])
    z_img = image_height(rx[base.rx, 2], k, up, h)
    dz = z_img - zt
    s_tot = np.sqrt(base.l2**2 + dz**2)
    if k:
        heights, codes = crossing_heights(k, up, h)
    else:
        heights, codes = np.zeros(0), np.zeros(0, dtype=np.int64)
    ok = s_tot > _MIN_LENGTH_M  # an RX on the TX has no direct path
    if k and (base.tr_walls >= 0).any():
        # No floor or ceiling inside an obstacle: a bounce between entering and leaving one.
        with np.errstate(divide="ignore", invalid="ignore"):
            s_c = base.l2[:, None] * (heights[None, :] - zt) / dz[:, None]
        inside = (s_c[:, :, None] > base.tr_s[:, None, :]) & (
            s_c[:, :, None] < base.tr_exit_s[:, None, :]
        )
        ok &= ~inside.any(axis=(1, 2))
    if not ok.all():
        keep = np.flatnonzero(ok)
        base = Base2D(*(getattr(base, f.name)[keep] for f in fields(Base2D)))
        dz, s_tot = dz[keep], s_tot[keep]
    hf = base.l2 / s_tot
    vf = np.abs(dz) / s_tot

    def build(idx: np.ndarray):
        c2 = base.chain[idx]
        n = len(idx)
        l2, d_z, s = base.l2[idx], dz[idx], s_tot[idx]
        s_wall = np.cumsum(base.leg_len[idx, :m], axis=1)
        safe_l2 = np.where(l2 > 0, l2, 1.0)
        z_wall = fold_height(zt + d_z[:, None] * s_wall / safe_l2[:, None], h)
        s_all = [s_wall]
        code_all = [base.walls[idx]]
        z_all = [z_wall]
        kind_all = [np.full((n, m), REFLECTION, dtype=np.int8)]
        xy_s = []
        if k:
            with np.errstate(divide="ignore", invalid="ignore"):
                s_c = l2[:, None] * (heights[None, :] - zt) / d_z[:, None]
            s_all.append(s_c)
            code_all.append(np.broadcast_to(codes, (n, k)))
            z_all.append(np.broadcast_to(np.where(codes == FLOOR_CODE, 0.0, h), (n, k)))
            kind_all.append(np.full((n, k), REFLECTION, dtype=np.int8))
            xy_s.append(s_c)
        tr = base.tr_walls[idx]
        n_tr = int((tr >= 0).sum(axis=1).max(initial=0))
        if n_tr:
            s_t = np.where(tr[:, :n_tr] >= 0, base.tr_s[idx, :n_tr], np.inf)
            s_all.append(s_t)
            code_all.append(np.where(tr[:, :n_tr] >= 0, tr[:, :n_tr], -9))
            s_fin = np.where(np.isfinite(s_t), s_t, 0.0)
            z_all.append(fold_height(zt + d_z[:, None] * s_fin / safe_l2[:, None], h))
            kind_all.append(np.where(tr[:, :n_tr] >= 0, TRANSMISSION, -1).astype(np.int8))
            xy_s.append(s_t)
        s_cat = np.concatenate(s_all, axis=1)
        order = np.argsort(s_cat, axis=1, kind="stable")
        # xy of each interaction: wall points are in the chain, others interpolated on the legs.
        xy_parts = [c2[:, 1 : m + 1]]
        for sv in xy_s:
            xy_parts.append(_point_at(c2, base.leg_len[idx], sv))
        xy = np.concatenate(xy_parts, axis=1)
        z = np.concatenate(z_all, axis=1)
        pts = np.concatenate([xy, z[:, :, None]], axis=2)
        pts = np.take_along_axis(pts, order[:, :, None], axis=1)
        code = np.take_along_axis(np.concatenate(code_all, axis=1), order, axis=1)
        kinds = np.take_along_axis(np.concatenate(kind_all, axis=1), order, axis=1)
        pts[kinds < 0] = np.nan
        h0 = _unit2(c2[:, 1] - c2[:, 0])
        hl = _unit2(c2[:, -2] - c2[:, -1])
        hfi, vz = l2 / s, d_z / s
        aod = np.concatenate([h0 * hfi[:, None], vz[:, None]], axis=1)
        aoa = np.concatenate([hl * hfi[:, None], (-vz * (-1.0) ** k)[:, None]], axis=1)
        return pts, code, kinds, aod, aoa

    if polarization == "jones":
        # Full polarisation tracking needs the interactions in path order for every candidate.
        every = build(np.arange(len(base.rx)))
        _, code_all, kinds_all, aod_all, _ = every
        gain = field.jones_gain(
            geom, aod_all, facet_normals(geom, code_all), code_all, kinds_all, s_tot
        )
    else:
        gain = field.free_space(geom, s_tot) * _scalar_coefficients(geom, base, k, codes, hf, vf)
        every = None

    def materialize(idx: np.ndarray) -> Detail:
        if every is not None:
            pts, _, kinds, aod, aoa = (x[idx] for x in every)
        else:
            pts, _, kinds, aod, aoa = build(idx)
        n_int = (kinds >= 0).sum(axis=1).astype(np.int8)
        return Detail(n_int, kinds, pts, aod, aoa)

    if strict and len(base.rx):
        idx = np.arange(len(base.rx))
        pts, code, kinds, _, _ = build(idx)
        refl = kinds == REFLECTION
        rx_pt = np.broadcast_to(rx[base.rx][:, None], pts.shape)
        pts = np.where((kinds < 0)[:, :, None], rx_pt, pts)  # pads collapse onto the RX
        chain = np.concatenate(
            [np.broadcast_to(tx, (len(idx), 1, 3)), pts, rx[base.rx][:, None]], axis=1
        )
        check_reflection_paths(geom, chain, np.where(refl, code, -9), kinds)
    n_int = (m + k + (base.tr_walls >= 0).sum(axis=1)).astype(np.int8)
    return PathGroup(
        link=base.rx, gain=gain, length_m=s_tot, n_interactions=n_int, materialize=materialize
    )


def _scalar_coefficients(geom, base, k, codes, hf, vf) -> np.ndarray:
    """First-order polarisation: TE slab coefficients on walls, TM on floor and ceiling."""
    coef = field.product(field.wall_reflection(geom, base.walls, base.cos2d * hf[:, None]))
    if k:
        r_f = field.floor_reflection(geom, vf)
        r_c = field.ceiling_reflection(geom, vf)
        for code in codes:
            coef = coef * (r_f if code == FLOOR_CODE else r_c)
    has_tr = base.tr_walls >= 0
    if has_tr.any():
        t = field.wall_transmission(
            geom, np.where(has_tr, base.tr_walls, 0), base.tr_cos2d * hf[:, None]
        )
        coef = coef * field.product(np.where(has_tr, t, 1.0))
    return coef


def _unit2(v: np.ndarray) -> np.ndarray:
    nrm = np.hypot(v[:, 0], v[:, 1])
    return np.where(nrm[:, None] > 0, v / np.where(nrm > 0, nrm, 1.0)[:, None], 0.0)


def _point_at(chain: np.ndarray, leg_len: np.ndarray, s: np.ndarray) -> np.ndarray:
    """2D points (n, q, 2) at arclengths ``s (n, q)`` along polylines ``chain (n, m + 2, 2)``."""
    n, q = s.shape
    m1 = leg_len.shape[1]
    s_end = np.cumsum(leg_len, axis=1)
    s_fin = np.where(np.isfinite(s), s, 0.0)
    leg = np.minimum((s_fin[:, :, None] > s_end[:, None, :]).sum(axis=2), m1 - 1)
    s_start = np.where(leg > 0, np.take_along_axis(s_end, np.maximum(leg - 1, 0), axis=1), 0.0)
    p0 = np.take_along_axis(chain, leg[:, :, None], axis=1)
    p1 = np.take_along_axis(chain, leg[:, :, None] + 1, axis=1)
    ll = np.take_along_axis(leg_len, leg, axis=1)
    f = np.where(ll > 0, (s_fin - s_start) / np.where(ll > 0, ll, 1.0), 0.0)
    return p0 + f[:, :, None] * (p1 - p0)


def specular_groups(
    geom: Geometry,
    rays: WallRays,
    tx: np.ndarray,
    rx: np.ndarray,
    sequences: list[np.ndarray],
    max_reflections: int,
    max_transmissions: int,
    depth: int,
    strict: bool,
    polarization: str = "jones",
) -> list[PathGroup]:
    """All specular (and transmitted) path groups of one TX to the receivers ``rx (L, 3)``."""
    groups = []
    for m in range(max_reflections + 1):
        seq = None if m == 0 else sequences[m - 1]
        if seq is not None and len(seq) == 0:
            continue
        base = paths_2d(geom, rays, tx, rx, seq, max_transmissions)
        for k in range(max_reflections - m + 1):
            for up in (False, True) if k else (False,):
                groups.append(variant_group(geom, tx, rx, base, k, up, depth, strict, polarization))
    return groups
