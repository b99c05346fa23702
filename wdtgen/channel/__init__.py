"""channel stage: traced :class:`~wdtgen.trace.paths.Paths` -> noisy beam-sweep tensors.

``synthesize(paths, rx_device, tx_device, ChannelConfig(), seeds) -> Measurement``;
``link_seeds(run_seed, map_name, tx_index, rx_index)`` derives the per-link seeds;
``path_snr_db`` gives the true beamformed SNR of every traced path.

From a finished store: ``cir(ds, tx, rx)`` / ``cfr(ds, tx, rx, n_subcarriers, bandwidth_hz)``
(channel impulse / OFDM frequency responses, :mod:`.response`) and ``radio_map(ds, tx, what)``
(path gain, RSS, delay spread, angular spread, :mod:`.maps`).
"""

from .config import ChannelConfig
from .maps import RADIO_MAPS, radio_map
from .response import ChannelResponse, cfr, cir, subcarrier_frequencies
from .seeds import link_seeds
from .synthesize import Measurement, beam_gains, path_snr_db, synthesize

__all__ = [
    "RADIO_MAPS",
    "ChannelConfig",
    "ChannelResponse",
    "Measurement",
    "beam_gains",
    "cfr",
    "cir",
    "link_seeds",
    "path_snr_db",
    "radio_map",
    "subcarrier_frequencies",
    "synthesize",
]
