"""Antenna definitions as data: find, parse and validate ``antennas/*.toml`` by name.

Search path (first match per directory, names must be unique across all of them):

1. ``wdtgen/_antennas`` inside the installed package (the wheel's copy of ``antennas/``), else
   ``<repo>/antennas`` next to the source tree;
2. every directory in the environment variable ``WDTGEN_ANTENNAS_DIR`` (``os.pathsep``-separated).

A file holds one ``kind = "element"`` or ``kind = "device"``; see the shipped files for the keys.
Unknown keys are errors, so a typo never silently falls back to a default.
"""

from __future__ import annotations

import os
import tomllib
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from ..errors import ConfigError, MalformedFileError
from .array import ArrayGeometry, wrap_deg
from .device import Codebook, Device, best_array
from .element import ElementPattern

ENV_VAR = "WDTGEN_ANTENNAS_DIR"
DEFAULT_RX_DEVICE = "rx-3x-ula-1x8"
DEFAULT_TX_DEVICE = "tx-3x-upa-2x4"

_ELEMENT_KEYS = {
    "kind",
    "name",
    "description",
    "source",
    "model",
    "frequency_hz",
    "hpbw_vertical_deg",
    "hpbw_horizontal_deg",
    "front_back_db",
    "side_lobe_db",
    "max_gain_dbi",
    "eps_r",
    "height_m",
    "width_m",
    "polarization",
    "normalize",
}
_DEVICE_KEYS = {"kind", "name", "description", "source", "element", "array", "codebook"}
_ARRAY_KEYS = {"shape", "spacing_wavelengths", "boresights_az_deg", "boresight_el_deg"}
_CODEBOOK_KEYS = {"az_deg", "el_deg", "array_index", "az_start_deg", "az_step_deg", "n_codewords"}


@dataclass(frozen=True)
class AntennaEntry:
    """One antenna file: name, kind ("element" | "device"), path, description."""

    name: str
    kind: str
    path: Path
    description: str


def antenna_dirs() -> list[Path]:
    """Directories searched for antenna files, in order."""
    package = Path(__file__).parents[1]  # wdtgen/
    pkg = package / "_antennas"
    dirs = [pkg if pkg.is_dir() else package.parent / "antennas"]
    extra = os.environ.get(ENV_VAR, "")
    dirs += [Path(p) for p in extra.split(os.pathsep) if p]
    return dirs


def _read(path: Path) -> dict:
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise MalformedFileError(f"antenna file {path}: not valid TOML ({exc})") from exc
    for key in ("kind", "name"):
        if not isinstance(data.get(key), str):
            raise ConfigError(f"antenna file {path}: missing string key {key!r}")
    if data["kind"] not in ("element", "device"):
        raise ConfigError(
            f"antenna file {path}: kind must be 'element' or 'device', got {data['kind']!r}"
        )
    return data


def list_antennas() -> list[AntennaEntry]:
    """All antenna files on the search path, sorted by name; duplicate names are an error."""
    entries: dict[str, AntennaEntry] = {}
    for d in antenna_dirs():
        if not d.is_dir():
            if os.environ.get(ENV_VAR) and str(d) in os.environ[ENV_VAR]:
                raise ConfigError(f"{ENV_VAR} entry {d} is not a directory")
            continue
        for path in sorted(d.glob("*.toml")):
            data = _read(path)
            name = data["name"]
            if name in entries:
                raise ConfigError(
                    f"antenna name {name!r} defined twice: {entries[name].path} and {path}; "
                    "rename one of them"
                )
            entries[name] = AntennaEntry(name, data["kind"], path, data.get("description", ""))
    return [entries[k] for k in sorted(entries)]


def _find(name: str, kind: str) -> Path:
    entries = {e.name: e for e in list_antennas()}
    if name not in entries or entries[name].kind != kind:
        have = ", ".join(e.name for e in entries.values() if e.kind == kind) or "none"
        raise ConfigError(
            f"unknown antenna {kind} {name!r}; available: {have} (add a TOML file to "
            f"{antenna_dirs()[0]} or a directory in ${ENV_VAR})"
        )
    return entries[name].path


def _check_keys(path: Path, table: dict, allowed: set[str], where: str) -> None:
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise ConfigError(
            f"antenna file {path}: unknown key(s) {unknown} in {where}; allowed: {sorted(allowed)}"
        )


