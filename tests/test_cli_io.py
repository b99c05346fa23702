"""Atomic CLI outputs: replace on success, nothing left on failure, normal file permissions."""

from __future__ import annotations

import os
import stat

import pytest

from wdtgen.cli.io import atomic_output
from wdtgen.errors import OutputError


def test_atomic_output_has_plain_file_permissions(tmp_path):
    old = os.umask(0o022)
    try:
        out = tmp_path / "a.png"
        with atomic_output(out) as tmp:
            tmp.write_bytes(b"x")
        assert out.read_bytes() == b"x"
        assert stat.S_IMODE(out.stat().st_mode) == 0o644  # not mkstemp's 0o600
    finally:
        os.umask(old)


def test_atomic_output_leaves_nothing_on_failure(tmp_path):
    out = tmp_path / "b.csv"
    with pytest.raises(RuntimeError), atomic_output(out) as tmp:
        tmp.write_text("half")
        raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(OutputError, match="does not exist"):
        with atomic_output(tmp_path / "missing" / "c.csv"):
            pass
