"""The package's shape, read from its source with ``ast`` (nothing is imported).

* Import layers (docs/architecture.md): a module imports only from its own subpackage, the shared
  root modules and the layers below its own. Lazy imports inside functions count too.
* No module of ``wdtgen/`` is longer than :data:`MAX_LINES` lines.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "wdtgen"
MAX_LINES = 450

#: Shared root modules: every layer may import them; they import no subpackage.
ROOT_MODULES = frozenset({"constants", "lattice", "configuration", "atomic", "validate", "errors"})
#: What each subpackage may import besides itself and the root modules (transitively closed).
#: ``antenna`` is a sibling of floorplan -> scene -> trace (element patterns and arrays need no
#: geometry); ``channel`` is where paths meet arrays.
_BELOW: dict[str, set[str]] = {
    "floorplan": set(),
    "scene": {"floorplan"},
    "trace": {"scene"},
    "antenna": set(),
    "channel": {"trace", "antenna"},
    "extract": {"channel"},
    "store": {"extract"},
    "pipeline": {"store"},
    "nav": {"pipeline"},
    "pirl": {"nav"},
    "study": {"pirl"},
    "testing": {"study"},
}
#: The top: the command line, ``python -m wdtgen`` and the package facade (``wdtgen/__init__.py``,
#: whose ``open_dataset`` forwards to ``store``) may import everything but the test kit; only
#: ``cli`` may import the test kit (the ``--test-field`` options).
TOP = {"cli": True, "__main__": False, "__init__": False}


def _closure(below: dict[str, set[str]]) -> dict[str, frozenset[str]]:
    out: dict[str, frozenset[str]] = {}

    def walk(name: str) -> frozenset[str]:
        if name not in out:
            seen: set[str] = set()
            for b in below[name]:
                seen |= {b} | walk(b)
            out[name] = frozenset(seen)
        return out[name]

    for name in below:
        walk(name)
    return out


ALLOWED = _closure(_BELOW)
STAGES = frozenset(_BELOW) - {"testing"}
SUBPACKAGES = frozenset(_BELOW)


def layer_of(module: str) -> str:
    """``wdtgen.nav.astar`` -> ``nav``; ``wdtgen.lattice`` -> ``lattice``; ``wdtgen`` ->
    ``__init__``."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def imported_modules(source: str, module: str, is_package: bool) -> list[tuple[int, str]]:
    """(line, absolute module) of every ``wdtgen`` import in ``source`` (module ``module``),
    lazy ones included; ``from wdtgen import x`` names submodule ``x`` when it is one."""
    package = module if is_package else module.rpartition(".")[0]
    out = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names if a.name.split(".")[0] == "wdtgen"]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] != "wdtgen":
                continue
            if target == "wdtgen":
                names = [a.name for a in node.names]
                subs = [n for n in names if n in SUBPACKAGES or n in ROOT_MODULES]
                out += [(node.lineno, f"wdtgen.{n}") for n in subs]
                if len(subs) < len(names):  # __version__ and the like: plain values
                    out.append((node.lineno, "wdtgen"))
            else:
                out.append((node.lineno, target))
    return out


def violation(importer: str, imported: str) -> str | None:
    """Why ``importer`` may not import ``imported`` (module names), or None when it may."""
    src, dst = layer_of(importer), layer_of(imported)
    if imported == "wdtgen" and src != "__init__":
        return None  # the package's own values (__version__), no code
    if src == dst:
        return None
    if src in ROOT_MODULES:
        return None if dst in ROOT_MODULES else f"root module {src} imports subpackage {dst}"
    if src in TOP:
        if dst == "testing" and not TOP[src]:
            return f"{src} imports the test kit"
        return None
    if dst in ROOT_MODULES:
        return None
    if dst in TOP:
        return f"{src} imports {dst} (the top)"
    if dst == "testing":
        return f"stage {src} imports the test kit (only cli may)"
    if dst not in ALLOWED[src]:
        return f"{src} imports {dst}, which is not below it"
    return None


def _modules():
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE.parent).with_suffix("")
        parts = list(rel.parts)
        is_package = parts[-1] == "__init__"
        if is_package:
            parts = parts[:-1]
        yield path, ".".join(parts), is_package


def test_every_subpackage_has_a_layer():
    found = {p.name for p in PACKAGE.iterdir() if (p / "__init__.py").exists()}
    assert found == SUBPACKAGES | {"cli"}
    roots = {p.stem for p in PACKAGE.glob("*.py")} - {"__init__", "__main__"}
    assert roots == ROOT_MODULES


def test_no_upward_import():
    bad = []
    for path, module, is_package in _modules():
        for line, imported in imported_modules(path.read_text(), module, is_package):
            why = violation(module, imported)
            if why:
                bad.append(f"{path.relative_to(PACKAGE.parent)}:{line}: {why} ({imported})")
    assert not bad, "upward imports:\n" + "\n".join(bad)


@pytest.mark.parametrize(
    ("module", "source", "flagged"),
    [
        ("wdtgen.trace.x", "from ..cli.app import main", True),
        ("wdtgen.trace.x", "def f():\n    from ..store import open_dataset\n", True),
        ("wdtgen.nav.x", "from ..pirl.train import Trainer", True),
        ("wdtgen.nav.x", "import wdtgen.testing.navfield", True),
        ("wdtgen.antenna.x", "from ..trace.paths import Paths", True),
        ("wdtgen.lattice", "from .nav import scene", True),
        ("wdtgen.__main__", "from .testing import C0", True),
        ("wdtgen.pirl.x", "from ..nav.scene import WirelessScene", False),
        ("wdtgen.study.x", "from ..pirl.policy import load_network", False),
        ("wdtgen.channel.x", "from ..antenna.array import ArrayGeometry", False),
        ("wdtgen.store.x", "from .. import __version__", False),
        ("wdtgen.testing.x", "from ..pipeline.orchestrate import run_build", False),
        ("wdtgen.cli.x", "from ..testing.navfield import geometric_scene", False),
    ],
)
def test_the_layer_check_can_fail(module, source, flagged):
    found = [violation(module, m) for _, m in imported_modules(source, module, False)]
    assert found and any(found) == flagged, found


def test_no_module_over_the_line_limit():
    long = {}
    for path, _, _ in _modules():
        n = len(path.read_text().splitlines())
        if n > MAX_LINES:
            long[str(path.relative_to(PACKAGE.parent))] = n
    assert not long, f"modules over {MAX_LINES} lines: {long}"
