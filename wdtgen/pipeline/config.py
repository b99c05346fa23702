"""The configuration of a build: one frozen dataclass per stage, composed in :class:`BuildConfig`.

``BuildConfig.to_dict()`` is written verbatim into every store's attributes, and
``BuildConfig.from_dict`` reads it back, so ``wdtgen build --config STORE`` rebuilds a store
exactly. TOML files use the same nesting (``[trace]``, ``[channel]``, ...); command-line flags and
``--set section.key=value`` override single keys.
"""

from __future__ import annotations

import dataclasses
import json
import math
import tomllib
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

from ..channel import ChannelConfig
from ..configuration import dotted_section
from ..errors import ConfigError
from ..extract import ExtractConfig
from ..floorplan import RxGridConfig, WallConfig
from ..scene import SceneConfig
from ..trace import TraceConfig
from ..validate import check_choice, check_int, check_number, parse_floats, parse_points

TARGET_MODES = ("auto", "explicit")


@dataclass(frozen=True)
class TargetsConfig:
    """Where the transmitters (navigation targets) go.

    mode              "auto": chosen relative to the start point (below); "explicit": ``positions``
    start_xy_m        agent start (x, y) [m]; None: the RX point with the largest clearance
    n_los, n_nlos1, n_nlos2   targets per link state of the start (default 3, 3, 4)
    height_m          TX height above the floor [m] (1.5, as the published Bowlus positions)
    min_clearance_m   auto targets keep this distance from walls [m] (0.5)
    min_separation_m  auto targets of one category keep this distance apart when possible [m] (1.5)
    positions         explicit (x, y, z) [m] positions, mode "explicit"
    """

    mode: str = "auto"
    start_xy_m: tuple[float, float] | None = None
    n_los: int = 3
    n_nlos1: int = 3
    n_nlos2: int = 4
    height_m: float = 1.5
    min_clearance_m: float = 0.5
    min_separation_m: float = 1.5
    positions: tuple[tuple[float, float, float], ...] = ()

    def __post_init__(self) -> None:
        check_choice("targets.mode", self.mode, TARGET_MODES)
        for name in ("n_los", "n_nlos1", "n_nlos2"):
            n = check_int(f"targets.{name}", getattr(self, name), 0, 100)
            object.__setattr__(self, name, n)
        if self.mode == "auto" and self.n_auto == 0:
            raise ConfigError(
                "targets: at least one target is needed (n_los + n_nlos1 + n_nlos2 > 0)"
            )
        if self.start_xy_m is not None:
            start = parse_floats("targets.start_xy_m", self.start_xy_m, 2, "m")
            object.__setattr__(self, "start_xy_m", start)
        pos = parse_points("targets.positions", self.positions, 3, "m")
        for i, p in enumerate(pos):
            if not all(math.isfinite(v) for v in p):
                raise ConfigError(
                    f"TX {i} position ({', '.join(f'{v:g}' for v in p)}) m is not finite; "
                    "every x, y, z must be a number [m] (check the --tx value or --tx-file row)"
                )
        object.__setattr__(self, "positions", pos)
        if self.mode == "explicit" and not pos:
            raise ConfigError(
                "targets.mode 'explicit' needs positions (--tx X,Y,Z or --tx-file CSV)"
            )
        check_number("targets.height_m", self.height_m, 0, 20, "m", lo_open=True, hi_open=True)
        check_number("targets.min_clearance_m", self.min_clearance_m, 0, unit="m")
        check_number("targets.min_separation_m", self.min_separation_m, 0, unit="m")

    @property
    def n_auto(self) -> int:
        return self.n_los + self.n_nlos1 + self.n_nlos2


