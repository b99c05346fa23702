"""Errors raised by wdtgen.

Every error a user can cause subclasses :class:`InputError` (exit code 2 on the command line) and
says what was expected and how to fix it. Anything else escaping the library is a bug (exit 1).
The CLI maps these to exit codes in exactly one place (:mod:`wdtgen.cli.errors`).
"""

from __future__ import annotations


class WdtgenError(Exception):
    """Base class of all errors wdtgen raises on purpose."""


class InputError(WdtgenError, ValueError):
    """Bad user input: a malformed file, an unknown name, an invalid option value (exit 2)."""


class MapNotFoundError(InputError, FileNotFoundError):
    """A ``--map`` name or path that resolves to nothing."""


class MalformedFileError(InputError):
    """A file that exists but does not have the expected content."""


class EmptyGridError(InputError):
    """A floorplan or grid without a single free cell."""


class ConfigError(InputError):
    """An invalid configuration value (range, type or combination)."""


class OutputError(InputError):
    """An output location that cannot be written, or would be overwritten without consent."""


class StoreError(InputError):
    """A Zarr store that is incomplete, from another configuration, or not a wdtgen store."""
