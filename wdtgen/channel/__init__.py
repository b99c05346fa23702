"""channel stage: traced :class:`~wdtgen.trace.paths.Paths` -> noisy beam-sweep tensors.

``synthesize(paths, rx_device, tx_device, ChannelConfig(), seeds) -> Measurement``;
``link_seeds(run_seed, map_name, tx_index, rx_index)`` derives the per-link seeds;
``path_snr_db`` gives the true beamformed SNR of every traced path.
"""

from wdtgen.channel.config import ChannelConfig
from wdtgen.channel.seeds import link_seeds
from wdtgen.channel.synthesize import Measurement, beam_gains, path_snr_db, synthesize

__all__ = [
    "ChannelConfig",
    "Measurement",
    "beam_gains",
    "link_seeds",
    "path_snr_db",
    "synthesize",
]
