"""Reference engine: exhaustive 3D image method with brute-force occlusion (slow; small scenes).

Obviously correct by construction, independent of the Embree engine's discovery, 2D reduction and
vertical unfolding; the tests check that both engines agree. Steps, per TX:

1. Facets: every wall (a vertical plane, bounded by its segment and 0 <= z <= H), the floor
   (z = 0) and the ceiling (z = H), both bounded by the free region.
2. Every facet sequence of length 0 .. ``max_reflections`` without immediate repeats
   ((W + 2) (W + 1)^(m - 1) sequences of order m); the 3D images of the TX across the facet planes.
3. For all receivers at once, back-track from the RX to the images: each intersection must lie
   strictly between the current point and the image, in front of the facet, and inside it.
4. Occlusion by brute force: a leg is blocked when its horizontal projection properly crosses a
   wall segment (walls span floor to ceiling). With ``transmission``, crossings of a wall's free
   face count as transmissions (at most ``max_transmissions`` per path) instead.
5. Field from the 3D points (``field.jones_gain``, or the scalar TE-on-walls / TM-on-floor model
   with ``polarization="te-tm"``; slab coefficients at the 3D incidence angles).
6. Diffracted paths (one or two edges anywhere in the chain of facets) by the exhaustive search
   of ``reference_diffraction.py``: numeric Fermat roots on the edges, numpy field.
"""

from __future__ import annotations

import itertools

import numpy as np

from . import field
from .assemble import Detail, PathGroup, assemble
from .checks import (
    CEILING_CODE,
    FLOOR_CODE,
    check_reflection_paths,
    facet_normals,
)
from .config import OCCLUSION_EPS_M, SIDE_EPS_M, TraceConfig
from .geometry import Geometry
from .paths import REFLECTION, TRANSMISSION, Paths
from .reference_diffraction import diffraction_groups_reference
from .reference_roots import backtrack


