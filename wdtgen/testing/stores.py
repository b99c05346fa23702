"""Synthetic stores: a physical stand-in for the tracer and the estimator, and small rooms.

:class:`FreeSpaceCompute` replaces the trace -> channel -> extract stages of a build by free
space plus floor / ceiling reflections; :func:`synthetic_build` makes a small rectangular room
around it and :func:`build_synthetic_store` builds its store through the real runner. Used by
the store and runner tests and benchmarks, and to exercise a build end to end without the real
scene / tracer / channel stages. For each link the image method gives up to five
paths between two infinite horizontal planes (floor z = 0, ceiling z = ceiling_m): direct,
floor, ceiling, floor-ceiling and ceiling-floor, with Friis amplitude lambda / (4 pi d), phase
-k d, reflection coefficients per bounce, exact delays and angles. Seeded random blockage (from
the unit's SeedSequence) removes paths so all four link states occur; links beyond max_range_m
are in outage. Estimates are the strongest paths with seeded measurement noise.
"""

from __future__ import annotations

import hashlib
import time
from dataclasses import dataclass

import numpy as np

from ..antenna.array import wrap_deg
from ..constants import SPEED_OF_LIGHT as C0
from ..extract.estimates import Estimates
from ..pipeline.units import Unit, make_units, map_key
from ..store import TIMING_PREFIX, StaticData, StoreLayout, map_attrs, unit_arrays
from ..trace.paths import REFLECTION, Paths, link_states