@dataclass(frozen=True)
class StoreConfig:
    """How a store is laid out (:class:`wdtgen.store.StoreLayout` takes both values).

    n_path       ground-truth paths kept per link, the store's ``path`` dimension (25)
    rx_per_unit  receivers per work unit, also the chunk extent along ``rx`` (1024); a unit of
                 work and of resumption, unlike ``trace.rx_block_size`` (a memory bound)
    """

    n_path: int = 25
    rx_per_unit: int = 1024

    def __post_init__(self) -> None:
        object.__setattr__(self, "n_path", check_int("store.n_path", self.n_path, 1, 1000))
        n = check_int("store.rx_per_unit", self.rx_per_unit, 16, 1 << 16)
        object.__setattr__(self, "rx_per_unit", n)


#: Keys renamed since stores were first written: section -> {old name: new name}. Old names are
#: still read (``wdtgen build --config OLD_STORE``, TOML files, ``--set``).
RENAMED_KEYS = {"store": {"stored_paths": "n_path", "rx_block": "rx_per_unit"}}


SECTIONS = {
    "scene": SceneConfig,
    "rx": RxGridConfig,
    "targets": TargetsConfig,
    "trace": TraceConfig,
    "channel": ChannelConfig,
    "extract": ExtractConfig,
    "store": StoreConfig,
}


@dataclass(frozen=True)
class BuildConfig:
    """Everything that determines a store's content (besides the map itself).

    seed              run seed [integer >= 0]; every random draw derives from it per (map, tx, rx)
    nav_resolution_m  navigation grid cell [m] (0.25)
    scene, rx, targets, trace, channel, extract, store: the stage configurations
    """

    seed: int = 0
    nav_resolution_m: float = 0.25
    scene: SceneConfig = field(default_factory=SceneConfig)
    rx: RxGridConfig = field(default_factory=RxGridConfig)
    targets: TargetsConfig = field(default_factory=TargetsConfig)
    trace: TraceConfig = field(default_factory=TraceConfig)
    channel: ChannelConfig = field(default_factory=ChannelConfig)
    extract: ExtractConfig = field(default_factory=ExtractConfig)
    store: StoreConfig = field(default_factory=StoreConfig)

    def __post_init__(self) -> None:
        object.__setattr__(self, "seed", check_int("seed", self.seed, 0))
        check_number("nav_resolution_m", self.nav_resolution_m, 0.05, 2.0, "m")
        ceiling = self.scene.height_m
        heights = [("rx.height_m", self.rx.height_m), ("targets.height_m", self.targets.height_m)]
        heights += [
            (f"TX {i} z (targets.positions)", p[2]) for i, p in enumerate(self.targets.positions)
        ]
        for name, z in heights:
            if not 0.0 < z < ceiling:
                raise ConfigError(
                    f"{name} = {z:g} m is not inside the room: heights must lie strictly "
                    f"between the floor (0 m) and the ceiling (scene.height_m = {ceiling:g} m); "
                    "lower it or raise scene.height_m"
                )
        if abs(self.channel.carrier_hz - self.scene.frequency_hz) > 1e-3 * self.scene.frequency_hz:
            raise ConfigError(
                f"channel.carrier_hz ({self.channel.carrier_hz:g}) and scene.frequency_hz "
                f"({self.scene.frequency_hz:g}) must agree; set both"
            )

    def to_dict(self) -> dict:
        return json.loads(json.dumps(asdict(self)))

    @classmethod
    def from_dict(cls, data: dict) -> BuildConfig:
        data = dict(data)
        known = {f.name for f in fields(cls)}
        unknown = set(data) - known
        if unknown:
            raise ConfigError(
                f"unknown configuration keys {sorted(unknown)}; expected {sorted(known)}"
            )
        kwargs = {}
        for name, value in data.items():
            if name in SECTIONS:
                kwargs[name] = _section(SECTIONS[name], name, value)
            else:
                kwargs[name] = value
        return cls(**kwargs)

    def replace(self, overrides: dict[str, object]) -> BuildConfig:
        """A copy with dotted keys replaced, e.g. ``{"trace.max_reflections": 4, "seed": 1}``."""
        data = self.to_dict()
        for key, value in overrides.items():
            node, section, last = dotted_section(data, key)
            name = RENAMED_KEYS.get(section, {}).get(last, last)
            if name not in node:
                raise ConfigError(
                    f"unknown configuration key {key!r}; `wdtgen config show` lists them all"
                )
            node[name] = value
        return BuildConfig.from_dict(data)


