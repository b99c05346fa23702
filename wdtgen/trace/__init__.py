"""trace stage: Scene + TX + RX -> :class:`Paths` (image method, Embree visibility, UTD, states)."""

from .checks import StrictCheckError
from .config import TraceConfig
from .engine import Tracer, trace
from .paths import (
    DIFFRACTION,
    LOS,
    NLOS1,
    NLOS2,
    OUTAGE,
    REFLECTION,
    TRANSMISSION,
    Paths,
    link_states,
)

__all__ = [
    "DIFFRACTION",
    "LOS",
    "NLOS1",
    "NLOS2",
    "OUTAGE",
    "REFLECTION",
    "TRANSMISSION",
    "Paths",
    "StrictCheckError",
    "TraceConfig",
    "Tracer",
    "link_states",
    "trace",
]
