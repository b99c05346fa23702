"""The tracer's entry point :func:`trace`: one TX to many receivers -> :class:`Paths`.

Embree engine (default), per TX:

1. Scene preprocessing (``Geometry``, walls-only Embree scene ``WallRays``), once per call.
2. Candidate discovery: wall sequences up to ``max_reflections`` by ray shooting from the TX with
   bisection refinement (``discovery.py``); the heads of the edges the TX lights, directly or
   through walls (and, with ``max_diffractions=2``, through another edge) (``wedges.py``).
3. Receivers in blocks of ``rx_block_size``: specular paths by the exact 2D image method with
   Embree occlusion and analytic floor/ceiling unfolding (``specular.py``, optional wall
   transmission); diffracted paths: the tails of the lit edges to the block (per-scene edge
   discovery, ``wedges.py``) joined to the heads, searched best first per link with exact
   pruning (``diffraction.py``).
4. Per block: strongest ``max_paths`` per link, interaction points and angles written into the
   preallocated output (``assemble.Output``); link states at the end. Every per-link result
   depends only on that link, so the output is bitwise identical for any block size or thread
   count.

Reference engine (``engine="reference"``, ``reference.py``): exhaustive 3D image method over all
facet sequences (walls, floor, ceiling) with brute-force occlusion, for small scenes in tests.
"""

from __future__ import annotations

import time
from contextlib import contextmanager

import numpy as np

from ..errors import ConfigError
from ..scene.model import Scene
from .assemble import Output, PathGroup
from .chains import concat
from .config import TraceConfig
from .diffraction import Joins
from .diffraction_bounds import TopK, reflection_envelope
from .discovery import discover_sequences
from .edge_chains import EdgeCache, extend_heads, tails
from .geometry import Geometry, WallRays
from .kernels import coefficient_table
from .paths import Paths
from .specular import specular_groups
from .wedges import tx_heads


def _check_points(scene: Scene, tx_position, rx_positions) -> tuple[np.ndarray, np.ndarray]:
    tx = np.asarray(tx_position, dtype=np.float64)
    rx = np.asarray(rx_positions, dtype=np.float64)
    if tx.shape != (3,) or not np.all(np.isfinite(tx)):
        raise ConfigError(f"tx_position must be 3 finite coordinates [m], got shape {tx.shape}")
    if rx.ndim != 2 or rx.shape[1] != 3 or not np.all(np.isfinite(rx)):
        raise ConfigError(f"rx_positions must be an (L, 3) finite array [m], got shape {rx.shape}")
    h = scene.height_m
    for name, z in (("tx_position", tx[2:3]), ("rx_positions", rx[:, 2])):
        if np.any((z <= 0.0) | (z >= h)):
            raise ConfigError(
                f"{name}: heights must lie strictly between the floor (0 m) and the ceiling "
                f"({h} m); got z in [{z.min():g}, {z.max():g}] m"
            )
    return tx, rx


try:  # NumPy's switch for madvise(MADV_HUGEPAGE) on its large allocations (private API)
    from numpy._core.multiarray import _get_madvise_hugepage, _set_madvise_hugepage
except ImportError:  # pragma: no cover (NumPy < 2)
    try:
        from numpy.core.multiarray import _get_madvise_hugepage, _set_madvise_hugepage
    except ImportError:
        _get_madvise_hugepage = _set_madvise_hugepage = None

#: Let NumPy ask for transparent huge pages on the tracer's large arrays. Off: the tracer
#: allocates and frees hundreds of MB of short-lived arrays per TX (tails, occlusion rays,
#: discovery bounces); a huge-page fault zeroes a whole fresh 2 MB page, which on the
#: benchmark VM cost 1.1-2.1 s of system time per Bowlus trace (about 5 ms per huge page)
#: against 0.2-0.3 s with ordinary pages (docs/tracer.md). No effect on any result.
NUMPY_HUGEPAGES = False


@contextmanager
def _numpy_hugepages(enabled: bool):
    """NumPy's huge-page madvise set to ``enabled`` inside the block (restored after)."""
    if _set_madvise_hugepage is None:
        yield
        return
    before = bool(_get_madvise_hugepage())
    _set_madvise_hugepage(enabled)
    try:
        yield
    finally:
        _set_madvise_hugepage(before)


#: TXs whose discovery a :class:`Tracer` remembers.
_TX_CACHE_SIZE = 4


