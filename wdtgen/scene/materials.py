"""ITU-R P.2040 material table (package data ``materials.toml``) evaluated at a carrier."""

from __future__ import annotations

import math
import tomllib
from functools import cache
from importlib import resources

from ..errors import ConfigError
from .model import Material


@cache
def material_table() -> dict[str, dict]:
    """Name -> raw table entry (a, b, c, d, f_min_ghz, f_max_ghz, thickness_m, source)."""
    text = resources.files("wdtgen.scene").joinpath("materials.toml").read_text()
    return tomllib.loads(text)


def material_names() -> list[str]:
    return sorted(material_table())


#: A layer-only material (the cavity of a stud partition): eta = 1, sigma = 0.
AIR = "air"


def material(name: str, frequency_hz: float, thickness_m: float | None = None) -> Material:
    """Evaluate material ``name`` at ``frequency_hz``: eta' = a f^b, sigma = c f^d (f in GHz).

    A layered entry (``layers = [{material, thickness_m}, ...]``) becomes a :class:`Material`
    whose ``layers`` are its evaluated layers (``thickness_m`` must then be None: the stack
    defines it); its permittivity fields are those of the face layer.
    """
    table = material_table()
    if name not in table:
        raise ConfigError(
            f"unknown material {name!r}; expected one of {', '.join(material_names())}"
        )
    e = table[name]
    f_ghz = frequency_hz / 1e9
    if not (e["f_min_ghz"] <= f_ghz <= e["f_max_ghz"]):
        raise ConfigError(
            f"material {name!r} is valid from {e['f_min_ghz']} to {e['f_max_ghz']} GHz "
            f"(ITU-R P.2040); the carrier is {f_ghz:g} GHz — choose another material or frequency"
        )
    if "layers" in e:
        if thickness_m is not None:
            raise ConfigError(
                f"material {name!r} is a layer stack: its thickness is the sum of its layers"
            )
        layers = tuple(_layer(lay, frequency_hz) for lay in e["layers"])
        face = layers[0]
        return Material(
            name=name,
            relative_permittivity=face.relative_permittivity,
            conductivity_s_per_m=face.conductivity_s_per_m,
            thickness_m=math.fsum(m.thickness_m for m in layers),
            frequency_hz=float(frequency_hz),
            layers=layers,
        )
    thickness = e["thickness_m"] if thickness_m is None else thickness_m
    if not thickness > 0:
        raise ConfigError(f"material {name!r}: thickness must be > 0 m, got {thickness}")
    return Material(
        name=name,
        relative_permittivity=float(e["a"] * f_ghz ** e["b"]),
        conductivity_s_per_m=float(e["c"] * f_ghz ** e["d"]),
        thickness_m=float(thickness),
        frequency_hz=float(frequency_hz),
    )


def _layer(entry: dict, frequency_hz: float) -> Material:
    """One layer ``{material, thickness_m}`` of a stack, evaluated at ``frequency_hz``."""
    name, thickness = entry["material"], float(entry["thickness_m"])
    if name == AIR:
        if not thickness > 0:
            raise ConfigError(f"air layer: thickness must be > 0 m, got {thickness}")
        return Material(AIR, 1.0, 0.0, thickness, float(frequency_hz))
    if "layers" in material_table().get(name, {}):
        raise ConfigError(f"layer material {name!r} must be a single-layer material")
    return material(name, frequency_hz, thickness)
