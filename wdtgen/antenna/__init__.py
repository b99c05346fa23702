"""antenna stage: element patterns, arrays, devices and codebooks defined as data.

``load_device(name)`` returns a :class:`Device` (arrays + codebook) from ``antennas/*.toml``;
``list_antennas()`` lists what is registered. Conventions: see :mod:`wdtgen.antenna.array`.
"""

from .array import ArrayGeometry, direction_vectors, wrap_deg
from .device import Codebook, Device
from .element import ElementPattern
from .registry import (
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
