"""Ray-traced radio maps of one transmitter: path gain, RSS, delay spread, angular spread.

Per receiver, over the stored paths k of the link (isotropic antennas, p_k = |a_k|^2 =
10^(path_gain_db_k / 10)), the definitions of Sionna RT's radio maps and 3GPP TR 38.901:

* ``gain``            G = 10 log10 sum_k p_k [dB] (incoherent sum of the path powers)
* ``rss``             RSS = P_tx + G [dBm], P_tx the store's ``channel.tx_power_dbm``
* ``delay-spread``    RMS delay spread sqrt(sum_k p_k (tau_k - tau_bar)^2 / sum_k p_k),
                      tau_bar = sum_k p_k tau_k / sum_k p_k [s]
* ``angular-spread``  circular RMS spread of the azimuths of arrival,
                      sqrt(-2 ln |sum_k p_k e^{j phi_k} / sum_k p_k|) [deg] (0 for one path,
                      the circular standard deviation; it does not depend on where azimuth wraps)

Links without a stored path (outage) are NaN. Results are ``xarray.DataArray (rx)`` with the
store's receiver coordinates, so :func:`wdtgen.store.lattice` turns them into images.
"""

from __future__ import annotations

import numpy as np

from ..errors import ConfigError

#: name -> (units, long name)
RADIO_MAPS = {
    "gain": ("dB", "path gain (incoherent sum over the stored paths)"),
    "rss": ("dBm", "received signal strength, isotropic antennas"),
    "delay-spread": ("s", "RMS delay spread"),
    "angular-spread": ("deg", "RMS angular spread of the azimuth of arrival (circular)"),
}


def _powers(ds, tx: int) -> np.ndarray:
    g = ds["path_gain_db"].isel(tx=tx).values.astype(np.float64)
    return np.where(np.isfinite(g), 10.0 ** (np.nan_to_num(g, nan=-np.inf) / 10.0), 0.0)


def store_tx_power_dbm(ds) -> float:
    """The store's TX power [dBm] (``channel.tx_power_dbm`` of its configuration)."""
    try:
        return float(ds.attrs["config"]["build"]["channel"]["tx_power_dbm"])
    except (TypeError, KeyError) as exc:
        raise ConfigError(
            "the store records no channel.tx_power_dbm (not a `wdtgen build` store); pass "
            "tx_power_dbm= explicitly"
        ) from exc


def radio_map(ds, tx: int, what: str = "gain", tx_power_dbm: float | None = None):
    """One radio map (module docstring) of transmitter ``tx``: ``xarray.DataArray (rx)``."""
    import xarray as xr

    if what not in RADIO_MAPS:
        raise ConfigError(f"radio map must be one of {', '.join(RADIO_MAPS)}, got {what!r}")
    n_tx = ds.sizes["tx"]
    if isinstance(tx, bool) or not isinstance(tx, int | np.integer) or not 0 <= tx < n_tx:
        raise ConfigError(f"tx must be a transmitter index in 0..{n_tx - 1}, got {tx!r}")
    p = _powers(ds, int(tx))
    total = p.sum(axis=1)
    has = total > 0
    safe = np.where(has, total, 1.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        if what in ("gain", "rss"):
            values = np.where(has, 10.0 * np.log10(safe), np.nan)
            if what == "rss":
                pt = store_tx_power_dbm(ds) if tx_power_dbm is None else float(tx_power_dbm)
                values = values + pt
        elif what == "delay-spread":
            tau = np.nan_to_num(ds["path_delay_s"].isel(tx=int(tx)).values.astype(np.float64))
            mean = (p * tau).sum(axis=1) / safe
            var = (p * (tau - mean[:, None]) ** 2).sum(axis=1) / safe
            values = np.where(has, np.sqrt(np.maximum(var, 0.0)), np.nan)
        else:
            phi = np.radians(
                np.nan_to_num(ds["path_aoa_az_deg"].isel(tx=int(tx)).values.astype(np.float64))
            )
            r = np.abs((p * np.exp(1j * phi)).sum(axis=1)) / safe
            values = np.where(
                has, np.degrees(np.sqrt(-2.0 * np.log(np.clip(r, 1e-300, 1.0)))), np.nan
            )
    units, long_name = RADIO_MAPS[what]
    coords = {k: v for k, v in ds["link_state"].isel(tx=int(tx)).coords.items()}
    return xr.DataArray(
        values,
        dims=("rx",),
        coords=coords,
        name=what.replace("-", "_"),
        attrs={"units": units, "long_name": long_name},
    )
