"""Integrity check of a store: every chunk present, intact and holding real data.

:func:`verify_store` (``wdtgen inspect --verify``) works in three steps:

1. **Metadata**: the root and every schema variable's ``zarr.json`` parse.
2. **Chunks**: every chunk file (a shard, or a single chunk) of every variable is read. A chunk
   that a written unit (``unit_done = 1``) or the static data needs but that is absent is
   *missing*; a chunk or shard index whose crc32c checksum does not match its bytes is
   *corrupt* (schema >= 2 stores checksum every chunk; older ones are decoded instead).
3. **Values**: the arrays are decoded and every written unit is checked against the rules the
   writer guarantees: ``link_state`` is never the padding value -1; a link that is not in outage
   has its strongest path; the padding masks of all ``path_*`` variables agree, ``path_kinds``
   holds one kind per interaction, the ``est_*`` variables share one validity mask and are
   padding in outage. A unit that breaks a rule is *padding* (marked done, data missing).

Damage is reported by variable and unit (tx, rx block). :func:`require_intact` raises
:class:`~wdtgen.errors.StoreError` (exit code 2) with that report, so commands never compute on
a damaged store (``plot``, ``export``; ``evaluate`` calls it too).
"""

from __future__ import annotations

import json
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..errors import StoreError
from . import schema
from .chunks import ArrayMeta, array_meta, read_chunk_file, scan_file
from .schema import SCHEMA_ATTR, VARIABLES_BY_NAME, StoreLayout

#: Variables whose per-path padding masks must agree (NaN / -1 where there is no path): the
#: ``(tx, rx, path)`` ones; and the estimates, which share one validity mask.
_PATH_VARS = tuple(v.name for v in schema.VARIABLES if v.dims == ("tx", "rx", "path"))
_EST_VARS = tuple(v.name for v in schema.VARIABLES if v.dims == ("tx", "rx", "est"))


@dataclass(frozen=True)
class Damage:
    """One finding: ``kind`` is ``metadata``, ``missing``, ``corrupt`` or ``padding``; ``tx`` and
    ``block`` locate the unit (None for static variables), ``rx`` the receiver range."""

    variable: str
    kind: str
    detail: str
    tx: int | None = None
    block: int | None = None
    rx: tuple[int, int] | None = None

    def format(self) -> str:
        where = ""
        if self.tx is not None:
            where = f"tx {self.tx}"
            if self.block is not None:
                where += f", rx block {self.block}"
                if self.rx is not None:
                    where += f" (rx {self.rx[0]}..{self.rx[1] - 1})"
            where += ": "
        return f"{self.variable}: {where}{self.kind} - {self.detail}"


@dataclass(frozen=True)
class VerifyReport:
    """What :func:`verify_store` found. ``ok`` when there is no damage."""

    path: Path
    schema_version: int
    complete: bool
    checksums: bool
    variables: tuple[str, ...]
    chunks_read: int
    bytes_read: int
    seconds: float
    damages: tuple[Damage, ...] = field(default_factory=tuple)

    @property
    def ok(self) -> bool:
        return not self.damages

    def format(self, limit: int = 30) -> str:
        head = (
            f"{self.path}: {len(self.variables)} variables, {self.chunks_read} chunks "
            f"({self.bytes_read / 1e6:.1f} MB) read in {self.seconds:.2f} s; checksums "
            f"{'crc32c' if self.checksums else 'none (schema < 2: decoded instead)'}"
        )
        if self.ok:
            return head + "\nintact: every chunk present, checksums and padding rules hold"
        names = sorted({d.variable for d in self.damages})
        lines = [head, f"DAMAGED: {len(self.damages)} finding(s) in {', '.join(names)}:"]
        lines += [f"  {d.format()}" for d in self.damages[:limit]]
        if len(self.damages) > limit:
            lines.append(f"  ... and {len(self.damages) - limit} more")
        lines.append(
            "The numbers of these units cannot be trusted. Rebuild the store (`wdtgen build "
            f"--config {self.path} -o NEW_DIR`) or restore it from a copy."
        )
        return "\n".join(lines)


def require_intact(path, variables: Iterable[str] | None = None, tx=None) -> VerifyReport:
    """:func:`verify_store`, raising :class:`StoreError` with the report when damaged."""
    report = verify_store(path, variables=variables, tx=tx)
    if not report.ok:
        raise StoreError(report.format())
    return report