def _section(cls, name: str, value) -> object:
    if isinstance(value, cls):
        return value
    if not isinstance(value, dict):
        raise ConfigError(f"configuration section [{name}] must be a table, got {value!r}")
    renamed = RENAMED_KEYS.get(name, {})
    value = {renamed.get(k, k): v for k, v in value.items()}
    known = {f.name: f for f in fields(cls)}
    unknown = set(value) - set(known)
    if unknown:
        raise ConfigError(f"unknown keys in [{name}]: {sorted(unknown)}; expected {sorted(known)}")
    kwargs = dict(value)
    if cls is SceneConfig and isinstance(kwargs.get("walls"), dict):
        kwargs["walls"] = WallConfig(**kwargs["walls"])
    if cls is TargetsConfig and kwargs.get("start_xy_m") is not None:
        kwargs["start_xy_m"] = tuple(kwargs["start_xy_m"])
    if cls is TargetsConfig and "positions" in kwargs:
        kwargs["positions"] = tuple(tuple(p) for p in kwargs["positions"])
    try:
        return cls(**kwargs)
    except TypeError as exc:
        raise ConfigError(f"[{name}]: {exc}") from None


def load_config_file(path: str | Path) -> tuple[BuildConfig, dict]:
    """A :class:`BuildConfig` from a TOML file or from an existing store's attributes.

    Returns the config and extra top-level keys of the file (e.g. ``map``).
    """
    path = Path(path)
    if path.is_dir():
        import zarr

        try:
            attrs = dict(zarr.open_group(str(path), mode="r").attrs)
        except Exception as exc:
            raise ConfigError(f"{path}: not a readable wdtgen store ({exc})") from None
        if "config" not in attrs:
            raise ConfigError(f"{path}: the store has no 'config' attribute to rebuild from")
        extra = {"map": [attrs.get("map_source") or attrs.get("map_name")]}
        cfg = attrs["config"]
        return BuildConfig.from_dict(cfg.get("build", cfg)), extra
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ConfigError(f"config file {path} not found") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML ({exc})") from None
    extra = {k: data.pop(k) for k in ("map", "maps") if k in data}
    return BuildConfig.from_dict(data), extra


_UNIT_SUFFIX = {
    "_m": "m",
    "_m2": "m^2",
    "_hz": "Hz",
    "_db": "dB",
    "_dbm": "dBm",
    "_dbm_hz": "dBm/Hz",
    "_deg": "deg",
    "_s": "s",
    "_samples": "samples",
}


def unit_of(name: str) -> str:
    for suffix in sorted(_UNIT_SUFFIX, key=len, reverse=True):
        if name.endswith(suffix):
            return _UNIT_SUFFIX[suffix]
    return ""


def to_toml(config: BuildConfig) -> str:
    """Every setting as commented TOML (units from the field names)."""
    lines = ["# wdtgen build configuration (defaults shown; units in comments)"]

    def fmt(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return json.dumps(v)
        if v is None:
            return '"none"'
        if isinstance(v, list | tuple):
            return "[" + ", ".join(fmt(x) for x in v) + "]"
        return repr(v)

    def emit(prefix: str, obj) -> None:
        tables = []
        for f in fields(obj):
            v = getattr(obj, f.name)
            if dataclasses.is_dataclass(v):
                tables.append((f.name, v))
                continue
            if v is None:
                lines.append(f"# {f.name} = (unset)")
                continue
            u = unit_of(f.name)
            lines.append(f"{f.name} = {fmt(v)}" + (f"  # [{u}]" if u else ""))
        for name, sub in tables:
            lines.append("")
            lines.append(f"[{prefix}{name}]")
            emit(f"{prefix}{name}.", sub)

    emit("", config)
    return "\n".join(lines) + "\n"
