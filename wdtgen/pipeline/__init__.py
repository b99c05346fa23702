"""pipeline: composes the stages into stores.

``build_store(map, out, BuildConfig())`` builds one map (``wdtgen build``); ``run_units`` is the
resumable, deterministic unit runner (in-process, process pool or dask.distributed) underneath.
"""

from .build import BuildCompute, build_store, retrace_link
from .config import BuildConfig, StoreConfig, TargetsConfig, load_config_file, to_toml
from .orchestrate import BuildSummary, run_build
from .runner import RunReport, run_units
from .units import Unit, make_units, unit_seed

__all__ = [
    "BuildCompute",
    "BuildConfig",
    "BuildSummary",
    "RunReport",
    "StoreConfig",
    "TargetsConfig",
    "Unit",
    "build_store",
    "load_config_file",
    "make_units",
    "retrace_link",
    "run_build",
    "run_units",
    "to_toml",
    "unit_seed",
]
