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
from ..errors import ConfigError
from ..extract import ExtractConfig
from ..floorplan import RxGridConfig, WallConfig
from ..scene import SceneConfig
from ..trace import TraceConfig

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
        if self.mode not in TARGET_MODES:
            raise ConfigError(f"targets.mode must be one of {TARGET_MODES}, got {self.mode!r}")
        for name in ("n_los", "n_nlos1", "n_nlos2"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= 100:
                raise ConfigError(f"targets.{name} must be an integer in 0..100, got {v!r}")
        if self.mode == "auto" and self.n_los + self.n_nlos1 + self.n_nlos2 == 0:
            raise ConfigError(
                "targets: at least one target is needed (n_los + n_nlos1 + n_nlos2 > 0)"
            )
        if self.start_xy_m is not None:
            s = tuple(float(v) for v in self.start_xy_m)
            if len(s) != 2:
                raise ConfigError(f"targets.start_xy_m must be (x, y) [m], got {self.start_xy_m!r}")
            object.__setattr__(self, "start_xy_m", s)
        try:
            pos = tuple(tuple(float(v) for v in p) for p in self.positions)
        except (TypeError, ValueError):
            raise ConfigError(
                f"targets.positions must be (x, y, z) triples of numbers [m], got "
                f"{self.positions!r}"
            ) from None
        if any(len(p) != 3 for p in pos):
            raise ConfigError("targets.positions must be (x, y, z) triples [m]")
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
        if not 0 < self.height_m < 20:
            raise ConfigError(f"targets.height_m must be within 0..20 m, got {self.height_m}")
        if self.min_clearance_m < 0 or self.min_separation_m < 0:
            raise ConfigError("targets.min_clearance_m and min_separation_m must be >= 0 m")

    @property
    def n_auto(self) -> int:
        return self.n_los + self.n_nlos1 + self.n_nlos2


@dataclass(frozen=True)
class StoreConfig:
    """stored_paths: ground-truth paths kept per link (25); rx_block: receivers per work unit."""

    stored_paths: int = 25
    rx_block: int = 1024

    def __post_init__(self) -> None:
        if not (isinstance(self.stored_paths, int) and 1 <= self.stored_paths <= 1000):
            raise ConfigError(f"store.stored_paths must be in 1..1000, got {self.stored_paths!r}")
        if not (isinstance(self.rx_block, int) and 16 <= self.rx_block <= 1 << 16):
            raise ConfigError(f"store.rx_block must be in 16..65536, got {self.rx_block!r}")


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
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ConfigError(f"seed must be an integer >= 0, got {self.seed!r}")
        if not 0.05 <= self.nav_resolution_m <= 2.0:
            raise ConfigError(
                f"nav_resolution_m must be within 0.05..2 m, got {self.nav_resolution_m}"
            )
        ceiling = self.scene.height_m
        heights = [("rx.height_m", self.rx.height_m), ("targets.height_m", self.targets.height_m)]
        heights += [(f"TX {i} z (targets.positions)", p[2])
                    for i, p in enumerate(self.targets.positions)]  # fmt: skip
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
            parts = key.split(".")
            node = data
            for p in parts[:-1]:
                if not isinstance(node.get(p), dict):
                    raise ConfigError(f"unknown configuration section {p!r} in {key!r}")
                node = node[p]
            if parts[-1] not in node:
                raise ConfigError(
                    f"unknown configuration key {key!r}; `wdtgen config show` lists them all"
                )
            node[parts[-1]] = value
        return BuildConfig.from_dict(data)


def _section(cls, name: str, value) -> object:
    if isinstance(value, cls):
        return value
    if not isinstance(value, dict):
        raise ConfigError(f"configuration section [{name}] must be a table, got {value!r}")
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
