"""The configuration idiom of wdtgen, for any tree of frozen dataclasses.

A configuration is a frozen dataclass whose fields are plain values or further dataclasses
(sections). It is validated on construction, turned into a plain dict by :func:`to_dict` (and
written verbatim next to results), rebuilt by :func:`from_dict` (unknown keys are errors), changed
by dotted overrides (:func:`replace_dotted`, ``--set nav.robot_radius_m=0.12``), and read from or
written to TOML (:func:`load_toml`, :func:`to_toml`). :class:`wdtgen.pipeline.BuildConfig`,
:class:`wdtgen.study.EvalConfig` and :class:`wdtgen.pirl.TrainConfig` follow it.
"""

from __future__ import annotations

import dataclasses
import json
import tomllib
import typing
from pathlib import Path

from .errors import ConfigError


def to_dict(config) -> dict:
    """A JSON-compatible dict of a dataclass tree (tuples become lists)."""
    return json.loads(json.dumps(dataclasses.asdict(config)))


def _field_types(cls) -> dict:
    return typing.get_type_hints(cls)


def _is_tuple(tp) -> bool:
    origin = typing.get_origin(tp)
    if origin is tuple:
        return True
    if origin in (typing.Union, getattr(__import__("types"), "UnionType", None)):
        return any(_is_tuple(a) for a in typing.get_args(tp))
    return False


def from_dict(cls, data, section: str = ""):
    """An instance of dataclass ``cls`` from a (nested) dict; sections may also be instances.
    Lists become tuples where the field is a tuple. :class:`ConfigError` on unknown keys."""
    if isinstance(data, cls):
        return data
    where = f"[{section}]" if section else "the configuration"
    if not isinstance(data, dict):
        raise ConfigError(f"{where} must be a table of settings, got {data!r}")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ConfigError(f"unknown keys in {where}: {unknown}; expected {sorted(fields)}")
    types = _field_types(cls)
    kwargs = {}
    for name, value in data.items():
        tp = types[name]
        sub = tp if dataclasses.is_dataclass(tp) else None
        if sub is not None:
            kwargs[name] = from_dict(sub, value, f"{section}.{name}" if section else name)
        elif isinstance(value, list) and _is_tuple(tp):
            kwargs[name] = tuple(tuple(v) if isinstance(v, list) else v for v in value)
        else:
            kwargs[name] = value
    try:
        return cls(**kwargs)
    except TypeError as exc:
        raise ConfigError(f"{where}: {exc}") from None


def parse_value(text: str):
    """A ``--set`` value: a TOML literal (``4``, ``0.1``, ``true``, ``"a"``, ``[1, 2]``), ``none``
    / ``null`` for an unset optional setting (TOML has no null), else the text itself (so ``--set
    policy=wan`` needs no quotes)."""
    if text.strip().lower() in ("none", "null"):
        return None
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def parse_overrides(items) -> dict:
    """``["a.b=1", ...]`` -> ``{"a.b": 1}``; :class:`ConfigError` on items without ``=``."""
    out = {}
    for item in items or ():
        key, sep, value = str(item).partition("=")
        if not sep or not key.strip():
            raise ConfigError(
                f"--set expects KEY=VALUE (e.g. nav.robot_radius_m=0.12), got {item!r}"
            )
        out[key.strip()] = parse_value(value.strip())
    return out


def dotted_section(data: dict, key: str) -> tuple[dict, str, str]:
    """(section dict, section path, last name) of a dotted ``key`` in the nested ``data``:
    ``"nav.max_actions"`` -> (data["nav"], "nav", "max_actions"); :class:`ConfigError` for an
    unknown section."""
    parts = key.split(".")
    node = data
    for p in parts[:-1]:
        if not isinstance(node.get(p), dict):
            raise ConfigError(f"unknown configuration section {p!r} in {key!r}")
        node = node[p]
    return node, ".".join(parts[:-1]), parts[-1]


def replace_dotted(config, overrides: dict):
    """A copy of ``config`` with dotted keys replaced, e.g. ``{"nav.max_actions": 500}``."""
    data = to_dict(config)
    for key, value in overrides.items():
        node, _, name = dotted_section(data, key)
        if name not in node:
            raise ConfigError(f"unknown configuration key {key!r}")
        node[name] = value
    return from_dict(type(config), data)


def load_toml(path) -> dict:
    """The table of a TOML file; :class:`ConfigError` when missing or malformed."""
    path = Path(path)
    try:
        return tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ConfigError(f"config file {path} not found") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: not valid TOML ({exc})") from None


def _fmt(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return repr(v)


def to_toml(config, header: str = "") -> str:
    """Every setting as TOML (unset ``None`` values as comments), sections as tables."""
    lines = [f"# {header}"] if header else []

    def emit(prefix: str, obj) -> None:
        tables = []
        for f in dataclasses.fields(obj):
            v = getattr(obj, f.name)
            if dataclasses.is_dataclass(v):
                tables.append((f.name, v))
            elif v is None:
                lines.append(f"# {f.name} = (unset)")
            else:
                lines.append(f"{f.name} = {_fmt(v)}")
        for name, sub in tables:
            lines.extend(["", f"[{prefix}{name}]"])
            emit(f"{prefix}{name}.", sub)

    emit("", config)
    return "\n".join(lines) + "\n"
