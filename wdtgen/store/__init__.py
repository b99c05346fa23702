"""store stage: THE Zarr v3 schema (:mod:`.schema`) and the store's life cycle (:mod:`.store`).

``create_store`` -> ``write_unit`` (per unit, via the runner) -> ``mark_complete`` ->
``open_dataset`` (xarray). ``unit_arrays`` turns a unit's ``Paths`` + ``Estimates`` into the
arrays ``write_unit`` expects.
"""

from .compare import store_differences
from .convert import unit_arrays, unit_arrays_for_layout
from .export import export_nyu_csv, inspect_store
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

__all__ = [
    "DIMENSIONS",
    "VARIABLES",
    "VOLATILE_ATTRS",
    "StaticData",
    "StoreLayout",
    "StoreStatus",
    "UnitWriter",
    "Variable",
    "config_hash",
    "create_store",
    "export_nyu_csv",
    "inspect_store",
    "map_attrs",
    "mark_complete",
    "open_dataset",
    "store_differences",
    "store_status",
    "unit_arrays",
    "unit_arrays_for_layout",
    "write_unit",
]
