"""THE schema of a wdtgen Zarr v3 store: every dimension, variable, attribute and chunk rule.

One store per map (e.g. ``Bowlus.zarr``): a flat root group that ``xarray.open_zarr(path)`` reads,
because every array carries Zarr v3 ``dimension_names``. Variables fall in three groups:

* ``static``  written once when the store is created (positions, grids);
* ``unit``    written per (tx, rx-block) unit by the runner, dims start with ``(tx, rx)``;
* ``record``  bookkeeping (``unit_done``), written after the data of each unit.

Padding: float variables use NaN, integer variables -1 (``fill`` below), so a reader can tell a
missing path from a real one. Everything else in :mod:`wdtgen.store` and ``docs/dataset.md`` is
derived from the tables in this module.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from ..errors import ConfigError
from ..validate import check_int

#: Bumped when a variable, dimension or attribute changes meaning. 2: coordinate variables,
#: ``path_vertices``, crc32c checksums on every chunk, ``est_peak_frac`` as max/mean of the
#: correlation, ``dataset_card``.
SCHEMA_VERSION = 2

#: Root attribute that marks a group as a wdtgen store (value: SCHEMA_VERSION).
SCHEMA_ATTR = "wdtgen_schema"

#: link_state codes (same as :mod:`wdtgen.trace.paths`).
LINK_STATE_CODES = {0: "LOS", 1: "first-order NLOS", 2: "higher-order NLOS", 3: "outage"}

#: path_kinds codes (same as :mod:`wdtgen.trace.paths`).
KIND_CODES = {0: "reflection", 1: "diffraction", 2: "transmission"}


@dataclass(frozen=True)
class Dimension:
    name: str
    description: str


DIMENSIONS: tuple[Dimension, ...] = (
    Dimension("tx", "transmitter (target) index"),
    Dimension("rx", "receiver index, row-major over the RX lattice points on free floor"),
    Dimension("path", "stored ground-truth path, strongest first (default 25)"),
    Dimension("est", "estimated path, strongest SNR first (5)"),
    Dimension("hop", "interaction along a path, from TX to RX (max interactions)"),
    Dimension("xyz", "world coordinate x, y, z"),
    Dimension("grid_axis", "lattice axis (row, col)"),
    Dimension("floor_row", "row of the native floorplan grid"),
    Dimension("floor_col", "column of the native floorplan grid"),
    Dimension("nav_row", "row of the navigation grid"),
    Dimension("nav_col", "column of the navigation grid"),
    Dimension("rx_block", "block of rx_per_unit consecutive receivers (one work unit per tx)"),
)
DIMENSION_NAMES = tuple(d.name for d in DIMENSIONS)


@dataclass(frozen=True)
class Variable:
    """One stored array: name, dims, numpy dtype, fill/padding value, units, description."""

    name: str
    dims: tuple[str, ...]
    dtype: str
    fill: float | int
    units: str
    description: str
    group: str  # "static" | "unit" | "record"
    extra_attrs: tuple[tuple[str, object], ...] = ()

    @property
    def np_dtype(self) -> np.dtype:
        return np.dtype(self.dtype)

    def attrs(self) -> dict:
        """The attributes stored on the array (units, description and any extras)."""
        out: dict = {"units": self.units, "description": self.description}
        out.update(dict(self.extra_attrs))
        return out


_NAN = math.nan
_LS_FLAGS = (("flag_values", list(LINK_STATE_CODES)), ("flag_meanings", "LOS NLOS1 NLOS2 outage"))
_KIND_FLAGS = (
    ("flag_values", [-1, *KIND_CODES]),
    ("flag_meanings", "padding reflection diffraction transmission"),
)


def _var(name, dims, dtype, units, description, group="unit", flags=()) -> Variable:
    """A variable with the schema's padding for its dtype: NaN (float), 0 (uint8), -1 (int)."""
    kind = np.dtype(dtype).kind
    fill = _NAN if kind == "f" else 0 if kind == "u" else -1
    return Variable(name, dims, dtype, fill, units, description, group, flags)


def _static(name, dims, dtype, units, description) -> Variable:
    return _var(name, dims, dtype, units, description, "static")