@dataclass(frozen=True, eq=False)
class FreeSpaceCompute:
    """compute_fn(unit) -> store arrays, for a map with TX ``tx_position (T, 3)`` and RX
    ``rx_position (R, 3)`` [m].

    frequency_hz carrier [Hz]; ceiling_m ceiling height [m]; gamma_floor / gamma_ceiling amplitude
    reflection coefficients; p_block (5,) blockage probability of the direct, floor, ceiling and
    the two double-bounce paths; max_range_m outage distance [m]; snr_offset_db link budget added to
    the path gain to give SNR [dB]; n_path / n_est / n_hop the store's sizes.
    """

    tx_position: np.ndarray
    rx_position: np.ndarray
    frequency_hz: float = 28e9
    ceiling_m: float = 3.0
    gamma_floor: float = -0.6
    gamma_ceiling: float = -0.5
    p_block: tuple[float, ...] = (0.35, 0.5, 0.5, 0.3, 0.3)
    max_range_m: float = 15.0
    snr_offset_db: float = 115.0
    n_path: int = 25
    n_est: int = 5
    n_hop: int = 6

    def paths(self, unit: Unit, rng: np.random.Generator) -> Paths:
        """The traced paths of the unit's links (K = 5 paths, D = 2 hops)."""
        tx = np.asarray(self.tx_position, np.float64)[unit.tx]
        rx = np.asarray(self.rx_position, np.float64)[unit.rx_slice]
        L, H = rx.shape[0], self.ceiling_m
        # image source z, reflection count, unfolded plane levels and real z of hits (TX -> RX)
        recipes = [
            (tx[2], 0, [], []),
            (-tx[2], 1, [0.0], [0.0]),
            (2 * H - tx[2], 1, [H], [H]),
            (2 * H + tx[2], 2, [2 * H, H], [0.0, H]),
            (tx[2] - 2 * H, 2, [-H, 0.0], [H, 0.0]),
        ]
        coef = [1.0, self.gamma_floor, self.gamma_ceiling, self.gamma_floor * self.gamma_ceiling]
        coef.append(coef[-1])
        K, D = len(recipes), 2
        lam = C0 / self.frequency_hz
        k = 2 * np.pi / lam
        gain = np.zeros((L, K), np.complex128)
        delay = np.zeros((L, K))
        ang = np.zeros((4, L, K))
        n_int = np.zeros((L, K), np.int8)
        kinds = np.full((L, K, D), -1, np.int8)
        points = np.full((L, K, D, 3), np.nan, np.float32)
        for p, (sz, n, levels, zs) in enumerate(recipes):
            src = np.array([tx[0], tx[1], sz])
            v = rx - src  # (L, 3) unfolded propagation vector
            d = np.linalg.norm(v, axis=1)
            gain[:, p] = coef[p] * lam / (4 * np.pi * d) * np.exp(-1j * k * d)
            delay[:, p] = d / C0
            horiz = np.hypot(v[:, 0], v[:, 1])
            ang[0, :, p] = np.degrees(np.arctan2(-v[:, 1], -v[:, 0]))  # AoA az: arrives from
            ang[1, :, p] = np.degrees(np.arctan2(-v[:, 2], horiz))  # AoA el
            ang[2, :, p] = np.degrees(np.arctan2(v[:, 1], v[:, 0]))  # AoD az
            ang[3, :, p] = np.degrees(np.arctan2((-1.0) ** n * v[:, 2], horiz))  # AoD el
            n_int[:, p] = n
            for h, (level, z) in enumerate(zip(levels, zs, strict=True)):
                t = (level - src[2]) / v[:, 2]
                points[:, p, h, 0] = src[0] + t * v[:, 0]
                points[:, p, h, 1] = src[1] + t * v[:, 1]
                points[:, p, h, 2] = z
                kinds[:, p, h] = REFLECTION
        dist = np.linalg.norm(rx - tx, axis=1)
        valid = rng.random((L, K)) >= np.asarray(self.p_block)[None, :]
        valid &= (dist <= self.max_range_m)[:, None]
        # sort by received power, strongest (valid) first
        power = np.where(valid, np.abs(gain) ** 2, -1.0)
        order = np.argsort(-power, axis=1, kind="stable")
        take = lambda a: np.take_along_axis(a, order.reshape(order.shape + (1,) * (a.ndim - 2)), 1)  # noqa: E731
        gain, delay, n_int, valid = take(gain), take(delay), take(n_int), take(valid)
        kinds, points = take(kinds), take(points)
        ang = np.stack([take(a) for a in ang])
        nanf = np.where(valid, 1.0, np.nan)
        with np.errstate(divide="ignore"):
            gain_db = np.where(valid, 20 * np.log10(np.abs(gain)), -np.inf)
        state, strongest = link_states(gain_db, n_int, valid)
        return Paths(
            tx_position=tx,
            rx_position=rx,
            gain=np.where(valid, gain, 0).astype(np.complex64),
            delay_s=delay * nanf,
            aoa_az_deg=(ang[0] * nanf).astype(np.float32),
            aoa_el_deg=(ang[1] * nanf).astype(np.float32),
            aod_az_deg=(ang[2] * nanf).astype(np.float32),
            aod_el_deg=(ang[3] * nanf).astype(np.float32),
            n_interactions=np.where(valid, n_int, -1).astype(np.int8),
            kinds=np.where(valid[..., None], kinds, -1).astype(np.int8),
            points=np.where(valid[..., None, None], points, np.nan).astype(np.float32),
            valid=valid,
            link_state=state,
            strongest_n_interactions=strongest,
        )

    def estimates(self, paths: Paths, rng: np.random.Generator) -> Estimates:
        """Noisy estimates of the strongest ``n_est`` paths (SNR sigma 0.5 dB, angles 1 deg; peak
        fraction of a sinc pulse at a random sub-sample offset over the noise floor)."""
        E = self.n_est
        L, K = paths.gain.shape
        idx = np.arange(E)
        take = idx[idx < K]
        valid = np.zeros((L, E), bool)
        valid[:, : take.size] = paths.valid[:, take]
        gdb = np.full((L, E), np.nan)
        gdb[:, : take.size] = np.where(valid[:, : take.size], paths.gain_db[:, take], np.nan)
        snr = gdb + self.snr_offset_db + rng.normal(0.0, 0.5, (L, E))
        valid &= snr > 0.0
        pad = lambda a: np.pad(np.asarray(a, np.float64)[:, take], ((0, 0), (0, E - take.size)))  # noqa: E731
        aoa = wrap_deg(pad(paths.aoa_az_deg) + rng.normal(0.0, 1.0, (L, E)))
        aod = wrap_deg(pad(paths.aod_az_deg) + rng.normal(0.0, 1.0, (L, E)))
        d = pad(paths.delay_s)
        delay = d - np.where(valid[:, :1], d[:, :1], np.nan)
        # peak-to-mean of an 11-tap delay correlation |sinc(d - offset)| over a noise floor
        taps = np.arange(-5, 6)
        offset = rng.uniform(-0.5, 0.5, (L, E))
        floor = 10 ** (-np.nan_to_num(snr, nan=0.0) / 20)
        mag = np.abs(np.sinc(taps - offset[..., None])) + floor[..., None]
        frac = mag.max(axis=-1) / mag.mean(axis=-1)
        f32 = lambda a: np.where(valid, a, np.nan).astype(np.float32)  # noqa: E731
        return Estimates(
            snr_db=f32(snr),
            aoa_az_deg=f32(aoa),
            aod_az_deg=f32(aod),
            delay_s=f32(delay),
            peak_frac=f32(frac),
            valid=valid,
        )

    def __call__(self, unit: Unit) -> dict[str, np.ndarray]:
        rng = unit.rng()
        t0 = time.perf_counter()
        paths = self.paths(unit, rng)
        t1 = time.perf_counter()
        est = self.estimates(paths, rng)
        t2 = time.perf_counter()
        out = unit_arrays(paths, est, self.n_path, self.n_est, self.n_hop)
        out[TIMING_PREFIX + "trace"] = np.float64(t1 - t0)
        out[TIMING_PREFIX + "extract"] = np.float64(t2 - t1)
        return out


