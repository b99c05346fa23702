"""Convert a ``Paths`` + ``Estimates`` pair of one unit into the arrays ``write_unit`` stores."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .schema import StoreLayout

if TYPE_CHECKING:  # type-only: reading a store must not import the tracer / estimator stacks
    from ..extract.estimates import Estimates
    from ..trace.paths import Paths


def _fit(arr: np.ndarray, axis: int, size: int, fill) -> np.ndarray:
    """Truncate or pad ``arr`` along ``axis`` to ``size`` with ``fill``."""
    n = arr.shape[axis]
    if n >= size:
        return np.take(arr, np.arange(size), axis=axis)
    pad = [(0, 0)] * arr.ndim
    pad[axis] = (0, size - n)
    return np.pad(arr, pad, constant_values=fill)


def _masked(values: np.ndarray, valid: np.ndarray, dtype, fill) -> np.ndarray:
    return np.where(valid, np.asarray(values), fill).astype(dtype)


def path_vertices(paths: Paths, kinds: np.ndarray) -> np.ndarray:
    """(L, K, D, 3) float32 [m] interaction points of every path, NaN padding.

    Taken from ``paths.points`` when the tracer provides them (NaN where a hop is padding or
    the path invalid); all NaN when the ``Paths`` carries no ``points`` (a tracer without them).
    """
    L, K, D = kinds.shape
    points = getattr(paths, "points", None)
    if points is None:
        return np.full((L, K, D, 3), np.nan, np.float32)
    points = np.asarray(points, np.float32)
    if points.ndim != 4 or points.shape[:2] != (L, K) or points.shape[3] != 3:
        raise ValueError(f"Paths.points has shape {points.shape}, expected ({L}, {K}, D, 3)")
    points = _fit(points, 2, D, np.nan)
    return np.where((kinds >= 0)[..., None], points, np.float32(np.nan))


def unit_arrays(
    paths: Paths, estimates: Estimates, n_path: int = 25, n_est: int = 5, n_hop: int = 6
) -> dict[str, np.ndarray]:
    """The per-unit arrays ``{name: (L, ...)}`` of :data:`wdtgen.store.schema.UNIT_VARIABLES`.

    Paths are already sorted strongest first, so keeping the first ``n_path`` keeps the strongest;
    fewer are padded (NaN / -1). ``path_vertices`` holds the interaction points of the tracer's
    ``Paths.points`` (all NaN when the Paths carries none). ``path_phase_deg`` is the angle of
    the complex gain in (-180, 180]. Padding follows ``paths.valid`` / ``estimates.valid``.
    Interactions beyond ``n_hop`` are an error (the layout's hop dimension is too small),
    never silently dropped.
    """
    L = paths.n_links
    if estimates.n_links != L:
        raise ValueError(f"Paths has {L} links but Estimates has {estimates.n_links}")
    valid = np.asarray(paths.valid, bool)
    kinds = np.where(valid[..., None], np.asarray(paths.kinds), -1).astype(np.int8)
    if kinds.shape[2] > n_hop and np.any(kinds[:, :, n_hop:] >= 0):
        raise ValueError(
            f"paths have up to {kinds.shape[2]} interactions but the store's hop dimension is "
            f"{n_hop}; raise n_hop in the layout"
        )
    gain = np.asarray(paths.gain).astype(np.complex128)
    with np.errstate(divide="ignore"):
        gain_db = np.where(valid, 20.0 * np.log10(np.abs(gain)), np.nan)
    phase = np.degrees(np.angle(gain))
    phase = np.where(phase <= -180.0, phase + 360.0, phase)
    f32, nan = np.float32, np.nan
    per_path = {
        "path_gain_db": gain_db.astype(f32),
        "path_phase_deg": _masked(phase, valid, f32, nan),
        "path_delay_s": _masked(paths.delay_s, valid, f32, nan),
        "path_aoa_az_deg": _masked(paths.aoa_az_deg, valid, f32, nan),
        "path_aoa_el_deg": _masked(paths.aoa_el_deg, valid, f32, nan),
        "path_aod_az_deg": _masked(paths.aod_az_deg, valid, f32, nan),
        "path_aod_el_deg": _masked(paths.aod_el_deg, valid, f32, nan),
        "path_interactions": _masked(paths.n_interactions, valid, np.int8, -1),
    }
    out = {
        "link_state": np.asarray(paths.link_state, np.int8).reshape(L),
        "strongest_interactions": np.asarray(paths.strongest_n_interactions, np.int8).reshape(L),
    }
    for name, arr in per_path.items():
        out[name] = _fit(arr, 1, n_path, -1 if arr.dtype == np.int8 else nan)
    out["path_kinds"] = _fit(_fit(kinds, 2, n_hop, -1), 1, n_path, -1)
    out["path_vertices"] = _fit(_fit(path_vertices(paths, kinds), 2, n_hop, nan), 1, n_path, nan)
    ev = np.asarray(estimates.valid, bool)
    for name in ("snr_db", "aoa_az_deg", "aod_az_deg", "delay_s", "peak_frac"):
        arr = _masked(getattr(estimates, name), ev, f32, nan)
        out[f"est_{name}"] = _fit(arr, 1, n_est, nan)
    return out


def unit_arrays_for_layout(paths: Paths, estimates: Estimates, layout: StoreLayout) -> dict:
    """:func:`unit_arrays` with the path / est / hop sizes of ``layout``."""
    return unit_arrays(paths, estimates, layout.n_path, layout.n_est, layout.n_hop)