def _path(name, units, description, dtype="float32") -> Variable:
    """A per-path variable of a link: dims (tx, rx, path)."""
    return _var(name, ("tx", "rx", "path"), dtype, units, description)


def _est(name, units, description) -> Variable:
    """A per-estimate variable of a link: dims (tx, rx, est), float32."""
    return _var(name, ("tx", "rx", "est"), "float32", units, description)


# One row per stored array: name, (dims,) dtype, units, description; the fill follows the dtype.
VARIABLES: tuple[Variable, ...] = (
    # --- static: coordinates (xarray reads them as coordinates, see COORDINATES) ----------
    _static("tx", ("tx",), "int32", "1", "transmitter index 0..n_tx-1 (dimension coordinate)"),
    _static("rx", ("rx",), "int32", "1", "receiver index 0..n_rx-1 (dimension coordinate)"),
    _static("tx_x", ("tx",), "float64", "m", "transmitter x, world frame"),
    _static("tx_y", ("tx",), "float64", "m", "transmitter y, world frame"),
    _static("tx_z", ("tx",), "float64", "m", "transmitter height z above the floor"),
    _static("rx_x", ("rx",), "float64", "m", "receiver x, world frame"),
    _static("rx_y", ("rx",), "float64", "m", "receiver y, world frame"),
    _static("rx_z", ("rx",), "float64", "m", "receiver height z above the floor"),
    _static(
        "rx_row",
        ("rx",),
        "int32",
        "1",
        "RX lattice row (y = -row * spacing), as rx_grid_index[:, 0]",
    ),
    _static(
        "rx_col",
        ("rx",),
        "int32",
        "1",
        "RX lattice column (x = col * spacing), as rx_grid_index[:, 1]",
    ),
    # --- static --------------------------------------------------------------------------
    _static("tx_position", ("tx", "xyz"), "float64", "m", "transmitter position, world frame"),
    _static("rx_position", ("rx", "xyz"), "float64", "m", "receiver position, world frame"),
    _static(
        "rx_grid_index",
        ("rx", "grid_axis"),
        "int32",
        "1",
        "(row, col) of the receiver on the world-anchored RX lattice: x = col * spacing, "
        "y = -row * spacing (0-based; the nyu-csv export writes them 1-based)",
    ),
    _static(
        "floor_map",
        ("floor_row", "floor_col"),
        "uint8",
        "1",
        "native floorplan grid: 0 outside, 1 free floor, 2 border; cell (row, col) centre at "
        "x = origin_x + col * resolution_m, y = origin_y - row * resolution_m",
    ),
    _static(
        "nav_map",
        ("nav_row", "nav_col"),
        "uint8",
        "1",
        "navigation occupancy grid: 1 free, 0 blocked; same cell convention as floor_map",
    ),
    # --- per unit: link summary ----------------------------------------------------------
    _var(
        "link_state",
        ("tx", "rx"),
        "int8",
        "1",
        "0 LOS, 1 first-order NLOS, 2 higher-order NLOS, 3 outage (-1: not computed yet)",
        flags=_LS_FLAGS,
    ),
    _var(
        "strongest_interactions",
        ("tx", "rx"),
        "int8",
        "1",
        "number of interactions of the strongest path (-1 in outage)",
    ),
    # --- per unit: ground-truth paths ----------------------------------------------------
    _path("path_gain_db", "dB", "path gain 20 log10 |a| between isotropic antennas (NaN padding)"),
    _path(
        "path_phase_deg", "deg", "phase of the complex path gain a, in (-180, 180] (NaN padding)"
    ),
    _path("path_delay_s", "s", "absolute propagation delay (NaN padding)"),
    _path(
        "path_aoa_az_deg",
        "deg",
        "azimuth of arrival (direction the wave arrives from, seen at the RX), world frame, "
        "(-180, 180] counter-clockwise from +x (NaN padding)",
    ),
    _path("path_aoa_el_deg", "deg", "elevation of arrival above the horizontal (NaN padding)"),
    _path(
        "path_aod_az_deg",
        "deg",
        "azimuth of departure at the TX, world frame, (-180, 180] (NaN padding)",
    ),
    _path("path_aod_el_deg", "deg", "elevation of departure above the horizontal (NaN padding)"),
    _path(
        "path_interactions",
        "1",
        "number of interactions of the path, 0 = direct (-1 padding)",
        "int8",
    ),
    _var(
        "path_kinds",
        ("tx", "rx", "path", "hop"),
        "int8",
        "1",
        "kind of each interaction from TX to RX: 0 reflection, 1 diffraction, 2 transmission "
        "(-1 padding)",
        flags=_KIND_FLAGS,
    ),
    _var(
        "path_vertices",
        ("tx", "rx", "path", "hop", "xyz"),
        "float32",
        "m",
        "world coordinates of each interaction point from TX to RX: the path runs tx_position "
        "-> vertex 0 -> ... -> vertex n-1 -> rx_position, n = path_interactions (NaN padding)",
    ),
    # --- per unit: estimates -------------------------------------------------------------
    _est(
        "est_snr_db", "dB", "SNR of the estimated path (beam sweep + CP decomposition; NaN invalid)"
    ),
    _est(
        "est_aoa_az_deg",
        "deg",
        "estimated azimuth of arrival, world frame, (-180, 180] (NaN invalid)",
    ),
    _est(
        "est_aod_az_deg",
        "deg",
        "estimated azimuth of departure, world frame, (-180, 180] (NaN invalid)",
    ),
    _est(
        "est_delay_s",
        "s",
        "estimated delay relative to the strongest tap of the link (NaN invalid)",
    ),
    _est(
        "est_peak_frac",
        "1",
        "peak-to-mean ratio max_d |y(d)| / mean_d |y(d)| of the path's delay correlation y "
        "(the measurement combined with the estimated RX and TX beams), the original "
        "peakFrac definition; in [1, 2 half_window + 1] (NaN invalid)",
    ),
    # --- record ---------------------------------------------------------------------------
    _var(
        "unit_done",
        ("tx", "rx_block"),
        "uint8",
        "1",
        "1 once every unit variable of this (tx, rx block) is written (written after the data)",
        "record",
    ),
)