def segment_crossings(
    geom: Geometry, p: np.ndarray, q: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Brute force: (N, W) bool "segment p -> q (N, 2) properly crosses wall w" (ends trimmed by
    ``OCCLUSION_EPS_M``) and the (N, W) crossing parameter along p -> q in [0, 1]."""
    r = q - p
    length = np.hypot(r[:, 0], r[:, 1])
    s = geom.b - geom.a
    den = r[:, None, 0] * s[None, :, 1] - r[:, None, 1] * s[None, :, 0]
    ap = geom.a[None] - p[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (ap[..., 0] * s[None, :, 1] - ap[..., 1] * s[None, :, 0]) / den
        u = (ap[..., 0] * r[:, None, 1] - ap[..., 1] * r[:, None, 0]) / den
        eps = OCCLUSION_EPS_M / length[:, None]
    hit = (den != 0) & (t > eps) & (t < 1.0 - eps) & (u >= 0.0) & (u <= 1.0)
    hit &= (length > 2.0 * OCCLUSION_EPS_M)[:, None]
    return hit, t


def occluded_brute(geom: Geometry, p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """(N,) bool: segment p -> q (N, 2) crosses any wall (brute force over all walls)."""
    if len(p) == 0:
        return np.zeros(0, dtype=bool)
    return segment_crossings(geom, p, q)[0].any(axis=1)


def _planes(geom: Geometry) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Facet codes (F,), a point on each facet plane (F, 3), unit normals (F, 3) into the room."""
    w = geom.n_walls
    codes = np.concatenate([np.arange(w), [FLOOR_CODE, CEILING_CODE]])
    p0 = np.zeros((w + 2, 3))
    p0[:w, :2] = geom.a
    p0[w + 1, 2] = geom.height_m
    return codes, p0, facet_normals(geom, codes)


def trace_reference(
    scene, geom: Geometry, tx: np.ndarray, rx: np.ndarray, cfg: TraceConfig
) -> Paths:
    """Steps 1-5 of the module docstring; same output contract as the Embree engine."""
    del scene
    codes, p0, nrm = _planes(geom)
    n_fac = len(codes)
    depth = cfg.max_depth
    n_tr = cfg.max_transmissions if cfg.transmission else 0
    groups = []
    for m in range(cfg.max_reflections + 1):
        for seq in itertools.product(range(n_fac), repeat=m):
            if any(seq[j] == seq[j + 1] for j in range(m - 1)):
                continue
            g = _sequence_group(
                geom,
                tx,
                rx,
                np.array(seq, dtype=np.int64),
                codes,
                p0,
                nrm,
                n_tr,
                depth,
                cfg.polarization,
                cfg.strict,
            )
            if g is not None:
                groups.append(g)
    if cfg.diffraction:
        groups += diffraction_groups_reference(
            geom,
            tx,
            rx,
            cfg.max_reflections,
            cfg.max_diffractions,
            depth,
            codes,
            p0,
            nrm,
            lambda p, q: occluded_brute(geom, p, q),
            cfg.strict,
        )
    return assemble(
        groups, tx, rx, cfg.max_paths, depth, cfg.outage_threshold_db, cfg.diffraction_range_db
    )


def _sequence_group(geom, tx, rx, seq, codes, p0, nrm, n_tr, depth, polarization, strict):
    m = len(seq)
    # Step 2: images.
    img = [tx]
    for f in seq:
        d = (img[-1] - p0[f]) @ nrm[f]
        if d <= SIDE_EPS_M:
            return None
        img.append(img[-1] - 2.0 * d * nrm[f])
    # Step 3: back-track all receivers.
    imgs = np.broadcast_to(np.asarray(img)[None], (len(rx), m + 1, 3))
    pts, ok = backtrack(geom, rx, imgs, seq, codes, p0, nrm)
    idx = np.flatnonzero(ok)
    if len(idx) == 0:
        return None
    chain = np.concatenate([np.broadcast_to(tx, (len(idx), 1, 3)), pts[idx], rx[idx, None]], axis=1)
    # Step 4: occlusion / transmissions per leg.
    alive = np.ones(len(idx), dtype=bool)
    tr_wall = [[] for _ in range(len(idx))]
    tr_pt = [[] for _ in range(len(idx))]
    for leg in range(m + 1):
        a, b = chain[:, leg, :2], chain[:, leg + 1, :2]
        hit, t = segment_crossings(geom, a, b)
        if n_tr == 0:
            alive &= ~hit.any(axis=1)
            continue
        r = b - a
        front = hit & ((r @ geom.n.T) < 0)
        for i in np.flatnonzero(alive & front.any(axis=1)):
            ws = np.flatnonzero(front[i])
            ws = ws[np.argsort(t[i, ws], kind="stable")]
            for w in ws:
                tr_wall[i].append(int(w))
                tr_pt[i].append(chain[i, leg] + t[i, w] * (chain[i, leg + 1] - chain[i, leg]))
            if len(tr_wall[i]) > n_tr:
                alive[i] = False
    alive &= np.linalg.norm(np.diff(chain, axis=1), axis=2).sum(axis=1) > 1e-9  # RX on the TX
    keep = np.flatnonzero(alive)
    if len(keep) == 0:
        return None
    chain = chain[keep]
    link = idx[keep]
    # Step 5: field from the 3D chain.
    legs = np.diff(chain, axis=1)
    leg_len = np.linalg.norm(legs, axis=2)
    length = np.zeros(len(keep))
    for j in range(m + 1):
        length = length + leg_len[:, j]
    unit = legs / leg_len[:, :, None]
    fac = codes[seq]
    coef = np.ones(len(keep), dtype=np.complex128)
    for j, code in enumerate(fac):
        cos = np.abs(unit[:, j] @ nrm[seq[j]])
        if code >= 0:
            r = field.wall_reflection(geom, np.full(len(keep), code), cos)
        elif code == FLOOR_CODE:
            r = field.floor_reflection(geom, cos)
        else:
            r = field.ceiling_reflection(geom, cos)
        coef = coef * r
    n_int = np.full(len(keep), m, dtype=np.int64)
    kinds = np.full((len(keep), depth), -1, dtype=np.int8)
    points = np.full((len(keep), depth, 3), np.nan)
    facet = np.full((len(keep), depth), -9, dtype=np.int64)
    for row, i in enumerate(keep):
        # Interactions in path order: transmissions sit on the legs between reflections.
        items = [(j, 0.0, REFLECTION, chain[row, j + 1], fac[j]) for j in range(m)]
        for w, pt in zip(tr_wall[i], tr_pt[i], strict=True):
            leg = _leg_of(chain[row], pt)
            s = np.linalg.norm(pt[:2] - chain[row, leg, :2])
            items.append((leg, s - 1e9, TRANSMISSION, pt, w))
            d = unit[row, leg]
            coef[row] *= field.wall_transmission(
                geom, np.array([w]), np.array([abs(d[:2] @ geom.n[w])])
            )[0]
        # Sort: by leg (a reflection ends leg j, transmissions on leg j come before it).
        items.sort(key=lambda it: (it[0], it[1]))
        for c, it in enumerate(items):
            kinds[row, c], points[row, c], facet[row, c] = it[2], it[3], it[4]
        n_int[row] = len(items)
    aod = unit[:, 0]
    if polarization == "jones":
        gain = field.jones_gain(geom, aod, facet_normals(geom, facet), facet, kinds, length)
    else:
        gain = field.free_space(geom, length) * coef
    aoa = -unit[:, -1]

    def materialize(sel: np.ndarray) -> Detail:
        return Detail(n_int[sel].astype(np.int8), kinds[sel], points[sel], aod[sel], aoa[sel])

    group = PathGroup(
        link=link,
        gain=gain,
        length_m=length,
        n_interactions=n_int.astype(np.int8),
        materialize=materialize,
    )
    if strict:
        pts = np.where((kinds < 0)[:, :, None], rx[link][:, None], points)
        chain = np.concatenate(
            [np.broadcast_to(tx, (len(link), 1, 3)), pts, rx[link][:, None]], axis=1
        )
        check_reflection_paths(geom, chain, facet, kinds)
    return group


def _leg_of(chain: np.ndarray, pt: np.ndarray) -> int:
    """Index of the leg of ``chain (m + 2, 3)`` that contains the point ``pt`` (3,)."""
    best, best_d = 0, np.inf
    for j in range(len(chain) - 1):
        a, b = chain[j], chain[j + 1]
        ab = b - a
        t = np.clip((pt - a) @ ab / (ab @ ab), 0.0, 1.0)
        d = np.linalg.norm(a + t * ab - pt)
        if d < best_d:
            best, best_d = j, d
    return best
