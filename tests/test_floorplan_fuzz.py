"""Hostile floorplan files: random bytes, truncated files, huge claimed dimensions and pictures
that are not floorplans are refused with a message (InputError, exit 2), never a crash or hang."""

from __future__ import annotations

import io
import struct
import time
import zlib

import numpy as np
import pytest
import trimesh
from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from wdtgen.cli import cli
from wdtgen.errors import InputError
from wdtgen.floorplan import Floorplan, load_floorplan, read_floorplan_file, write_topdown

SUFFIXES = (".glb_topdownmap.out", ".npy", ".png", ".obj", ".ply", ".glb")
SECONDS = 5.0  # per file, generous for a loaded 2-core machine; real failures are a hang


def _valid_files(tmp) -> dict[str, bytes]:
    fp = load_floorplan("demo")
    out = {}
    for suffix in SUFFIXES[:3]:
        out[suffix] = write_topdown(fp, tmp / f"v{suffix}").read_bytes()
    box = trimesh.creation.box(extents=[4.0, 3.0, 2.5])
    box.apply_translation([2.0, 1.5, 1.25])
    box.invert()  # faces inward: a room
    for suffix in SUFFIXES[3:]:
        box.export(tmp / f"v{suffix}")
        out[suffix] = (tmp / f"v{suffix}").read_bytes()
    return out


_VALID: dict[str, bytes] = {}


def _valid(suffix: str) -> bytes:
    """Valid files of every format (made once; not a fixture, so hypothesis does not print
    them with a failing example)."""
    if not _VALID:
        import tempfile
        from pathlib import Path

        with tempfile.TemporaryDirectory() as d:
            _VALID.update(_valid_files(Path(d)))
    return _VALID[suffix]


def _read(tmp_path, suffix: str, data: bytes):
    path = tmp_path / f"fuzz{suffix}"
    path.write_bytes(data)
    t0 = time.perf_counter()
    try:
        fp = read_floorplan_file(path)
        assert isinstance(fp, Floorplan)
    except InputError as exc:
        assert str(exc)  # a message
    assert time.perf_counter() - t0 < SECONDS


_SETTINGS = settings(
    max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)


@_SETTINGS
@given(suffix=st.sampled_from(SUFFIXES), data=st.binary(max_size=4096))
def test_random_bytes(tmp_path, suffix, data):
    _read(tmp_path, suffix, data)


@_SETTINGS
@given(suffix=st.sampled_from(SUFFIXES), cut=st.floats(0.0, 1.0), flip=st.integers(0, 2**31))
def test_truncated_or_flipped_valid_files(tmp_path, suffix, cut, flip):
    full = _valid(suffix)
    data = bytearray(full[: int(len(full) * cut)])
    if data and flip % 2:
        data[flip % len(data)] ^= 0xFF
    _read(tmp_path, suffix, bytes(data))


def _png_header(width: int, height: int) -> bytes:
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    chunk = b"IHDR" + ihdr
    crc = struct.pack(">I", zlib.crc32(chunk) & 0xFFFFFFFF)
    idat = zlib.compress(b"\0" * 1000)
    idat_chunk = b"IDAT" + idat
    return (
        b"\x89PNG\r\n\x1a\n"
        + struct.pack(">I", 13)
        + chunk
        + crc
        + struct.pack(">I", len(idat))
        + idat_chunk
        + struct.pack(">I", zlib.crc32(idat_chunk) & 0xFFFFFFFF)
    )


def _npy_header(shape) -> bytes:
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        buf, {"descr": "|u1", "fortran_order": False, "shape": shape}
    )
    return buf.getvalue() + b"\x01" * 100


@pytest.mark.parametrize(
    ("suffix", "data"),
    [
        (".png", _png_header(60_000, 60_000)),
        (".png", _png_header(200_000, 3)),
        (".npy", _npy_header((100_000, 100_000))),
        (".npy", _npy_header((10, 10, 10))),
        (
            ".ply",
            b"ply\nformat ascii 1.0\nelement vertex 2000000000\nproperty float x\n"
            b"property float y\nproperty float z\nend_header\n0 0 0\n",
        ),
        (".obj", b"v 0 0 0\nv 1e30 0 0\nv 0 1e30 0\nf 1 2 3\n"),
        (".glb_topdownmap.out", b"1," * 50_000 + b"1\n"),
    ],
)
def test_huge_claimed_dimensions(tmp_path, suffix, data):
    path = tmp_path / f"huge{suffix}"
    path.write_bytes(data)
    t0 = time.perf_counter()
    with pytest.raises(InputError):
        read_floorplan_file(path)
    assert time.perf_counter() - t0 < SECONDS


def test_pictures_that_are_not_floorplans_exit_2_fast(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    ax.plot(np.arange(10), np.arange(10) ** 2, label="data")
    ax.legend()
    fig.savefig(tmp_path / "figure.png")
    plt.close(fig)
    rng = np.random.default_rng(0)
    from PIL import Image

    Image.fromarray((rng.random((300, 300)) > 0.5).astype(np.uint8) * 255).save(
        tmp_path / "noise.png"
    )
    for name in ("figure.png", "noise.png"):
        t0 = time.perf_counter()
        r = CliRunner().invoke(
            cli,
            [
                "build",
                "--map",
                str(tmp_path / name),
                "-o",
                str(tmp_path / "stores"),
                "--no-progress",
            ],
        )
        assert r.exit_code == 2, r.output
        assert "does not look like a floorplan" in r.output and "README" in r.output
        assert time.perf_counter() - t0 < SECONDS
        assert not (tmp_path / "stores").exists()


@pytest.mark.parametrize("suffix", SUFFIXES)
def test_cli_exit_2_for_garbage(tmp_path, suffix):
    path = tmp_path / f"garbage{suffix}"
    path.write_bytes(b"\x00\xffgarbage" * 10)
    r = CliRunner().invoke(cli, ["maps", "show", str(path), "-o", str(tmp_path / "x.png")])
    assert r.exit_code == 2, r.output
    assert "error:" in r.output and "internal error" not in r.output


def test_real_maps_pass_the_sanity_checks(shared_data):
    from wdtgen.floorplan import read_topdown

    for f in sorted((shared_data / "gibson-topdown").glob("*.glb_topdownmap.out")):
        read_topdown(f)  # raises if a threshold were too strict
