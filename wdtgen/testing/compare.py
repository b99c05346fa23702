"""Byte-level comparison of two stores (determinism and resume checks)."""

from __future__ import annotations

import json
import os
from pathlib import Path

from ..store.schema import VOLATILE_ATTRS


def _files(root: Path) -> dict[str, Path]:
    out = {}
    for dirpath, _dirs, names in os.walk(root):
        for n in names:
            p = Path(dirpath) / n
            out[p.relative_to(root).as_posix()] = p
    return out


def _root_meta(path: Path, ignore: frozenset[str]) -> dict:
    meta = json.loads(path.read_text())
    meta["attributes"] = {k: v for k, v in meta.get("attributes", {}).items() if k not in ignore}
    return meta


def store_differences(a, b, ignore_attrs: frozenset[str] = VOLATILE_ATTRS) -> list[str]:
    """What differs between two local stores, file by file; empty when bitwise identical.

    Every file must match byte for byte, except the root ``zarr.json`` whose root attributes in
    ``ignore_attrs`` (creation time, timings) are left out of the comparison.
    """
    fa, fb = _files(Path(a)), _files(Path(b))
    diffs = [f"only in {a}: {k}" for k in sorted(set(fa) - set(fb))]
    diffs += [f"only in {b}: {k}" for k in sorted(set(fb) - set(fa))]
    for key in sorted(set(fa) & set(fb)):
        if key == "zarr.json":
            ma, mb = _root_meta(fa[key], ignore_attrs), _root_meta(fb[key], ignore_attrs)
            if ma != mb:
                keys = sorted(
                    k
                    for k in set(ma["attributes"]) | set(mb["attributes"])
                    if ma["attributes"].get(k) != mb["attributes"].get(k)
                )
                diffs.append(f"root metadata differs (attributes {keys})")
        elif fa[key].read_bytes() != fb[key].read_bytes():
            diffs.append(f"bytes differ: {key}")
    return diffs
