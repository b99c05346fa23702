"""Configuration of the ray tracer (:class:`TraceConfig`) and its numerical tolerances."""

from __future__ import annotations

from dataclasses import asdict, dataclass

from ..errors import ConfigError

#: Engines: ``embree`` (production: ray-shooting discovery + exact 2D image method + Embree
#: occlusion) and ``reference`` (exhaustive 3D image method, brute-force occlusion; small scenes).
ENGINES = ("embree", "reference")
#: Polarisation models: ``jones`` (full tracking of the field vector through every interaction)
#: and ``te-tm`` (first order: TE coefficients on walls, TM on floor and ceiling, scalar product).
POLARIZATIONS = ("jones", "te-tm")

#: Geometric tolerances [m] (one place, as trimesh.constants does). Occlusion legs are shortened
#: by ``OCCLUSION_EPS_M`` at both ends so the facets a path touches do not block it.
OCCLUSION_EPS_M = 1e-4
#: A reflection point must lie on its wall segment within this tolerance [m] (containment).
CONTAINMENT_EPS_M = 1e-9
#: Points closer than this to a wall's plane count as *on* it (not in front) [m].
SIDE_EPS_M = 1e-9
#: Ring vertices whose free-space angle exceeds pi by more than this [rad] are diffracting wedges
#: (convex corners, wall ends, door frames); near-flat vertices of simplified curved walls are not.
MIN_WEDGE_TURN_RAD = 0.2618  # 15 degrees
#: On raster (pixel-exact) wall outlines the diffracting wedges are the corners of the outline
#: simplified at this tolerance [m]: the building's corners, not every 5 cm pixel step.
RASTER_WEDGE_TOLERANCE_M = 0.05
#: Angles closer than this to a face (phi = 0 or n pi) count as on the face: no diffraction [rad].
PHI_EPS = 1e-9
#: Points closer than this to an edge (horizontally) get no diffracted path from it [m].
MIN_EDGE_DISTANCE_M = 1e-6
#: Offset of an edge's discovery origin into its free angle [m] (rays from the vertex itself
#: would start on the wedge's own faces).
EDGE_ORIGIN_OFFSET_M = 1e-5
#: Strict-mode tolerance on the law of reflection (|cos in - cos out|, coplanarity).
STRICT_ANGLE_TOL = 1e-6


@dataclass(frozen=True)
class TraceConfig:
    """What the tracer traces and how.

    max_reflections      reflections per path on walls, floor and ceiling (0..6, default 3), also
                         on diffracted paths (a diffraction anywhere in the chain of reflections)
    diffraction          UTD edge diffraction on the vertical wedges (default True)
    max_diffractions     diffractions per path when ``diffraction``: 1 (default) or 2 (D-D)
    diffraction_range_db diffracted paths more than this below the strongest path of their link
                         are dropped [dB] (default 40, below the noise of the beam-sweep
                         measurement in all but the strongest links; None keeps all); it also
                         prunes the candidate search exactly (``diffraction.py``)
    n_edge_discovery_rays  azimuths each lit edge shoots into its free angle to discover the wall
                         sequences after a diffraction (2^8..2^20, default 2^12, bisection-refined)
    transmission         legs may cross walls, multiplied by the slab transmission coefficient
                         (default False)
    max_transmissions    at most this many wall crossings per path when ``transmission`` (1..4)
    max_paths            paths kept per link, strongest first (1..10000, default 250)
    outage_threshold_db  a path counts for the link state above this path gain [dB] (-200)
    rx_block_size        receivers refined per block (memory bound; results do not depend on it)
    n_discovery_rays     azimuths shot from the TX to discover wall sequences (2^10..2^22); the
                         discovery is refined by bisection wherever neighbouring rays disagree
    engine               "embree" (default) or "reference" (slow exhaustive engine for tests)
    polarization         "jones" (default: the field vector is tracked through every bounce) or
                         "te-tm" (first order: TE on walls, TM on floor/ceiling, scalar)
    strict               check the law of reflection and facet containment at every vertex of every
                         path and raise :class:`StrictCheckError` on violation (tests switch it on)
    """

    max_reflections: int = 3
    diffraction: bool = True
    max_diffractions: int = 1
    diffraction_range_db: float | None = 40.0
    n_edge_discovery_rays: int = 1 << 12
    transmission: bool = False
    max_transmissions: int = 1
    max_paths: int = 250
    outage_threshold_db: float = -200.0
    rx_block_size: int = 1024
    n_discovery_rays: int = 1 << 16
    engine: str = "embree"
    strict: bool = False
    polarization: str = "jones"

    def __post_init__(self) -> None:
        def _int(name: str, lo: int, hi: int) -> None:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
                raise ConfigError(f"TraceConfig.{name} must be an integer in {lo}..{hi}, got {v!r}")

        _int("max_reflections", 0, 6)
        _int("max_diffractions", 1, 2)
        _int("n_edge_discovery_rays", 1 << 8, 1 << 20)
        rng = self.diffraction_range_db
        if rng is not None and (
            isinstance(rng, bool) or not isinstance(rng, int | float) or not 0.0 < rng <= 400.0
        ):
            raise ConfigError(
                f"TraceConfig.diffraction_range_db must be in (0, 400] dB or None, got {rng!r}"
            )
        _int("max_transmissions", 1, 4)
        _int("max_paths", 1, 10000)
        _int("rx_block_size", 1, 1 << 20)
        _int("n_discovery_rays", 1 << 10, 1 << 22)
        for name in ("diffraction", "transmission", "strict"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(
                    f"TraceConfig.{name} must be True or False, got {getattr(self, name)!r}"
                )
        thr = self.outage_threshold_db
        if isinstance(thr, bool) or not isinstance(thr, int | float) or not -400.0 <= thr <= 0.0:
            raise ConfigError(f"TraceConfig.outage_threshold_db must be in -400..0 dB, got {thr!r}")
        if self.engine not in ENGINES:
            raise ConfigError(f"TraceConfig.engine must be one of {ENGINES}, got {self.engine!r}")
        if self.polarization not in POLARIZATIONS:
            raise ConfigError(
                f"TraceConfig.polarization must be one of {POLARIZATIONS}, "
                f"got {self.polarization!r}"
            )

    @property
    def max_depth(self) -> int:
        """D: interactions a path can hold (reflections, diffractions, transmissions)."""
        # A diffracted path carries its edges plus up to max_reflections reflections.
        d = max(self.max_reflections + (self.max_diffractions if self.diffraction else 0), 1)
        return d + (self.max_transmissions if self.transmission else 0)

    def to_dict(self) -> dict:
        return asdict(self)
