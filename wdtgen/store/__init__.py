"""store stage: THE Zarr v3 schema (:mod:`.schema`) and the store's life cycle (:mod:`.store`).

``create_store`` -> ``write_unit`` (per unit, via the runner) -> ``mark_complete`` ->
``open_dataset`` (xarray). ``unit_arrays`` turns a unit's ``Paths`` + ``Estimates`` into the
arrays ``write_unit`` expects.

Reading: ``lattice`` (per-receiver variables as (y, x) images), ``verify_store`` /
``require_intact`` (integrity check, :mod:`.verify`), ``to_netcdf`` / ``to_mat`` (other formats,
:mod:`.formats`), ``dataset_card`` (:mod:`.card`).
"""

from .card import dataset_card
from .convert import unit_arrays, unit_arrays_for_layout
from .export import export_nyu_csv, inspect_store
from .formats import flat_attrs, nested_attrs, to_mat, to_netcdf
from .lattice import lattice, lattice_spacing_m
from .schema import DIMENSIONS, VARIABLES, VOLATILE_ATTRS, StoreLayout, Variable
from .store import (
    StaticData,
    StoreStatus,
    UnitWriter,
    config_hash,
    create_store,
    map_attrs,
    mark_complete,
    open_dataset,
    store_status,
    write_unit,
)
from .verify import Damage, VerifyReport, require_intact, verify_store

__all__ = [
    "DIMENSIONS",
    "Damage",
    "VARIABLES",
    "VOLATILE_ATTRS",
    "StaticData",
    "StoreLayout",
    "StoreStatus",
    "UnitWriter",
    "Variable",
    "VerifyReport",
    "config_hash",
    "create_store",
    "dataset_card",
    "export_nyu_csv",
    "flat_attrs",
    "inspect_store",
    "lattice",
    "lattice_spacing_m",
    "map_attrs",
    "mark_complete",
    "nested_attrs",
    "open_dataset",
    "require_intact",
    "store_status",
    "to_mat",
    "to_netcdf",
    "unit_arrays",
    "unit_arrays_for_layout",
    "verify_store",
    "write_unit",
]
