"""wdtgen: a wireless digital-twin generator for 28 GHz indoor navigation research.

The package reads top to bottom as the pipeline (see ``docs/architecture.md``)::

    floorplan -> scene -> trace -> antenna -> channel -> extract -> store -> pipeline -> nav -> pirl
"""

from __future__ import annotations

__version__ = "0.1.0"

__all__ = ["__version__"]
