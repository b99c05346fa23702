"""store stage: THE Zarr v3 schema (:mod:`.schema`) and the store's life cycle.

Writing (what :mod:`wdtgen.pipeline` uses): ``create_store`` (:mod:`.create`: validated, atomic,
resumable) -> ``UnitWriter.write`` / ``write_unit`` per unit -> ``mark_complete``
(:mod:`.write`). ``unit_arrays`` (:mod:`.convert`) turns a unit's ``Paths`` + ``Estimates``
into the arrays a unit write expects.

Reading (:mod:`.read`): ``store_status``, ``read_attrs``, ``read_layout``, ``open_dataset``
(xarray); ``lattice`` (per-receiver variables as (y, x) images), ``verify_store`` /
``require_intact`` (integrity check, :mod:`.verify`), ``to_netcdf`` / ``to_mat`` (other formats,
:mod:`.formats`), ``dataset_card`` (:mod:`.card`).
"""

from .attrs import REQUIRED_ATTRS, config_hash, map_attrs, same_build
from .card import dataset_card
from .convert import unit_arrays, unit_arrays_for_layout
from .create import StaticData, create_store, is_complete_build
from .export import export_nyu_csv, inspect_store
from .formats import flat_attrs, nested_attrs, to_mat, to_netcdf
from .lattice import lattice, lattice_spacing_m
from .read import (
    StoreStatus,
    open_dataset,
    open_group,
    read_attrs,
    read_layout,
    store_size_bytes,
    store_status,
)
from .schema import DIMENSIONS, VARIABLES, VOLATILE_ATTRS, StoreLayout, Variable
from .verify import Damage, VerifyReport, require_intact, verify_store
from .write import (
    TIMING_PREFIX,
    UnitWriter,
    check_unit_arrays,
    link_state_counts,
    mark_complete,
    remove_partial_files,
    write_unit,
)

__all__ = [
    "DIMENSIONS",
    "Damage",
    "REQUIRED_ATTRS",
    "VARIABLES",
    "VOLATILE_ATTRS",
    "StaticData",
    "StoreLayout",
    "StoreStatus",
    "TIMING_PREFIX",
    "UnitWriter",
    "Variable",
    "VerifyReport",
    "check_unit_arrays",
    "config_hash",
    "create_store",
    "dataset_card",
    "export_nyu_csv",
    "flat_attrs",
    "inspect_store",
    "is_complete_build",
    "lattice",
    "lattice_spacing_m",
    "link_state_counts",
    "map_attrs",
    "mark_complete",
    "nested_attrs",
    "open_dataset",
    "open_group",
    "read_attrs",
    "read_layout",
    "remove_partial_files",
    "require_intact",
    "same_build",
    "store_size_bytes",
    "store_status",
    "to_mat",
    "to_netcdf",
    "unit_arrays",
    "unit_arrays_for_layout",
    "verify_store",
    "write_unit",
]
