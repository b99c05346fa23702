"""Readers and writers for Habitat-style top-down grids (``.glb_topdownmap.out``/.npy/.png).

All three hold the same codes (0 outside, 1 free floor, 2 border), one row of the grid per image
row; row 0 is world y = 0 and y decreases downwards (see :mod:`wdtgen.floorplan.model`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..atomic import atomic_path
from ..errors import MalformedFileError
from .model import BORDER, Floorplan, sha256_bytes
from .sanity import MAX_CELLS, check_floorplan, check_grid_shape

HABITAT_RESOLUTION_M = 0.05


def _check_codes(grid: np.ndarray, path: Path) -> np.ndarray:
    bad = ~np.isin(grid, (0, 1, 2))
    if bad.any():
        r, c = np.argwhere(bad)[0]
        raise MalformedFileError(
            f"{path}: cell ({r}, {c}) holds {grid[r, c].item()!r}; a top-down map may only hold "
            "0 (outside), "
            "1 (free floor) and 2 (border)"
        )
    return grid.astype(np.uint8)


def parse_topdown_text(data: bytes, path: Path) -> np.ndarray:
    """Parse comma-separated integer rows into a (rows, cols) uint8 grid.

    Fast path for the usual single-digit files; falls back to a general parser otherwise.
    """
    text = data.strip()
    if not text:
        raise MalformedFileError(
            f"{path}: the file is empty; expected rows of comma-separated 0/1/2"
        )
    raw = np.frombuffer(text, dtype=np.uint8)
    digits = (raw >= 48) & (raw <= 57)
    allowed = (
        digits | (raw == ord(",")) | (raw == ord("\n")) | (raw == ord("\r")) | (raw == ord(" "))
    )
    single = not np.any(digits[1:] & digits[:-1])
    if allowed.all() and single:
        lines = text.replace(b"\r", b"").replace(b" ", b"").split(b"\n")
        lines = [ln for ln in lines if ln]
        widths = {ln.count(b",") + 1 for ln in lines}
        if len(widths) != 1:
            raise MalformedFileError(
                f"{path}: rows have different lengths {sorted(widths)[:5]}; expected a "
                "rectangular grid"
            )
        vals = raw[digits] - 48
        n_cols = widths.pop()
        if vals.size != n_cols * len(lines):
            raise MalformedFileError(
                f"{path}: empty fields found; expected one integer between commas"
            )
        return _check_codes(vals.reshape(len(lines), n_cols), path)
    try:
        rows = [
            [int(v) for v in ln.split(",")]
            for ln in text.decode("ascii").splitlines()
            if ln.strip()
        ]
    except (ValueError, UnicodeDecodeError) as exc:
        raise MalformedFileError(
            f"{path}: not a top-down map ({exc}); expected rows of comma-separated integers 0/1/2"
        ) from None
    if len({len(r) for r in rows}) != 1:
        raise MalformedFileError(
            f"{path}: rows have different lengths; expected a rectangular grid"
        )
    return _check_codes(np.array(rows), path)


def _png_to_codes(img: np.ndarray, path: Path) -> np.ndarray:
    if img.ndim == 3:
        img = img[..., :3].mean(axis=2)
    img = np.asarray(img)
    if img.max() <= BORDER:
        return _check_codes(np.rint(img).astype(np.int64), path)
    # A visual grayscale map: white free, black outside, anything between is border.
    codes = np.full(img.shape, BORDER, np.uint8)
    codes[img >= 200] = 1
    codes[img < 50] = 0
    return codes


def _read_npy(data: bytes, path: Path) -> np.ndarray:
    import io

    buf = io.BytesIO(data)
    try:  # the header first: a claimed huge shape is refused before any allocation
        fmt = np.lib.format
        version = fmt.read_magic(buf)
        read = fmt.read_array_header_1_0 if version == (1, 0) else fmt.read_array_header_2_0
        shape, _, dtype = read(buf, max_header_size=10_000)
    except Exception as exc:  # noqa: BLE001 - any malformed header
        raise MalformedFileError(f"{path}: not a readable .npy array ({exc})") from None
    if len(shape) != 2:
        raise MalformedFileError(f"{path}: expected a 2D array of 0/1/2, got shape {shape}")
    check_grid_shape(shape, path)
    if dtype.hasobject or dtype.kind not in "biuf":
        raise MalformedFileError(f"{path}: expected a numeric array of 0/1/2, got dtype {dtype}")
    try:
        grid = np.load(io.BytesIO(data), allow_pickle=False)
    except Exception as exc:  # noqa: BLE001 - truncated body and the like
        raise MalformedFileError(f"{path}: not a readable .npy array ({exc})") from None
    if np.issubdtype(grid.dtype, np.floating) and not np.all(np.isfinite(grid)):
        raise MalformedFileError(f"{path}: the array holds NaN or infinite values")
    return grid


def _read_png(data: bytes, path: Path) -> np.ndarray:
    import io
    import warnings

    from PIL import Image

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # PIL's DecompressionBombWarning: sized below
            img = Image.open(io.BytesIO(data))
            check_grid_shape((img.size[1], img.size[0]), path)
            img.MAX_IMAGE_PIXELS = None
            arr = np.asarray(img)
    except MalformedFileError:
        raise
    except Exception as exc:  # noqa: BLE001 - any undecodable or truncated image
        raise MalformedFileError(
            f"{path}: not a readable PNG image ({type(exc).__name__}: {exc})"
        ) from None
    if arr.ndim not in (2, 3) or arr.dtype.kind not in "biuf":
        raise MalformedFileError(f"{path}: unsupported PNG pixel layout {arr.shape} {arr.dtype}")
    return _png_to_codes(arr, path)


def read_topdown(path: str | Path, resolution_m: float = HABITAT_RESOLUTION_M) -> Floorplan:
    """Read a ``.glb_topdownmap.out``, ``.npy`` or ``.png`` grid as a :class:`Floorplan`.

    Malformed, truncated or oversized files and pictures that are not floorplans
    (:mod:`wdtgen.floorplan.sanity`) raise :class:`~wdtgen.errors.MalformedFileError`.
    """
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise MalformedFileError(f"{path}: cannot read the file ({exc.strerror})") from None
    suffix = path.suffix.lower()
    if suffix == ".npy":
        grid = _check_codes(_read_npy(data, path), path)
    elif suffix == ".png":
        grid = _read_png(data, path)
    else:
        if len(data) > 4 * MAX_CELLS:  # a text grid needs 2 bytes per cell
            raise MalformedFileError(
                f"{path}: {len(data) / 1e6:.0f} MB is too large for a top-down map text file"
            )
        grid = parse_topdown_text(data, path)
        check_grid_shape(grid.shape, path)
    name = path.name.split(".")[0]
    fp = Floorplan(
        grid=grid,
        resolution_m=resolution_m,
        origin_xy_m=(0.0, 0.0),
        name=name,
        source=str(path),
        sha256=sha256_bytes(data),
    )
    check_floorplan(fp.grid, path)
    return fp


def write_topdown(floorplan: Floorplan, path: str | Path) -> Path:
    """Write the grid codes to ``.out`` (text), ``.npy`` or ``.png`` (8-bit, codes 0/1/2),
    atomically."""
    path = Path(path)
    grid = floorplan.grid
    suffix = path.suffix.lower()
    with atomic_path(path) as tmp:
        if suffix == ".npy":
            with open(tmp, "wb") as fh:  # a handle: np.save would append ".npy" to ".NPY"
                np.save(fh, grid)
        elif suffix == ".png":
            from PIL import Image

            Image.fromarray(grid, mode="L").save(tmp, format="PNG")
        else:
            lines = [",".join(map(str, row)) for row in grid.tolist()]
            tmp.write_text("\n".join(lines) + "\n")
    return path
