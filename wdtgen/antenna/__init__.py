"""antenna stage: element patterns, arrays, devices and codebooks defined as data.

``load_device(name)`` returns a :class:`Device` (arrays + codebook) from ``antennas/*.toml``;
``list_antennas()`` lists what is registered. Conventions: see :mod:`wdtgen.antenna.array`.
"""

from wdtgen.antenna.array import ArrayGeometry, direction_vectors, wrap_deg
from wdtgen.antenna.device import Codebook, Device
from wdtgen.antenna.element import ElementPattern
from wdtgen.antenna.registry import (
    DEFAULT_RX_DEVICE,
    DEFAULT_TX_DEVICE,
    AntennaEntry,
    antenna_dirs,
    list_antennas,
    load_device,
    load_element,
)

__all__ = [
    "DEFAULT_RX_DEVICE",
    "DEFAULT_TX_DEVICE",
    "AntennaEntry",
    "ArrayGeometry",
    "Codebook",
    "Device",
    "ElementPattern",
    "antenna_dirs",
    "direction_vectors",
    "list_antennas",
    "load_device",
    "load_element",
    "wrap_deg",
]
