"""TEST DATA, not product data: tiny synthetic wireless scenes for the PIRL tests and benchmark.

:func:`open_room_scene` is a walled rectangular room (optionally with an interior wall segment)
whose field is analytic: every RX point sees each target in line of sight, the strongest path
arrives from the target's direction with free-space SNR ``snr0_db - 20 log10(d)``; one path, the
others missing (NaN). ``link_state`` is LOS (0) unless ``link_state_fn`` overrides it and
``snr_fn`` may replace the SNR field (e.g. for the best-SNR-direction tests).
"""

from __future__ import annotations


def open_room_scene(*args, **kwargs):
    """:func:`wdtgen.nav.testfield.room_scene` (kept under its old name for the PIRL tests)."""
    from ..nav.testfield import room_scene

    return room_scene(*args, **kwargs)