def _unit_of(layout: StoreLayout, var: schema.Variable, chunk: tuple[int, ...]):
    """(tx, block, rx range) of a chunk index of a unit variable."""
    t, b = int(chunk[0]), int(chunk[1])
    r0 = b * layout.rx_per_unit
    return t, b, (r0, min(r0 + layout.rx_per_unit, layout.n_rx))


def verify_store(
    path,
    variables: Iterable[str] | None = None,
    tx: int | Sequence[int] | None = None,
    quick: bool = False,
) -> VerifyReport:
    """Check a store's metadata, chunks and values (module docstring); returns the report.

    variables  the schema variables to check (default: all); ``unit_done`` and ``link_state``
               are always checked, since the other checks rely on them
    tx         only these transmitters' units (default: all)
    quick      only steps 1 and 2 without reading chunk bodies: files present, shard indexes
               intact (what ``wdtgen inspect`` does without ``--verify``; milliseconds)
    Raises StoreError when ``path`` is not a wdtgen store at all.
    """
    t0 = time.perf_counter()
    root = Path(path)
    try:
        root_meta = json.loads((root / "zarr.json").read_text())
    except FileNotFoundError:
        raise StoreError(f"no store at {root} (no zarr.json)") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise StoreError(f"{root}/zarr.json is damaged ({exc}); restore the store") from None
    attrs = root_meta.get("attributes", {})
    if SCHEMA_ATTR not in attrs:
        raise StoreError(f"{root} is not a wdtgen store (no '{SCHEMA_ATTR}' attribute)")
    try:
        layout = StoreLayout.from_dict(attrs["layout"])
    except Exception as exc:  # noqa: BLE001 - any malformed layout is damage
        raise StoreError(f"{root}: the layout attribute is damaged ({exc})") from None
    version = int(attrs.get(SCHEMA_ATTR, 0))
    names = list(VARIABLES_BY_NAME) if variables is None else list(dict.fromkeys(variables))
    unknown = [n for n in names if n not in VARIABLES_BY_NAME]
    if unknown:
        raise StoreError(f"unknown variables {unknown}; expected names from docs/dataset.md")
    names = list(dict.fromkeys(["unit_done", "link_state", *names]))
    if version < 2:  # stores written before the coordinate variables existed
        names = [n for n in names if n in _schema1_names()]
    txs = _tx_scope(tx, layout.n_tx)

    damages: list[Damage] = []
    metas: dict[str, ArrayMeta] = {}
    for name in names:
        try:
            metas[name] = array_meta(name, json.loads((root / name / "zarr.json").read_text()))
        except FileNotFoundError:
            damages.append(Damage(name, "metadata", f"{name}/zarr.json is absent"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError, KeyError, TypeError) as exc:
            damages.append(Damage(name, "metadata", f"{name}/zarr.json is unreadable ({exc})"))

    done = _unit_done(root, metas.get("unit_done"), layout, damages)
    checksums = all(m.chunk_crc for m in metas.values()) and bool(metas)
    chunks_read = bytes_read = 0
    bad_vars: set[str] = {d.variable for d in damages}
    for name, am in metas.items():
        if name == "unit_done":
            continue
        var = VARIABLES_BY_NAME[name]
        n, nbytes = _check_chunks(root, am, var, layout, done, txs, version, damages, quick)
        chunks_read += n
        bytes_read += nbytes
    bad_vars = {d.variable for d in damages}
    if not quick:
        todo = [n for n in metas if n not in bad_vars and n != "unit_done"]
        _check_values(_decode(root, todo, txs, damages), layout, done, txs, damages)
    return VerifyReport(
        path=root,
        schema_version=version,
        complete=bool(attrs.get("complete", False)),
        checksums=checksums,
        variables=tuple(metas),
        chunks_read=chunks_read,
        bytes_read=bytes_read,
        seconds=time.perf_counter() - t0,
        damages=tuple(sorted(damages, key=_order)),
    )


def _order(d: Damage):
    return (d.variable, -1 if d.tx is None else d.tx, -1 if d.block is None else d.block, d.kind)


def _schema1_names() -> set[str]:
    new = {"tx", "rx", *schema.COORDINATES, "path_vertices"}
    return set(VARIABLES_BY_NAME) - new


def _tx_scope(tx, n_tx: int) -> np.ndarray:
    if tx is None:
        return np.arange(n_tx)
    arr = np.atleast_1d(np.asarray(tx, dtype=np.int64))
    if arr.size == 0 or arr.min() < 0 or arr.max() >= n_tx:
        raise StoreError(f"tx must be in 0..{n_tx - 1}, got {tx!r}")
    return np.unique(arr)


def _unit_done(root: Path, am: ArrayMeta | None, layout: StoreLayout, damages) -> np.ndarray:
    """(n_tx, n_blocks) bool of written units; all True when the record itself is damaged (so
    that every unit is checked)."""
    shape = (layout.n_tx, layout.n_blocks)
    if am is None:
        return np.ones(shape, bool)
    f = root / "unit_done" / am.key((0, 0))
    try:
        data = f.read_bytes()
    except FileNotFoundError:
        damages.append(Damage("unit_done", "missing", f"chunk file {f.relative_to(root)} absent"))
        return np.ones(shape, bool)
    bad, _ = scan_file(am, data)
    if bad:
        damages.append(Damage("unit_done", "corrupt", "checksum mismatch of the unit record"))
        return np.ones(shape, bool)
    import zarr

    try:
        arr = zarr.open_array(str(root / "unit_done"), mode="r")
        return np.asarray(arr[...]).astype(bool)
    except Exception as exc:  # noqa: BLE001 - undecodable record is damage
        damages.append(Damage("unit_done", "corrupt", f"cannot decode ({type(exc).__name__})"))
        return np.ones(shape, bool)


def _check_chunks(root, am, var, layout, done, txs, version, damages, quick) -> tuple[int, int]:
    """Step 2 for one variable; returns (chunks read, bytes read)."""
    grid = am.outer_grid()
    per = am.per_file()
    unit = var.group == "unit"
    chunks = bytes_read = 0
    tx_set = set(int(t) for t in txs)
    for outer in np.ndindex(*grid):
        if unit and outer[0] not in tx_set:
            continue
        f = root / var.name / am.key(outer)
        try:
            data, size = read_chunk_file(f, am, quick)
            bad, n = scan_file(replace(am, chunk_crc=am.chunk_crc and not quick), data, size)
            chunks += n
            bytes_read += len(data)
        except FileNotFoundError:
            bad = {tuple(i): "missing" for i in np.ndindex(*per)}
        for local, kind in sorted(bad.items()):
            idx = tuple(o * p + i for o, p, i in zip(outer, per, local))
            if any(i * c >= s for i, c, s in zip(idx, am.inner or am.outer, am.shape)):
                continue  # beyond the array edge: never written
            what = (
                f"chunk {var.name}/{am.key(idx)} absent"
                if kind == "missing"
                else f"checksum mismatch in {f.relative_to(root)}"
            )
            if not unit:
                damages.append(Damage(var.name, kind, what))
                continue
            t, b, rx = _unit_of(layout, var, idx)
            if not done[t, b]:
                continue  # not written yet: an incomplete store, not damage
            if kind == "missing" and version < 2:
                continue  # schema 1 skipped all-fill chunks; the value checks cover them
            damages.append(Damage(var.name, kind, what, t, b, rx))
    return chunks, bytes_read


def _decode(root: Path, names: list[str], txs: np.ndarray, damages) -> dict[str, np.ndarray]:
    """Step 3a: the arrays' values (unit variables for ``txs`` only); a variable that fails to
    decode is damage, localised per unit."""
    import zarr

    out = {}
    for name in names:
        var = VARIABLES_BY_NAME[name]
        try:
            arr = zarr.open_array(str(root / name), mode="r")
        except Exception as exc:  # noqa: BLE001
            damages.append(Damage(name, "metadata", f"cannot open ({type(exc).__name__}: {exc})"))
            continue
        try:
            if var.group != "unit" or len(txs) == arr.shape[0]:
                out[name] = np.asarray(arr[...])  # basic selection: much faster than oindex
            else:
                out[name] = np.stack([np.asarray(arr[int(t)]) for t in txs])
        except Exception as exc:  # noqa: BLE001 - localise below
            _localise(arr, var, txs, damages, exc)
    return out


def _localise(arr, var, txs, damages, exc) -> None:
    if var.group != "unit":
        damages.append(Damage(var.name, "corrupt", f"cannot decode ({type(exc).__name__})"))
        return
    block = arr.chunks[1]
    for t in txs:
        for b in range(-(-arr.shape[1] // block)):
            sl = slice(b * block, min((b + 1) * block, arr.shape[1]))
            try:
                arr[int(t), sl]
            except Exception as e:  # noqa: BLE001
                rx = (sl.start, sl.stop)
                what = f"cannot decode ({type(e).__name__})"
                damages.append(Damage(var.name, "corrupt", what, int(t), b, rx))


def _check_values(values: dict, layout: StoreLayout, done, txs, damages) -> None:
    """Step 3b: the padding rules of the module docstring, per written unit."""
    _check_static(values, damages)
    ls = values.get("link_state")
    if ls is None:
        return
    rb = layout.rx_per_unit
    for i, t in enumerate(txs):
        for b in np.flatnonzero(done[t]):
            sl = slice(b * rb, min((b + 1) * rb, layout.n_rx))
            rx = (sl.start, sl.stop)
            for name, detail in _unit_rules(
                {k: v[i, sl] for k, v in values.items() if VARIABLES_BY_NAME[k].group == "unit"}
            ):
                damages.append(Damage(name, "padding", detail, int(t), int(b), rx))


def _unit_rules(u: dict[str, np.ndarray]) -> Iterable[tuple[str, str]]:
    """(variable, what is wrong) for one written unit's arrays ``u`` ((n_links, ...) each)."""
    ls = u["link_state"]
    if np.any(ls < 0) or np.any(ls > 3):
        yield "link_state", f"{int(np.sum((ls < 0) | (ls > 3)))} links hold no link state"
        return
    live = ls != 3
    si = u.get("strongest_interactions")
    if si is not None and np.any((si < 0) != ~live):
        yield "strongest_interactions", "disagrees with link_state (padding where a path exists)"
    pads = {}
    for name in _PATH_VARS:
        if name in u:
            v = u[name]
            pads[name] = (v < 0) if v.dtype.kind == "i" else np.isnan(v)
    for name, pad in pads.items():
        if np.any(pad[:, 0] & live):
            yield name, f"{int(np.sum(pad[:, 0] & live))} links not in outage lack their path"
    if "path_interactions" in pads:
        ref = pads["path_interactions"]
        for name, pad in pads.items():
            if name != "path_interactions" and not np.array_equal(pad, ref):
                yield name, "padding disagrees with path_interactions"
    n_int = u.get("path_interactions")
    if n_int is not None and "path_kinds" in u:
        hops = (u["path_kinds"] >= 0).sum(axis=-1)
        if not np.array_equal(hops, np.maximum(n_int, 0)):
            yield "path_kinds", "interaction kinds do not match path_interactions (padding)"
        if "path_vertices" in u:
            fin = np.isfinite(u["path_vertices"]).all(axis=-1)
            if fin.any() and not np.array_equal(fin.sum(axis=-1), np.maximum(n_int, 0)):
                yield "path_vertices", "vertices do not match path_interactions (padding)"
    est = {n: np.isnan(u[n]) for n in _EST_VARS if n in u}
    if est:
        first, ref = next(iter(est.items()))
        for name, pad in est.items():
            if not np.array_equal(pad, ref):
                yield name, f"validity (NaN padding) disagrees with {first}"
        if np.any(~ref[~live]):
            yield first, "estimates on links in outage"


def _check_static(values: dict, damages) -> None:
    for name in ("tx_position", "rx_position"):
        v = values.get(name)
        if v is not None and not np.all(np.isfinite(v)):
            damages.append(Damage(name, "padding", "positions hold NaN (fill) values"))
        if v is None:
            continue
        for i, a in enumerate("xyz"):
            c = values.get(f"{name[:2]}_{a}")
            if c is not None and not np.array_equal(c, v[:, i]):
                damages.append(Damage(f"{name[:2]}_{a}", "padding", f"differs from {name}"))
    idx = values.get("rx_grid_index")
    if idx is not None and np.any(idx < 0):
        damages.append(Damage("rx_grid_index", "padding", "holds -1 (fill) values"))
    for name in ("floor_map", "nav_map"):
        v = values.get(name)
        if v is not None and not np.any(v == 1):
            damages.append(Damage(name, "padding", "has no free cell (all fill)"))