VARIABLES_BY_NAME = {v.name: v for v in VARIABLES}

#: Variables xarray opens as (non-index) coordinates, listed in the root ``coordinates``
#: attribute (CF convention); ``tx`` and ``rx`` are dimension coordinates by their names.
COORDINATES = ("tx_x", "tx_y", "tx_z", "rx_x", "rx_y", "rx_z", "rx_row", "rx_col")
STATIC_VARIABLES = tuple(v.name for v in VARIABLES if v.group == "static")
UNIT_VARIABLES = tuple(v.name for v in VARIABLES if v.group == "unit")

#: Root attributes, name -> description (documented in docs/dataset.md).
ROOT_ATTRIBUTES: dict[str, str] = {
    SCHEMA_ATTR: "schema version of this store (marks the group as a wdtgen store)",
    "wdtgen_version": "version of wdtgen that created the store",
    "config": "the full resolved configuration (JSON); rebuilding from it gives the same store",
    "config_sha256": "sha256 of the canonical JSON of `config`; guards against mixing builds",
    "seed": "run seed; unit seeds derive from it (see wdtgen.pipeline.units.unit_seed)",
    "map_name": "floorplan name",
    "map_source": "where the floorplan came from (file path or procedural:<name>)",
    "map_sha256": "sha256 of the floorplan input bytes (or of the generator recipe)",
    "layout": "array sizes and chunking (n_tx, n_rx, n_path, n_est, n_hop, rx_per_unit, ...)",
    "created_utc": "ISO 8601 creation time (volatile)",
    "complete": "true only once every unit is written and the store is finalised",
    "completed_utc": "ISO 8601 completion time (volatile)",
    "stage_timings_s": "wall-clock seconds per pipeline stage (volatile)",
    "link_state_counts": "number of links per link state over the whole store",
    "coordinates": "names of the coordinate variables (CF convention, read by xarray)",
    "dataset_card": "human-readable dataset card (Markdown): provenance, schema, how to cite the "
    "map source, licence of the data (`wdtgen inspect --card`)",
}

