"""The build lock of a store: one writer at a time, the holder named, stale locks taken over.

``build_lock(store_path)`` holds ``<parent>/.<store name>.lock`` for the duration of a build:

1. open (create) the lock file and take an exclusive, non-blocking ``flock`` on it. The kernel
   releases a flock when its holder dies, also on ``kill -9``, so a lock that can be taken is
   never held by a live build;
2. taken: when the file still names a previous holder (a build that was killed), that stale lock
   is taken over (reported through ``on_stale``); the file is rewritten with this holder's pid,
   host, start time and command line;
3. not taken: :class:`~wdtgen.errors.StoreError` (exit code 2) naming the holder from the file;
4. on release the file is removed (while still locked, so no second build can slip in between).

The lock is re-entrant within a process (``run_build`` and ``run_units`` both take it), and it
lives next to the store, not inside it, so it also covers the store's creation and never becomes
part of the store's bytes.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import fcntl
import json
import os
import socket
import sys
from collections.abc import Callable, Iterator
from pathlib import Path

from ..errors import OutputError, StoreError

_HELD: dict[str, int] = {}  # lock path -> re-entry depth, this process


def lock_path(store_path) -> Path:
    """``<parent>/.<name>.lock`` of a store path."""
    p = Path(store_path).absolute()
    return p.parent / f".{p.name}.lock"


def read_holder(store_path) -> dict | None:
    """The holder recorded in a store's lock file (pid, host, started_utc, command), or None."""
    try:
        return json.loads(lock_path(store_path).read_text())
    except (OSError, ValueError):
        return None


def _describe(holder: dict | None) -> str:
    if not holder:
        return "another process"
    return (
        f"pid {holder.get('pid')} on {holder.get('host')} (since {holder.get('started_utc')}: "
        f"{holder.get('command', '?')})"
    )


@contextlib.contextmanager
def build_lock(store_path, on_stale: Callable[[str], None] | None = None) -> Iterator[Path]:
    """Hold the build lock of ``store_path`` (module docstring); yields the lock file path."""
    lp = lock_path(store_path)
    key = str(lp)
    if key in _HELD:
        _HELD[key] += 1
        try:
            yield lp
        finally:
            _HELD[key] -= 1
        return
    try:
        lp.parent.mkdir(parents=True, exist_ok=True)
        fd = _acquire(lp, store_path)
    except OSError as exc:
        raise OutputError(f"cannot create the lock file {lp}: {exc.strerror}") from None
    try:
        previous = _read_fd(fd)
        if previous and previous.get("pid") != os.getpid():
            msg = (
                f"taking over the stale build lock of {store_path}: its holder "
                f"{_describe(previous)} is gone (killed?); the build resumes the store"
            )
            (on_stale or (lambda m: print(m, file=sys.stderr)))(msg)
        holder = {
            "pid": os.getpid(),
            "host": socket.gethostname(),
            "started_utc": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
            "command": " ".join(sys.argv)[:300],
        }
        os.ftruncate(fd, 0)
        os.pwrite(fd, json.dumps(holder).encode(), 0)
        os.fsync(fd)
        _HELD[key] = 1
        try:
            yield lp
        finally:
            del _HELD[key]
            with contextlib.suppress(FileNotFoundError):
                lp.unlink()  # still under the flock: nobody else holds it meanwhile
    finally:
        os.close(fd)


def _acquire(lp: Path, store_path) -> int:
    """An fd of ``lp`` holding the flock; the file must still be the one at ``lp`` afterwards
    (a releasing holder unlinks it), else try again."""
    for _ in range(100):
        fd = os.open(lp, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = _read_fd(fd)
            os.close(fd)
            raise StoreError(
                f"another build is writing {store_path} right now: {_describe(holder)}. Wait "
                f"for it to finish (it completes the store) or stop it first (kill "
                f"{holder.get('pid') if holder else 'PID'}); a killed build's lock is taken "
                "over automatically"
            ) from None
        try:
            same = os.fstat(fd).st_ino == os.stat(lp).st_ino
        except FileNotFoundError:
            same = False
        if same:
            return fd
        os.close(fd)  # the previous holder removed this file while we waited: retry
    raise StoreError(f"could not take the build lock {lp}; is another build looping on it?")


def _read_fd(fd: int) -> dict | None:
    try:
        data = os.pread(fd, 4096, 0)
        return json.loads(data.decode()) if data.strip() else None
    except (OSError, ValueError):
        return None