class Tracer:
    """A scene prepared for tracing (geometry arrays + Embree scene), reusable across TXs."""

    def __init__(self, scene: Scene, config: TraceConfig | None = None) -> None:
        self.scene = scene
        self.config = config = TraceConfig() if config is None else config
        self.geometry = Geometry.from_scene(scene)
        self.rays = WallRays(scene) if config.engine == "embree" else None
        self.stats: dict[str, float] = {}
        # TX-only work (discovery, lit edges) of the last few TXs: the pipeline traces one TX
        # in several receiver slices, each a separate call.
        self._tx_cache: dict[bytes, tuple] = {}
        # Scene-only work of the diffraction (edge discovery, edge -> edge chains).
        self.edges = None
        self.envelope = reflection_envelope(self.geometry)
        self.envelope_tm = reflection_envelope(self.geometry, tm_only=True)
        self.coefficients = coefficient_table(self.geometry)
        if self.rays is not None:
            self.edges = EdgeCache(
                self.geometry, self.rays, config.max_reflections, config.n_edge_discovery_rays
            )

    def _tx_work(self, tx: np.ndarray) -> tuple:
        """Step 2 for ``tx``: (wall sequences, heads by diffraction count), memoised."""
        key = tx.tobytes()
        if key not in self._tx_cache:
            cfg, geom, rays = self.config, self.geometry, self.rays
            n_tr = cfg.max_transmissions if cfg.transmission else 0
            sequences = discover_sequences(
                rays, geom, tx[:2], cfg.max_reflections, cfg.n_discovery_rays, n_tr
            )
            heads = []
            if cfg.diffraction:
                q = cfg.max_reflections + 1
                plain = tx_heads(geom, rays, tx, sequences, q)
                heads.append(plain)
                if cfg.max_diffractions >= 2 and len(plain):
                    heads.append(extend_heads(geom, plain, self.edges, cfg.max_reflections, q))
            if len(self._tx_cache) >= _TX_CACHE_SIZE:
                self._tx_cache.pop(next(iter(self._tx_cache)))
            self._tx_cache[key] = (sequences, heads)
        return self._tx_cache[key]

    def _diffraction_groups(
        self, tx: np.ndarray, block: np.ndarray, heads: list, groups: list[PathGroup]
    ) -> list[PathGroup]:
        """Step 3b: the diffracted path group of one block (``wedges.py``, ``diffraction.py``)."""
        cfg, geom = self.config, self.geometry
        every = concat(heads, cfg.max_reflections + 1)
        if len(every) == 0:
            return []
        m = cfg.max_reflections
        edges = np.unique(every.edge)
        fewest = np.full(len(geom.wedge_pos), m + 1, dtype=np.int64)
        np.minimum.at(fewest, every.edge, every.n_walls)
        c0 = time.process_time()
        self.edges.prepare(edges)
        c1 = time.process_time()
        tl = tails(geom, self.rays, self.edges, edges, m - fewest[edges], block[:, :2], max(m, 1))
        c2 = time.process_time()
        top = TopK(len(block), cfg.max_paths, cfg.diffraction_range_db)
        for g in groups:
            top.offer(g.link, g.gain)
        joins = Joins(
            geom,
            tx,
            block,
            every,
            m,
            cfg.max_depth,
            cfg.strict,
            self.envelope,
            self.coefficients,
            self.envelope_tm,
        )
        g = joins.group(tl, top)
        self._add("cpu_edge_discovery", c1 - c0)
        self._add("cpu_tails", c2 - c1)
        self._add("cpu_search", time.process_time() - c2)
        names = ("diff_joins", "diff_bounded", "diff_walked", "diff_kept")
        for name, v in zip(names, joins.counts, strict=True):
            self._add(name, float(v))
        self._add("diff_tails", float(len(tl)))
        return [] if g is None else [g]

    def _add(self, key: str, value: float) -> None:
        self._counts[key] = self._counts.get(key, 0.0) + value

    def trace(self, tx_position, rx_positions) -> Paths:
        """Paths from ``tx_position (3,)`` to ``rx_positions (L, 3)`` [m]."""
        with _numpy_hugepages(NUMPY_HUGEPAGES):
            return self._trace(tx_position, rx_positions)

    def _trace(self, tx_position, rx_positions) -> Paths:
        cfg = self.config
        tx, rx = _check_points(self.scene, tx_position, rx_positions)
        if cfg.engine == "reference":
            from .reference import trace_reference

            return trace_reference(self.scene, self.geometry, tx, rx, cfg)
        geom, rays = self.geometry, self.rays
        n_rays0, sec0, t0 = rays.n_rays, rays.seconds, time.perf_counter()
        depth = cfg.max_depth
        n_tr = cfg.max_transmissions if cfg.transmission else 0
        self._counts: dict[str, float] = {}
        c0 = time.process_time()
        sequences, heads = self._tx_work(tx)
        self._add("cpu_tx_work", time.process_time() - c0)
        n_rays_disc = rays.n_rays - n_rays0
        out = Output(
            len(rx), cfg.max_paths, depth, cfg.outage_threshold_db, cfg.diffraction_range_db
        )
        for start in range(0, max(len(rx), 1), cfg.rx_block_size):
            block = rx[start : start + cfg.rx_block_size]
            c0 = time.process_time()
            groups = specular_groups(
                geom,
                rays,
                tx,
                block,
                sequences,
                cfg.max_reflections,
                n_tr,
                depth,
                cfg.strict,
                cfg.polarization,
            )
            self._add("cpu_specular", time.process_time() - c0)
            if cfg.diffraction and heads:
                groups += self._diffraction_groups(tx, block, heads, groups)
            c0 = time.process_time()
            out.fill(groups, start, len(block))
            self._add("cpu_assembly", time.process_time() - c0)
        paths = out.paths(tx, rx)
        self.stats = {
            "n_sequences": float(sum(len(s) for s in sequences)),
            "embree_rays_discovery": float(n_rays_disc),
            "embree_rays": float(rays.n_rays - n_rays0),
            "embree_seconds": rays.seconds - sec0,
            "seconds": time.perf_counter() - t0,
            **self._counts,
        }
        return paths


def trace(scene: Scene, tx_position, rx_positions, config: TraceConfig | None = None) -> Paths:
    """Trace one TX ``tx_position (3,)`` [m] to the receivers ``rx_positions (L, 3)`` [m].

    Returns :class:`Paths` with at most ``config.max_paths`` paths per link, strongest first. See
    the module docstring for the algorithm and ``docs/tracer.md`` for the physics and numbers.
    """
    return Tracer(scene, config).trace(tx_position, rx_positions)
