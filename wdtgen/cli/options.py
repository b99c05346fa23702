"""Options shared by several commands, each declared once.

* ``@maps_dir_option``: ``--maps-dir DIR`` (also ``$WDTGEN_MAPS_DIR``) -> parameter ``maps_dir``;
* ``@map_option(help, required, multiple)``: ``--map NAME|PATH`` -> parameter ``map_name``;
* ``@maps_option(default, help)``: ``--maps RANGE`` -> parameter ``maps_spec``; resolve it with
  :func:`map_names` (study labels ``A``..``U`` become Gibson names when present);
* ``@output_option(kind, help, ...)``: ``-o/--output`` a file or a folder -> parameter ``output``
  (or ``dest``);
* ``@stores_option(help)``: ``--stores DIR`` (a folder of ``<map>.zarr`` stores) -> ``stores_dir``;
* ``@test_field_option(help)``: ``--test-field`` (the geometric TEST field) -> ``test_field``;
* ``@config_file_option(help)``: ``--config FILE`` (a TOML file) -> ``config_file``;
* ``@set_option(help)``: ``--set KEY=VALUE`` (repeatable) -> ``sets``;
* ``Point(n)``: the click type of ``X,Y[,Z]`` coordinates [m].
"""

from __future__ import annotations

from collections.abc import Callable

import click

from ..floorplan.catalogue import MAPS_DIR_ENV

maps_dir_option = click.option(
    "--maps-dir",
    type=click.Path(file_okay=False),
    default=None,
    envvar=MAPS_DIR_ENV,
    show_envvar=True,
    help="Folder of real floorplans (NAME.glb_topdownmap.out, NAME.npy, NAME.png, NAME.glb, "
    "NAME.obj, NAME/mesh_z_up.obj). Gibson/Habitat data is not bundled.",
)


class Point(click.ParamType):
    """A point given as ``X,Y`` or ``X,Y,Z`` [m] -> a tuple of ``n`` floats."""

    name = "point"

    def __init__(self, n: int):
        self.n = n

    def get_metavar(self, param, ctx=None) -> str:
        return ",".join("XYZ"[: self.n])

    def convert(self, value, param, ctx):
        if isinstance(value, tuple):
            return value
        try:
            point = tuple(float(v) for v in str(value).split(","))
        except ValueError:
            point = ()
        if len(point) != self.n:
            self.fail(f"must be {self.n} comma-separated numbers [m], got {value!r}", param, ctx)
        return point


def map_option(
    help: str, *, required: bool = False, multiple: bool = False, default: str | None = None
) -> Callable:
    """``--map NAME|PATH`` -> parameter ``map_name`` (a tuple with ``multiple``)."""
    return click.option(
        "--map",
        "map_name",
        required=required,
        multiple=multiple,
        default=default,
        show_default=default is not None,
        metavar="NAME|PATH",
        help=f"{help} A built-in map (synth-A..synth-U, demo), a map name found in --maps-dir, "
        "or a file path.",
    )


def maps_option(default: str | None = None, help: str = "Maps to use.") -> Callable:
    """``--maps RANGE``: study labels (``A..O``; a Gibson name when it is in --maps-dir, else
    ``synth-<label>``), ranges like ``synth-A..synth-U``, or comma lists (``Bowlus,Adrian``)."""
    return click.option(
        "--maps",
        "maps_spec",
        default=default,
        show_default=default is not None,
        metavar="RANGE",
        help=f"{help} Study labels (A..U -> the Gibson map when present, else synth-A..U), "
        "ranges like synth-A..synth-U, or comma lists like Bowlus,Adrian.",
    )


def map_names(spec: str | None, maps_dir=None) -> list[str]:
    """The map names of a ``--maps`` value (empty for None or "")."""
    from ..floorplan import expand_map_range, study_map_name

    return [study_map_name(m, maps_dir) for m in expand_map_range(spec or "")]


def output_option(
    kind: str,
    help: str,
    *,
    required: bool = True,
    default: str | None = None,
    dest: str = "output",
    aliases: tuple[str, ...] = (),
) -> Callable:
    """``-o/--output PATH``: ``kind`` "file" (a file to write) or "dir" (a folder, created when
    missing). ``aliases``: extra option names kept for old command lines."""
    if kind not in ("file", "dir"):
        raise ValueError(f"output_option kind must be 'file' or 'dir', got {kind!r}")
    path_type = click.Path(dir_okay=False) if kind == "file" else click.Path(file_okay=False)
    return click.option(
        "-o",
        "--output",
        *aliases,
        dest,
        type=path_type,
        required=required and default is None,
        default=default,
        show_default=default is not None,
        help=help,
    )


def stores_option(help: str) -> Callable:
    """``--stores DIR`` -> parameter ``stores_dir`` (None when not given)."""
    return click.option(
        "--stores", "stores_dir", type=click.Path(file_okay=False), default=None, help=help
    )


def test_field_option(help: str) -> Callable:
    """``--test-field`` -> parameter ``test_field`` (None when not given, so a --config file
    keeps its own value)."""
    return click.option("--test-field", is_flag=True, default=None, help=help)


def config_file_option(help: str) -> Callable:
    """``--config FILE`` (a TOML file of settings) -> parameter ``config_file``."""
    return click.option(
        "--config", "config_file", type=click.Path(dir_okay=False), default=None, help=help
    )


def set_option(help: str) -> Callable:
    """``--set KEY=VALUE`` (repeatable) -> parameter ``sets``."""
    return click.option("--set", "sets", multiple=True, metavar="KEY=VALUE", help=help)
