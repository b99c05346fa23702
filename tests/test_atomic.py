"""wdtgen.atomic: replaced on success, nothing left on failure, plain file permissions."""

from __future__ import annotations

import os
import stat

import pytest

from wdtgen.atomic import atomic_path, remove_stale_temporaries, writable_folder
from wdtgen.errors import MapNotFoundError, OutputError


def test_file_gets_plain_permissions_and_replaces_the_old_one(tmp_path):
    old = os.umask(0o022)
    try:
        out = tmp_path / "a.png"
        out.write_bytes(b"old")
        with atomic_path(out) as tmp:
            assert tmp.parent == tmp_path and tmp.suffix == ".png" and tmp.exists()
            assert out.read_bytes() == b"old"  # readers see the old file until the end
            tmp.write_bytes(b"x")
        assert out.read_bytes() == b"x"
        assert stat.S_IMODE(out.stat().st_mode) == 0o644  # not mkstemp's 0o600
    finally:
        os.umask(old)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.png"]


def test_failure_leaves_nothing_and_keeps_the_old_file(tmp_path):
    out = tmp_path / "b.csv"
    with pytest.raises(RuntimeError), atomic_path(out) as tmp:
        tmp.write_text("half")
        raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []
    out.write_text("kept")
    with pytest.raises(KeyboardInterrupt), atomic_path(out) as tmp:
        tmp.write_text("half")
        raise KeyboardInterrupt
    assert [p.name for p in tmp_path.iterdir()] == ["b.csv"] and out.read_text() == "kept"


def test_errors_say_what_could_not_be_written(tmp_path):
    with pytest.raises(OutputError, match="does not exist"):
        with atomic_path(tmp_path / "missing" / "c.csv"):
            pass
    with pytest.raises(OutputError, match=r"cannot write .*d\.csv"):  # an OSError while writing
        with atomic_path(tmp_path / "d.csv"):
            raise PermissionError("disk says no")
    with pytest.raises(MapNotFoundError):  # wdtgen's own errors pass through unchanged
        with atomic_path(tmp_path / "e.csv"):
            raise MapNotFoundError("no such map")
    assert list(tmp_path.iterdir()) == []


def test_folder_is_swapped_in_whole(tmp_path):
    out = tmp_path / "s.zarr"
    with atomic_path(out, directory=True) as tmp:
        assert not tmp.exists()
        tmp.mkdir()
        (tmp / "zarr.json").write_text("new")
    assert (out / "zarr.json").read_text() == "new"
    with pytest.raises(RuntimeError), atomic_path(out, directory=True) as tmp:
        tmp.mkdir()
        (tmp / "zarr.json").write_text("half")
        raise RuntimeError("boom")
    assert (out / "zarr.json").read_text() == "new"
    with atomic_path(out, directory=True) as tmp:  # replaces the existing folder
        tmp.mkdir()
        (tmp / "other").write_text("2")
    assert sorted(p.name for p in out.iterdir()) == ["other"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.zarr"]


def test_stale_temporaries_and_writable_folder(tmp_path):
    (tmp_path / ".s.zarr.tmp-abc").mkdir()
    (tmp_path / ".s.zarr.old-def").write_text("x")
    (tmp_path / ".t.zarr.tmp-abc").mkdir()  # another target's: kept
    assert remove_stale_temporaries(tmp_path / "s.zarr") == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == [".t.zarr.tmp-abc"]
    assert writable_folder(tmp_path / "x" / "y").is_dir()
    (tmp_path / "f").write_text("")
    with pytest.raises(OutputError, match="cannot create the export directory"):
        writable_folder(tmp_path / "f" / "g", "export directory")
