"""Shared fixtures: where the read-only shared data lives (skip cleanly when absent)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def _shared_data() -> Path | None:
    env = os.environ.get("WDTGEN_MAPS_DIR")
    candidates = [Path(env).parent] if env else []
    candidates.append(REPO.parent / "shared" / "data")
    for c in candidates:
        if (c / "gibson-topdown").is_dir():
            return c
    return None


@pytest.fixture(scope="session")
def shared_data() -> Path:
    d = _shared_data()
    if d is None:
        pytest.skip(
            "shared Gibson data absent (set WDTGEN_MAPS_DIR=.../gibson-topdown or place "
            "../shared/data beside the checkout); these maps are not redistributed with wdtgen"
        )
    return d


@pytest.fixture(scope="session")
def bowlus(shared_data):
    from wdtgen.floorplan import read_topdown

    return read_topdown(shared_data / "gibson-topdown" / "Bowlus.glb_topdownmap.out")
