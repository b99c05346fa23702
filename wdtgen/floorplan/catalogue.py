"""Finding floorplans by name: the built-in procedural catalogue, then map directories, then paths.

``--map NAME`` resolution order:
1. the built-in catalogue (``synth-A`` ... ``synth-U``, ``demo``), or ``procedural:NAME`` for
   the procedural house of any name;
2. each maps directory (``--maps-dir``, else ``$WDTGEN_MAPS_DIR``), trying in turn
   ``NAME.glb_topdownmap.out``, ``NAME.npy``, ``NAME.png``, ``NAME.glb``, ``NAME.obj``,
   ``NAME/mesh_z_up.obj``;
3. ``NAME`` as a file path.
"""

from __future__ import annotations

import os
import re
import string
from dataclasses import dataclass
from pathlib import Path

from ..errors import ConfigError, MapNotFoundError
from .habitat import read_topdown
from .mesh import MESH_SUFFIXES, MeshSliceConfig, read_mesh
from .model import Floorplan
from .procedural import CATALOGUE, procedural_floorplan

MAPS_DIR_ENV = "WDTGEN_MAPS_DIR"
#: ``procedural:NAME`` builds the procedural house of any NAME (the catalogue is a set of names).
PROCEDURAL_PREFIX = "procedural:"
CANDIDATES = (
    "{n}.glb_topdownmap.out",
    "{n}.npy",
    "{n}.png",
    "{n}.glb",
    "{n}.obj",
    "{n}/mesh_z_up.obj",
)
GRID_SUFFIXES = (".out", ".npy", ".png", ".txt", ".csv")

#: The 21 Gibson maps of the PIRL study by label (train A-O, test P-U).
STUDY_MAPS = dict(
    zip(
        string.ascii_uppercase[:21],
        "Bowlus Arkansaw Adrian Anaheim Andover Annawan Azusa Ballou Capistrano Delton Bolton "
        "Goffs Hainesburg Kerrtown Micanopy Woonsocket Dryville Dunmor Hambleton Colebrook "
        "Hometown".split(),
    )
)


def maps_dirs(maps_dir: str | Path | None = None) -> list[Path]:
    """The directories searched for maps: ``maps_dir`` or ``$WDTGEN_MAPS_DIR`` (os.pathsep list)."""
    if maps_dir is not None:
        return [Path(maps_dir)]
    env = os.environ.get(MAPS_DIR_ENV, "")
    return [Path(p) for p in env.split(os.pathsep) if p]


def read_floorplan_file(path: Path, slice_config: MeshSliceConfig | None = None) -> Floorplan:
    """Read a floorplan file, the reader chosen by suffix."""
    suffix = path.suffix.lower()
    if suffix in MESH_SUFFIXES:
        return read_mesh(path, slice_config or MeshSliceConfig())
    if suffix in GRID_SUFFIXES or path.name.endswith(".glb_topdownmap.out"):
        return read_topdown(path)
    raise MapNotFoundError(
        f"{path}: unsupported floorplan format {suffix!r}; expected one of "
        f"{', '.join(GRID_SUFFIXES + MESH_SUFFIXES)}"
    )


def find_map_file(name: str, maps_dir: str | Path | None = None) -> Path | None:
    for d in maps_dirs(maps_dir):
        for pattern in CANDIDATES:
            p = d / pattern.format(n=name)
            if p.is_file():
                return p
    return None


def load_floorplan(
    spec: str, maps_dir: str | Path | None = None, slice_config: MeshSliceConfig | None = None
) -> Floorplan:
    """The floorplan named or pointed to by ``spec`` (see the module docstring)."""
    if spec in CATALOGUE:
        return procedural_floorplan(spec)
    if spec.startswith(PROCEDURAL_PREFIX):
        return procedural_floorplan(spec.removeprefix(PROCEDURAL_PREFIX))
    found = find_map_file(spec, maps_dir)
    if found is not None:
        return read_floorplan_file(found, slice_config)
    path = Path(spec)
    if path.is_file():
        return read_floorplan_file(path, slice_config)
    looked = [str(d) for d in maps_dirs(maps_dir)] or ["(no maps directory set)"]
    raise MapNotFoundError(
        f"unknown map {spec!r}: not a built-in map, not found in {', '.join(looked)} "
        f"(tried {', '.join(c.format(n=spec) for c in CANDIDATES)}), and not a file. "
        "Gibson/Habitat data is not bundled with wdtgen: point --maps-dir or "
        f"${MAPS_DIR_ENV} at a folder of NAME.glb_topdownmap.out files. "
        "Run `wdtgen maps list` to see the built-in maps."
    )


@dataclass(frozen=True)
class MapEntry:
    name: str
    kind: str  # "built-in" | "grid" | "mesh"
    path: str


def list_maps(maps_dir: str | Path | None = None) -> list[MapEntry]:
    """Built-in maps, then the maps found in the maps directories (sorted by name)."""
    entries = [MapEntry(n, "built-in", f"procedural:{n}") for n in CATALOGUE]
    seen = set(CATALOGUE)
    for d in maps_dirs(maps_dir):
        if not d.is_dir():
            continue
        found = []
        for p in d.iterdir():
            if p.is_dir() and (p / "mesh_z_up.obj").is_file():
                found.append(MapEntry(p.name, "mesh", str(p / "mesh_z_up.obj")))
            elif p.is_file():
                n = p.name.split(".")[0]
                if p.name.endswith(".glb_topdownmap.out") or p.suffix in (".npy", ".png"):
                    found.append(MapEntry(n, "grid", str(p)))
                elif p.suffix.lower() in (".glb", ".obj"):
                    found.append(MapEntry(n, "mesh", str(p)))
        for e in sorted(found, key=lambda e: e.name):
            if e.name not in seen:
                seen.add(e.name)
                entries.append(e)
    return entries


def expand_map_range(spec: str) -> list[str]:
    """``synth-A..synth-U`` / ``A..O`` style ranges (and comma lists) into map names.

    Single letters A..U are study labels, resolved by :func:`study_map_name`.
    """
    out: list[str] = []
    for part in (p.strip() for p in spec.split(",") if p.strip()):
        m = re.fullmatch(r"(.*?)([A-Z])\.\.(?:\1)?([A-Z])", part)
        if m:
            prefix, a, b = m.groups()
            if a > b:
                raise ConfigError(
                    f"map range {part!r} runs backwards; write it as {prefix}{b}..{a}"
                )
            out += [f"{prefix}{chr(c)}" for c in range(ord(a), ord(b) + 1)]
        else:
            out.append(part)
    return out


def study_map_name(label: str, maps_dir: str | Path | None = None) -> str:
    """A study label (``A``..``U``) to a map name: Gibson when present, else ``synth-<label>``."""
    if label in STUDY_MAPS:
        gibson = STUDY_MAPS[label]
        return gibson if find_map_file(gibson, maps_dir) is not None else f"synth-{label}"
    return label
