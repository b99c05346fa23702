"""Atomic output: every writer writes a temporary sibling and renames it into place.

One helper for every file or folder wdtgen writes::

    with atomic_path("out/demo.png") as tmp:  # a file: tmp exists (empty), same suffix
        fig.savefig(tmp)
    with atomic_path("out/demo.zarr", directory=True) as tmp:  # a folder: tmp does not exist yet
        zarr.open_group(tmp, mode="w-")

A reader sees the old content or the new one, never a half-written file: on success the
temporary replaces ``path`` (``os.replace``; a folder is swapped in with two renames), on any
failure (also Ctrl-C) it is removed and ``path`` is left as it was. Files get the permissions of
a plainly created file (0o666 minus the umask), not the owner-only mode of ``mkstemp``.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
import uuid
from collections.abc import Iterator
from pathlib import Path

from .errors import OutputError, WdtgenError

#: Infixes of the temporary siblings: ``.<name>.tmp-XXXX`` (being written) and ``.<name>.old-XXXX``
#: (a replaced folder being removed).
TMP_INFIX = ".tmp-"
OLD_INFIX = ".old-"


def _parent(path: Path) -> Path:
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise OutputError(f"cannot write {path}: folder {parent} does not exist; create it first")
    return parent


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_path(
    path: str | os.PathLike, *, directory: bool = False, suffix: str | None = None
) -> Iterator[Path]:
    """Yield a temporary sibling of ``path`` that replaces ``path`` when the block succeeds.

    directory  False: a file (created empty, ending in ``suffix``, default ``path``'s suffix, so
               writers that pick a format by suffix work); True: a folder name that does not
               exist yet (the block creates it); an existing folder at ``path`` is replaced
    Raises :class:`~wdtgen.errors.OutputError` when the parent folder is missing or not
    writable, and turns an ``OSError`` of the block (other than wdtgen's own errors) into one
    (``cannot write PATH: ...``).
    """
    path = Path(path)
    parent = _parent(path)
    try:
        if directory:
            tmp = parent / f".{path.name}{TMP_INFIX}{uuid.uuid4().hex[:12]}"
        else:
            sfx = path.suffix if suffix is None else suffix
            fd, name = tempfile.mkstemp(prefix=f".{path.name}{TMP_INFIX}", suffix=sfx, dir=parent)
            os.close(fd)
            tmp = Path(name)
    except OSError as exc:
        raise OutputError(
            f"cannot write {path}: {exc.strerror}; choose a writable location"
        ) from None
    try:
        yield tmp
        if directory:
            _swap_in(tmp, path)
        else:
            os.chmod(tmp, 0o666 & ~_umask())
            os.replace(tmp, path)
    except WdtgenError:
        raise
    except OSError as exc:
        raise OutputError(f"cannot write {path}: {exc}") from exc
    finally:
        _remove(tmp)


def _swap_in(tmp: Path, path: Path) -> None:
    """Rename the folder ``tmp`` onto ``path``, moving an existing ``path`` aside first."""
    old = None
    if path.exists() or path.is_symlink():
        old = path.parent / f".{path.name}{OLD_INFIX}{uuid.uuid4().hex[:12]}"
        os.rename(path, old)
    try:
        os.rename(tmp, path)
    except OSError:
        if old is not None:
            os.rename(old, path)
        raise
    if old is not None:
        _remove(old)


def _remove(p: Path) -> None:
    if p.is_dir() and not p.is_symlink():
        shutil.rmtree(p, ignore_errors=True)
    else:
        with contextlib.suppress(FileNotFoundError):
            p.unlink()


def save_figure(fig, path: str | os.PathLike, **savefig_kwargs) -> Path:
    """``fig.savefig`` into ``path`` atomically (format from the suffix), then close ``fig``."""
    import matplotlib.pyplot as plt

    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, **savefig_kwargs)
    finally:
        plt.close(fig)
    return Path(path)


def writable_folder(folder: str | os.PathLike, what: str = "output directory") -> Path:
    """Create ``folder`` (with its parents) if missing and check it is writable; OutputError
    (naming it as ``what``) otherwise."""
    folder = Path(folder) if str(folder) else Path(".")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create the {what} {folder}: {exc}") from exc
    if not os.access(folder, os.W_OK | os.X_OK):
        raise OutputError(f"the {what} {folder} is not writable")
    return folder


def remove_stale_temporaries(path: str | os.PathLike) -> int:
    """Delete the temporary siblings of ``path`` that a killed writer left behind; their count.

    Only for callers that know no other writer of ``path`` runs (e.g. under the build lock).
    """
    path = Path(path)
    parent = path.parent if str(path.parent) else Path(".")
    n = 0
    for infix in (TMP_INFIX, OLD_INFIX):
        for stale in parent.glob(f".{path.name}{infix}*"):
            _remove(stale)
            n += 1
    return n
