"""testing: the doubles and checks that tests, benchmarks and demos share (zarr's ``testing``).

Nothing in a pipeline stage imports this package; it stands in for stages instead:

* :mod:`.paths`: synthetic :class:`~wdtgen.trace.Paths` (exact lists, planted paths, random
  indoor-like links) for the channel and extraction stages without a ray tracer;
* :mod:`.stores`: a free-space unit computation (tracer + estimator double) and small rooms,
  built into real stores by the real runner;
* :mod:`.compare`: byte-level comparison of two stores (determinism and resume checks).
* :mod:`.navfield`: the geometric TEST field, wireless scenes for the navigation stack and PIRL
  without a store (``geometric_scene``, ``room_scene``, ``geometry_only_scene``); the CLI's
  ``--test-field`` options pass it to the evaluation and the trainer.
"""

from .compare import store_differences
from .paths import paths_from_lists, planted_paths, random_indoor_paths
from .stores import C0, FreeSpaceCompute, SyntheticBuild, build_synthetic_store, synthetic_build

__all__ = [
    "C0",
    "FreeSpaceCompute",
    "SyntheticBuild",
    "build_synthetic_store",
    "paths_from_lists",
    "planted_paths",
    "random_indoor_paths",
    "store_differences",
    "synthetic_build",
]
