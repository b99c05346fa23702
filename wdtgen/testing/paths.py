"""Synthetic :class:`Paths` for tests and benchmarks (no ray tracer needed).

``paths_from_lists`` builds exact path sets from (gain, delay, AoA, AoD) tuples;
``random_indoor_paths`` draws links that resemble indoor 28 GHz channels: a LOS path in free
space (optionally blocked) plus specular-like reflections with 6-25 dB extra loss, delays from
the extra path length, elevations within +-30 deg.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..antenna.array import wrap_deg
from ..constants import SPEED_OF_LIGHT
from ..trace.paths import Paths, link_states


def paths_from_lists(
    links: Sequence[Sequence[Sequence[float]]], max_paths: int | None = None
) -> Paths:
    """Paths from, per link, a list of paths ``(gain, delay_s, aoa_az, aod_az[, aoa_el,
    aod_el[, n_interactions]])``; gain complex (isotropic field transfer), angles [deg].
    Paths are sorted strongest first; the first path of a link counts as LOS unless its
    n_interactions is given."""
    n = len(links)
    k = max_paths or max(1, max((len(p) for p in links), default=1))
    gain = np.zeros((n, k), np.complex64)
    delay, aoa_az, aoa_el, aod_az, aod_el = (np.full((n, k), np.nan) for _ in range(5))
    n_int = np.full((n, k), -1, np.int8)
    valid = np.zeros((n, k), bool)
    for i, plist in enumerate(links):
        rows = sorted(plist, key=lambda r: -abs(r[0]))[:k]
        for j, r in enumerate(rows):
            r = list(r) + [0.0] * (6 - len(r)) if len(r) < 6 else list(r)
            gain[i, j] = r[0]
            delay[i, j], aoa_az[i, j], aod_az[i, j], aoa_el[i, j], aod_el[i, j] = r[1:6]
            n_int[i, j] = int(r[6]) if len(r) > 6 else (0 if j == 0 else 1)
            valid[i, j] = True
    return _assemble(gain, delay, aoa_az, aoa_el, aod_az, aod_el, n_int, valid)


def _assemble(gain, delay, aoa_az, aoa_el, aod_az, aod_el, n_int, valid) -> Paths:
    n, k = gain.shape
    with np.errstate(divide="ignore"):
        gdb = np.where(valid, 20 * np.log10(np.abs(gain.astype(np.complex128))), -np.inf)
    state, strongest = link_states(gdb, n_int, valid)
    f32 = np.float32
    return Paths(
        tx_position=np.zeros(3),
        rx_position=np.zeros((n, 3)),
        gain=gain.astype(np.complex64),
        delay_s=np.where(valid, delay, np.nan),
        aoa_az_deg=np.where(valid, wrap_deg(np.nan_to_num(aoa_az)), np.nan).astype(f32),
        aoa_el_deg=np.where(valid, aoa_el, np.nan).astype(f32),
        aod_az_deg=np.where(valid, wrap_deg(np.nan_to_num(aod_az)), np.nan).astype(f32),
        aod_el_deg=np.where(valid, aod_el, np.nan).astype(f32),
        n_interactions=n_int,
        kinds=np.full((n, k, 1), -1, np.int8),
        points=np.full((n, k, 1, 3), np.nan, np.float32),
        valid=valid,
        link_state=state,
        strongest_n_interactions=strongest,
    )


def random_indoor_paths(
    n_links: int,
    rng: np.random.Generator,
    max_paths: int = 25,
    carrier_hz: float = 28e9,
    distance_m: tuple[float, float] = (2.0, 25.0),
    p_blocked: float = 0.3,
    n_reflections: tuple[int, int] = (4, 25),
) -> Paths:
    """Random indoor-like links: (L, max_paths) Paths, strongest first.

    LOS: free-space gain lambda / (4 pi d), blocked (30-40 dB extra loss, n_interactions 1 so the
    link is NLOS) with probability ``p_blocked``. Reflections: uniform random directions, excess
    path length 0.5-20 m, extra loss 6-25 dB; the AoD/AoA pair is independent (indoor clutter).
    """
    lam = SPEED_OF_LIGHT / carrier_hz
    n, k = n_links, max_paths
    d = rng.uniform(*distance_m, n)
    n_ref = rng.integers(n_reflections[0], n_reflections[1] + 1, n)
    los_az = rng.uniform(-180, 180, n)
    los_el = np.degrees(np.arctan2(rng.uniform(-1.5, 1.5, n), d))
    blocked = rng.random(n) < p_blocked
    extra = rng.uniform(0.5, 20.0, (n, k))
    loss_db = rng.uniform(6, 25, (n, k))
    length = d[:, None] + extra
    gain = lam / (4 * np.pi * length) * 10 ** (-loss_db / 20)
    gain[:, 0] = lam / (4 * np.pi * d) * np.where(blocked, 10 ** (-rng.uniform(30, 40, n) / 20), 1)
    length[:, 0] = d
    phase = np.exp(-2j * np.pi * length / lam)
    aoa_az = rng.uniform(-180, 180, (n, k))
    aod_az = rng.uniform(-180, 180, (n, k))
    aoa_el = rng.uniform(-30, 30, (n, k))
    aod_el = rng.uniform(-30, 30, (n, k))
    aod_az[:, 0], aod_el[:, 0] = los_az, los_el
    aoa_az[:, 0], aoa_el[:, 0] = wrap_deg(los_az + 180), -los_el
    n_int = np.ones((n, k), np.int8)
    n_int[:, 0] = np.where(blocked, 1, 0)
    valid = np.arange(k)[None, :] < (n_ref + 1)[:, None]
    order = np.argsort(-np.where(valid, gain, -1.0), axis=1, kind="stable")

    def take(a):
        return np.take_along_axis(a, order, axis=1)

    gain, length, phase, valid = take(gain), take(length), take(phase), take(valid)
    return _assemble(
        (gain * phase).astype(np.complex64),
        length / SPEED_OF_LIGHT,
        take(aoa_az),
        take(aoa_el),
        take(aod_az),
        take(aod_el),
        np.where(valid, take(n_int), -1).astype(np.int8),
        valid,
    )


def planted_paths(
    n_links: int,
    rng: np.random.Generator,
    n_paths: int = 5,
    distance_m: float = 5.0,
    step_db: float = 3.0,
    delay_step_s: float = 2.1e-9,
    carrier_hz: float = 28e9,
) -> Paths:
    """Well-separated test links: ``n_paths`` paths, AoAs and AoDs 360/n_paths apart (random
    rotation, AoDs permuted), gains ``step_db`` apart starting at free space over
    ``distance_m``, delays ``delay_step_s`` apart (inside the default +-5 sample window),
    elevation 0."""
    lam = SPEED_OF_LIGHT / carrier_hz
    g0 = lam / (4 * np.pi * distance_m)
    sep = 360.0 / n_paths
    links = []
    for _ in range(n_links):
        aoa = rng.uniform(-180, 180) + sep * np.arange(n_paths)
        aod = rng.uniform(-180, 180) + sep * rng.permutation(n_paths)
        phase = np.exp(2j * np.pi * rng.random(n_paths))
        links.append(
            [
                (
                    g0 * 10 ** (-i * step_db / 20) * phase[i],
                    20e-9 + i * delay_step_s,
                    aoa[i],
                    aod[i],
                )
                for i in range(n_paths)
            ]
        )
    return paths_from_lists(links)