def element_from_dict(data: dict, path: Path | str = "<dict>") -> ElementPattern:
    """Build and validate an :class:`ElementPattern` from a parsed element file."""
    _check_keys(Path(path), data, _ELEMENT_KEYS, "the element")
    kwargs = {k: v for k, v in data.items() if k != "kind"}
    try:
        return ElementPattern(**kwargs)
    except TypeError as exc:
        raise ConfigError(f"antenna file {path}: {exc}") from exc


def _float_list(path: Path, value, key: str, length: int | None = None) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"antenna file {path}: {key} must be a list of numbers") from exc
    if length is not None and arr.size != length:
        raise ConfigError(f"antenna file {path}: {key} must have {length} values, got {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"antenna file {path}: {key} must be finite")
    return arr


def device_from_dict(data: dict, path: Path | str = "<dict>") -> Device:
    """Build and validate a :class:`Device` from a parsed device file."""
    path = Path(path)
    _check_keys(path, data, _DEVICE_KEYS, "the device")
    for key in ("element", "array"):
        if key not in data:
            raise ConfigError(f"antenna file {path}: device needs key {key!r}")
    element = load_element(data["element"])
    arr = data["array"]
    if not isinstance(arr, dict):
        raise ConfigError(f"antenna file {path}: [array] must be a table")
    _check_keys(path, arr, _ARRAY_KEYS, "[array]")
    shape = _float_list(path, arr.get("shape"), "array.shape", 2)
    if np.any(shape != np.round(shape)) or np.any(shape < 1):
        raise ConfigError(f"antenna file {path}: array.shape must be two positive integers")
    spacing = _float_list(path, arr.get("spacing_wavelengths", [0.5, 0.5]), "spacing", 2)
    bores = _float_list(path, arr.get("boresights_az_deg", [0.0]), "array.boresights_az_deg")
    el = float(arr.get("boresight_el_deg", 0.0))
    arrays = tuple(
        ArrayGeometry(
            f"{data['name']}[{i}]",
            (int(shape[0]), int(shape[1])),
            (float(spacing[0]), float(spacing[1])),
            float(b),
            el,
            element,
        )
        for i, b in enumerate(bores)
    )
    codebook = None
    if "codebook" in data:
        cb = data["codebook"]
        _check_keys(path, cb, _CODEBOOK_KEYS, "[codebook]")
        if "az_deg" in cb:
            az = _float_list(path, cb["az_deg"], "codebook.az_deg")
        else:
            n = int(cb.get("n_codewords", 0))
            if n < 1:
                raise ConfigError(
                    f"antenna file {path}: [codebook] needs az_deg = [...] or n_codewords >= 1"
                )
            step = float(cb.get("az_step_deg", 360.0 / n))
            az = float(cb.get("az_start_deg", 0.0)) + step * np.arange(n)
        az = wrap_deg(az)
        el_cb = np.broadcast_to(_float_list(path, cb.get("el_deg", 0.0), "el_deg"), az.shape)
        sel = cb.get("array_index", "best")
        if isinstance(sel, str):
            if sel != "best":
                raise ConfigError(f"antenna file {path}: array_index must be 'best' or a list")
            idx = best_array(arrays, az, el_cb)
        else:
            idx = _float_list(path, sel, "codebook.array_index", az.size).astype(np.int64)
        codebook = Codebook(az, np.array(el_cb, dtype=np.float64), idx)
    return Device(
        data["name"],
        arrays,
        codebook,
        data.get("description", ""),
        data.get("source", ""),
        str(path),
    )


@lru_cache(maxsize=64)
def _load_element_cached(path: Path, mtime: float) -> ElementPattern:
    data = _read(path)
    return element_from_dict(data, path)


@lru_cache(maxsize=64)
def _load_device_cached(path: Path, mtime: float) -> Device:
    data = _read(path)
    return device_from_dict(data, path)


def load_element(name: str) -> ElementPattern:
    """The element pattern registered under ``name``."""
    path = _find(name, "element")
    return _load_element_cached(path, path.stat().st_mtime)


def load_device(name: str) -> Device:
    """The device (arrays + codebook) registered under ``name`` (cached; treat as read-only)."""
    path = _find(name, "device")
    return _load_device_cached(path, path.stat().st_mtime)


def load_any(entry: AntennaEntry) -> ElementPattern | Device:
    """Load and validate any registry entry."""
    return load_element(entry.name) if entry.kind == "element" else load_device(entry.name)