#: Root attributes that legitimately differ between two builds of the same configuration.
VOLATILE_ATTRS = frozenset({"created_utc", "completed_utc", "stage_timings_s"})

#: Attribute of ``unit_done``: receivers per unit (rx block), as ``layout.rx_per_unit``.
UNIT_SIZE_ATTR = "rx_per_unit"


@dataclass(frozen=True)
class StoreLayout:
    """Sizes and chunking of one store.

    n_tx, n_rx       transmitters and receivers
    n_path           stored ground-truth paths per link (default 25)
    n_est            estimated paths per link (5)
    n_hop            max interactions per path
    floor_shape      (rows, cols) of the native floorplan grid
    nav_shape        (rows, cols) of the navigation grid
    rx_per_unit      receivers per work unit (one rx block) and per chunk along ``rx`` (1024)
    blocks_per_shard rx blocks per shard file (default 16: one shard per tx for 16k receivers)
    """

    n_tx: int
    n_rx: int
    floor_shape: tuple[int, int]
    nav_shape: tuple[int, int]
    n_path: int = 25
    n_est: int = 5
    n_hop: int = 6
    rx_per_unit: int = 1024
    blocks_per_shard: int = 16

    def __post_init__(self) -> None:
        for name in ("n_tx", "n_rx", "n_path", "n_est", "n_hop", "rx_per_unit", "blocks_per_shard"):
            object.__setattr__(self, name, check_int(f"layout.{name}", getattr(self, name), 1))
        for name in ("floor_shape", "nav_shape"):
            shape = tuple(int(s) for s in getattr(self, name))
            if len(shape) != 2 or min(shape) < 1:
                raise ConfigError(f"layout.{name} must be (rows, cols) >= 1, got {shape}")
            object.__setattr__(self, name, shape)

    @property
    def n_blocks(self) -> int:
        """Number of rx blocks (units per tx), ceil(n_rx / rx_per_unit)."""
        return -(-self.n_rx // self.rx_per_unit)

    def sizes(self) -> dict[str, int]:
        """Dimension name -> size."""
        return {
            "tx": self.n_tx,
            "rx": self.n_rx,
            "path": self.n_path,
            "est": self.n_est,
            "hop": self.n_hop,
            "xyz": 3,
            "grid_axis": 2,
            "floor_row": self.floor_shape[0],
            "floor_col": self.floor_shape[1],
            "nav_row": self.nav_shape[0],
            "nav_col": self.nav_shape[1],
            "rx_block": self.n_blocks,
        }

    def shape(self, var: Variable) -> tuple[int, ...]:
        sizes = self.sizes()
        return tuple(sizes[d] for d in var.dims)

    def chunks_and_shards(self, var: Variable) -> tuple[tuple[int, ...], tuple[int, ...] | None]:
        """Chunk shape and shard shape (None: unsharded) of a variable.

        Unit variables: chunk (1, rx_per_unit, ...), shard (1, rx_per_unit * blocks_per_shard,
        ...)
        capped at the padded rx extent, so a map is a few files per variable and tx.
        Static and record variables: one chunk.
        """
        shape = self.shape(var)
        if var.group != "unit":
            return tuple(max(1, s) for s in shape), None
        rest = shape[2:]
        chunk = (1, min(self.rx_per_unit, self.n_rx), *rest)
        per_shard = min(self.blocks_per_shard, self.n_blocks)
        if per_shard <= 1:
            return chunk, None
        return chunk, (1, chunk[1] * per_shard, *rest)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["floor_shape"] = list(self.floor_shape)
        d["nav_shape"] = list(self.nav_shape)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> StoreLayout:
        """The inverse of :meth:`to_dict`; also reads the ``rx_block`` of stores written before
        it was named ``rx_per_unit``."""
        d = dict(d)
        if "rx_block" in d:
            d.setdefault("rx_per_unit", d.pop("rx_block"))
        return cls(
            **{**d, "floor_shape": tuple(d["floor_shape"]), "nav_shape": tuple(d["nav_shape"])}
        )


#: Compression of every chunk (zstd, deterministic for identical bytes). Every chunk and every
#: shard index then ends in a crc32c checksum, so damage is detected (``wdtgen inspect --verify``).
ZSTD_LEVEL = 3