@dataclass(frozen=True, eq=False)
class SyntheticBuild:
    """Everything a build needs for a procedural rectangular room with the free-space model."""

    layout: StoreLayout
    static: StaticData
    config: dict
    attrs: dict
    compute: FreeSpaceCompute

    def units(self) -> list[Unit]:
        lay = self.layout
        return make_units(
            lay.n_tx, lay.n_rx, lay.rx_per_unit, self.attrs["map_name"], self.attrs["seed"]
        )


def synthetic_build(
    room_m: tuple[float, float] = (6.0, 4.5),
    n_tx: int = 2,
    rx_spacing_m: float = 0.3,
    rx_per_unit: int = 64,
    seed: int = 7,
    name: str = "synth-room",
    n_path: int = 8,
    n_hop: int = 3,
) -> SyntheticBuild:
    """A small rectangular room (5 cm grid with a border), its RX lattice and nav grid, TXs placed
    on free floor reproducibly from ``seed``, and a :class:`FreeSpaceCompute` for it."""
    from ..floorplan.grids import RxGridConfig, nav_grid, rx_grid
    from ..floorplan.model import Floorplan, with_border

    res = 0.05
    rows, cols = int(round(room_m[1] / res)) + 2, int(round(room_m[0] / res)) + 2
    free = np.zeros((rows, cols), bool)
    free[1:-1, 1:-1] = True
    recipe = f"synthetic_build:{room_m}:{name}".encode()
    fp = Floorplan(
        with_border(free),
        res,
        (0.0, 0.0),
        name,
        f"procedural:{name}",
        hashlib.sha256(recipe).hexdigest(),
    )
    grid = rx_grid(fp, RxGridConfig(spacing_m=rx_spacing_m))
    nav = nav_grid(fp)
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence([seed, map_key(name)])))
    pick = rng.choice(len(grid), size=n_tx, replace=False)
    tx = grid.positions[np.sort(pick)].copy()
    tx[:, 2] = 2.0  # above the receivers (1.5 m): no zero-length link
    compute = FreeSpaceCompute(tx, grid.positions, n_path=n_path, n_hop=n_hop)
    layout = StoreLayout(
        n_tx=n_tx,
        n_rx=len(grid),
        floor_shape=fp.shape,
        nav_shape=nav.free.shape,
        n_path=n_path,
        n_hop=n_hop,
        rx_per_unit=rx_per_unit,
    )
    config = {
        "map": name,
        "room_m": list(room_m),
        "rx": {"spacing_m": rx_spacing_m},
        "model": {
            "kind": "free-space+floor/ceiling",
            "frequency_hz": compute.frequency_hz,
            "ceiling_m": compute.ceiling_m,
        },
        "store": {"n_path": n_path, "n_hop": n_hop, "rx_per_unit": rx_per_unit},
        "seed": seed,
    }
    return SyntheticBuild(
        layout=layout,
        static=StaticData.from_stages(fp, grid, nav, tx),
        config=config,
        attrs=map_attrs(fp, seed),
        compute=compute,
    )


def build_synthetic_store(
    path, build: SyntheticBuild, workers: int = 1, scheduler=None, overwrite: bool = False
):
    """:func:`~wdtgen.pipeline.orchestrate.run_build` of a :class:`SyntheticBuild` (no progress
    bar); returns the :class:`~wdtgen.pipeline.runner.RunReport`."""
    from ..pipeline.orchestrate import run_build

    summary = run_build(
        path,
        build.layout,
        build.config,
        build.attrs,
        build.static,
        build.compute,
        units=build.units(),
        workers=workers,
        scheduler=scheduler,
        overwrite=overwrite,
        progress=False,
    )
    return summary.report
