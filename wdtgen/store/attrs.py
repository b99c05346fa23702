"""The root attributes a caller gives a store, and the configuration identity that guards resume.

``REQUIRED_ATTRS`` come from the caller (:func:`map_attrs` makes them from a ``Floorplan``);
the names in ``RESERVED_ATTRS`` are written by wdtgen itself. ``config_hash`` (sha256 of the
canonical JSON) is stored as ``config_sha256``: a store is resumed, or found already complete,
only by a build of the same configuration, seed and map (:func:`same_build`).
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
from collections.abc import Mapping

from ..errors import ConfigError
from .schema import SCHEMA_ATTR

#: Root attributes the caller must supply.
REQUIRED_ATTRS = ("seed", "map_name", "map_source", "map_sha256")

#: Root attributes set by wdtgen itself (a caller may not pass them).
RESERVED_ATTRS = frozenset(
    {SCHEMA_ATTR, "config", "config_sha256", "layout", "complete", "created_utc"}
    | {"coordinates", "dataset_card"}
)


def canonical_json(obj: object) -> str:
    """Canonical JSON text (sorted keys, no whitespace, no NaN) of a JSON-able object."""
    try:
        return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise ConfigError(
            f"the configuration must be a JSON-able dict of str/int/float/bool/list/dict "
            f"(finite numbers only) to be stored in the store attributes: {exc}"
        ) from exc


def config_hash(config: Mapping) -> str:
    """sha256 hex digest of the canonical JSON of ``config``."""
    return hashlib.sha256(canonical_json(config).encode()).hexdigest()


def _flatten(d: object, prefix: str = "") -> dict[str, object]:
    if isinstance(d, Mapping):
        out: dict[str, object] = {}
        for k, v in d.items():
            out.update(_flatten(v, f"{prefix}{k}."))
        return out
    return {prefix[:-1]: d}


def config_diff(old: Mapping, new: Mapping, limit: int = 10) -> list[str]:
    """Human-readable differences ``key: old -> new`` between two configurations."""
    a, b = _flatten(json.loads(canonical_json(old))), _flatten(json.loads(canonical_json(new)))
    lines = []
    for key in sorted(set(a) | set(b)):
        if a.get(key, "<missing>") != b.get(key, "<missing>"):
            lines.append(f"{key}: {a.get(key, '<missing>')!r} -> {b.get(key, '<missing>')!r}")
    if len(lines) > limit:
        lines = [*lines[:limit], f"... and {len(lines) - limit} more"]
    return lines


def changed_run_attrs(stored: Mapping, attrs: Mapping) -> list[str]:
    """The :data:`REQUIRED_ATTRS` (seed, map) whose value in ``stored`` differs from ``attrs``."""
    return [k for k in REQUIRED_ATTRS if stored.get(k) != attrs.get(k)]


def same_build(stored: Mapping, config: Mapping, attrs: Mapping) -> bool:
    """Whether a store's root attributes ``stored`` record this configuration, seed and map."""
    return stored.get("config_sha256") == config_hash(config) and not changed_run_attrs(
        stored, attrs
    )


def validate_attrs(attrs: Mapping) -> dict:
    """``attrs`` as a dict after checking: every required name, no reserved one, JSON-able."""
    missing = [k for k in REQUIRED_ATTRS if k not in attrs]
    if missing:
        raise ConfigError(f"store: missing root attributes {missing} (expected {REQUIRED_ATTRS})")
    clash = sorted(RESERVED_ATTRS & set(attrs))
    if clash:
        raise ConfigError(f"store: attributes {clash} are set by wdtgen itself")
    canonical_json(dict(attrs))  # JSON-able
    return dict(attrs)


def map_attrs(floorplan, seed: int) -> dict:
    """The required root attributes (seed, map name/source/sha256) from a ``Floorplan``."""
    return {
        "seed": int(seed),
        "map_name": floorplan.name,
        "map_source": floorplan.source,
        "map_sha256": floorplan.sha256,
    }


def utc_now() -> str:
    """The current UTC time, ISO 8601 to the second (``created_utc``, ``completed_utc``)."""
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
