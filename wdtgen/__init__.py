"""wdtgen: a wireless digital-twin generator for 28 GHz indoor navigation research.

The package reads top to bottom as the pipeline (see ``docs/architecture.md``)::

    floorplan -> scene -> trace -+
                                 +-> channel -> extract -> store -> pipeline -> nav -> pirl -> study
    antenna ---------------------+
"""

from __future__ import annotations

__version__ = "0.1.0"


def open_dataset(path, allow_incomplete: bool = False, **kwargs):
    """A wdtgen store as an :class:`xarray.Dataset` (see :func:`wdtgen.store.open_dataset`)."""
    from .store import open_dataset as _open

    return _open(path, allow_incomplete=allow_incomplete, **kwargs)


__all__ = ["__version__", "open_dataset"]
