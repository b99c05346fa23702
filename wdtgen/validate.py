"""Checks of configuration values, shared by every stage's frozen config dataclass.

A ``check_*`` helper returns the value in its canonical type (``int``, ``float``, ``bool``,
``str``) or raises :class:`~wdtgen.errors.ConfigError` with one message shape:
``{name} must be {what}, got {value!r}``. ``name`` is the dotted key a user sets
(``channel.max_paths``, ``--set store.rx_per_unit=...``), so the message says what to fix.
A ``parse_*`` helper turns a sequence (TOML list, tuple) into a tuple of numbers.

Typical use in ``__post_init__``::

    check_int("store.n_path", self.n_path, 1, 1000)
    object.__setattr__(self, "start_xy_m", parse_floats("targets.start_xy_m", v, 2, "m"))
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable, Sequence

from .errors import ConfigError


def _fmt(v: float) -> str:
    return f"{v:g}"


def _range(lo, hi, unit: str, lo_open: bool, hi_open: bool) -> str:
    u = f" {unit}" if unit else ""
    if hi is None:
        return f"{'>' if lo_open else '>='} {_fmt(lo)}{u}"
    if lo is None:
        return f"{'<' if hi_open else '<='} {_fmt(hi)}{u}"
    if not (lo_open or hi_open):
        return f"within {_fmt(lo)}..{_fmt(hi)}{u}"
    return f"in {'(' if lo_open else '['}{_fmt(lo)}, {_fmt(hi)}{')' if hi_open else ']'}{u}"


def check_int(name: str, value, lo: int | None = None, hi: int | None = None) -> int:
    """``value`` as an ``int``: an integer (numpy integers too, never a bool) in ``lo..hi``."""
    ok = isinstance(value, numbers.Integral) and not isinstance(value, bool)
    if ok and (lo is None or value >= lo) and (hi is None or value <= hi):
        return int(value)
    if lo is not None and hi is not None:
        what = f"an integer in {lo}..{hi}"
    elif lo is not None:
        what = f"an integer >= {lo}"
    else:
        what = "an integer" if hi is None else f"an integer <= {hi}"
    raise ConfigError(f"{name} must be {what}, got {value!r}")


def check_number(
    name: str,
    value,
    lo: float | None = None,
    hi: float | None = None,
    unit: str = "",
    *,
    lo_open: bool = False,
    hi_open: bool = False,
    default: float | None = None,
) -> float:
    """``value`` as a ``float``: a finite real number (never a bool) in ``[lo, hi]`` (a bound
    excluded with ``lo_open`` / ``hi_open``, unbounded when None). ``default`` is named in the
    message of an out-of-range value."""
    u = f" [{unit}]" if unit else ""
    if (
        isinstance(value, bool)
        or not isinstance(value, numbers.Real)
        or not math.isfinite(float(value))
    ):
        raise ConfigError(f"{name} must be a finite number{u}, got {value!r}")
    v = float(value)
    below = lo is not None and (v <= lo if lo_open else v < lo)
    above = hi is not None and (v >= hi if hi_open else v > hi)
    if below or above:
        hint = "" if default is None else f"; the default is {_fmt(default)} {unit}".rstrip()
        raise ConfigError(
            f"{name} must be {_range(lo, hi, unit, lo_open, hi_open)}, got {value!r}{hint}"
        )
    return v


def check_bool(name: str, value) -> bool:
    """``value`` when it is ``True`` or ``False`` (not 0 / 1, not a string)."""
    if not isinstance(value, bool):
        raise ConfigError(f"{name} must be true or false, got {value!r}")
    return value


def check_choice(name: str, value, choices: Iterable[str]) -> str:
    """``value`` when it is one of ``choices``."""
    choices = tuple(choices)
    if value not in choices:
        raise ConfigError(f"{name} must be one of {', '.join(choices)}, got {value!r}")
    return value


def parse_floats(name: str, value, n: int, unit: str = "") -> tuple[float, ...]:
    """A sequence of exactly ``n`` finite numbers as a tuple of floats."""
    u = f" [{unit}]" if unit else ""
    try:
        out = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        out = ()
    if len(out) != n or not all(math.isfinite(v) for v in out):
        raise ConfigError(f"{name} must be {n} finite numbers{u}, got {value!r}")
    return out


def parse_points(name: str, value: Sequence, dim: int = 3, unit: str = "m") -> tuple:
    """A sequence of points, each ``dim`` numbers, as a tuple of float tuples (finiteness is
    left to the caller, who can say which point is wrong)."""
    try:
        points = tuple(tuple(float(v) for v in p) for p in value)
    except (TypeError, ValueError):
        raise ConfigError(
            f"{name} must be sequences of {dim} numbers [{unit}], got {value!r}"
        ) from None
    if any(len(p) != dim for p in points):
        raise ConfigError(f"{name} must be sequences of {dim} numbers [{unit}], got {value!r}")
    return points
