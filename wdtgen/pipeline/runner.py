"""Run work units into a store: in-process, on a local process pool, or on dask.distributed.

``run_units(store_path, units, compute_fn, workers=N, scheduler=None)``:

1. open the store (made by :func:`wdtgen.store.create_store`), check the units fit its layout and
   delete temporary files a killed writer may have left;
2. skip units whose ``unit_done`` record is set (resume);
3. compute the others with ``compute_fn(unit) -> {name: (n_links, ...) array}`` — a picklable
   top-level callable (or a dataclass instance with ``__call__``) — in this process
   (``workers=1``), on ``workers`` spawned processes, or on a dask cluster (``scheduler`` = address
   or ``distributed.Client``; the scheduler reruns the units of a lost worker);
4. write each result as it arrives, from this process only (one writer, so sharded chunks are
   never written concurrently): data first, then the unit's record.

Results do not depend on the mode or the order of completion, so every mode gives a bitwise
identical store. Finalising (``mark_complete``) is left to the caller, who knows the timings.
A failure (an exception in ``compute_fn``, a crashed pool process, Ctrl-C) stops the run; the
units written so far are kept and the next run resumes after them.

A cluster for ``scheduler`` (the workers need wdtgen installed and, for real stages, access to
the map files; results travel back to this process, which alone writes the store)::

    dask scheduler --port 8786                       # on the head node
    dask worker tcp://HEAD:8786 --nworkers 4 --nthreads 1   # on each compute node
    wdtgen build --map Bowlus --scheduler tcp://HEAD:8786
"""

from __future__ import annotations

import multiprocessing as mp
import time
import uuid
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass, field

import numpy as np

from ..errors import ConfigError, StoreError
from ..store import TIMING_PREFIX, UnitWriter, remove_partial_files, store_status
from ..store.lock import build_lock
from .units import Unit

ComputeFn = Callable[[Unit], dict[str, np.ndarray]]

#: Seconds to wait for a dask scheduler given by address.
CONNECT_TIMEOUT_S = 10


def pop_timings(arrays: dict) -> dict[str, float]:
    """Remove the ``timing_*`` entries of a compute_fn result; returns ``{stage: seconds}``."""
    keys = [k for k in arrays if k.startswith(TIMING_PREFIX)]
    return {k[len(TIMING_PREFIX) :]: float(arrays.pop(k)) for k in keys}


@dataclass(frozen=True)
class RunReport:
    """units_total, units_run (computed now), units_skipped (already done), links_run, seconds
    (wall clock), stage_seconds (per-stage seconds summed over units and workers, from the
    results' ``timing_*`` entries, plus ``store_write``)."""

    units_total: int
    units_run: int
    units_skipped: int
    links_run: int
    seconds: float
    stage_seconds: dict = field(default_factory=dict)

    @property
    def links_per_s(self) -> float:
        return self.links_run / self.seconds if self.seconds > 0 else 0.0


# --- worker side ------------------------------------------------------------------------------

_WORKER_FN: ComputeFn | None = None


_BLAS_LIMIT = None


def _init_worker(fn: ComputeFn) -> None:
    """Process-pool initializer: receive the compute function once per worker process.

    Each worker runs one BLAS thread: the stages are vectorised per unit, and N workers with
    multi-threaded BLAS oversubscribe the cores (measured: a 20x slowdown under load).
    """
    global _WORKER_FN, _BLAS_LIMIT
    from threadpoolctl import threadpool_limits

    _BLAS_LIMIT = threadpool_limits(limits=1)
    _WORKER_FN = fn


def _run_in_worker(unit: Unit) -> tuple[Unit, dict[str, np.ndarray]]:
    assert _WORKER_FN is not None, "worker not initialised"
    return unit, _WORKER_FN(unit)


def _apply(fn: ComputeFn, unit: Unit) -> tuple[Unit, dict[str, np.ndarray]]:
    """dask task: the compute function arrives as a (scattered) argument; one BLAS thread."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1):
        return unit, fn(unit)


# --- executors ----------------------------------------------------------------------------------


def _serial(units: Sequence[Unit], fn: ComputeFn) -> Iterator[tuple[Unit, dict]]:
    """In this process, with one BLAS thread like every worker: BLAS results can depend on the
    thread count in the last bits, and stores must not depend on the execution mode."""
    from threadpoolctl import threadpool_limits

    for unit in units:
        with threadpool_limits(limits=1):
            out = fn(unit)
        yield unit, out


def _mp_context():
    methods = mp.get_all_start_methods()
    return mp.get_context("forkserver" if "forkserver" in methods else "spawn")


def _process_pool(
    units: Sequence[Unit], fn: ComputeFn, workers: int
) -> Iterator[tuple[Unit, dict]]:
    """At most 2 * workers units in flight, so results never pile up in memory."""
    with ProcessPoolExecutor(
        max_workers=workers, mp_context=_mp_context(), initializer=_init_worker, initargs=(fn,)
    ) as pool:
        todo = iter(units)
        running = set()
        try:
            for unit in todo:
                running.add(pool.submit(_run_in_worker, unit))
                if len(running) >= 2 * workers:
                    break
            while running:
                finished, running = wait(running, return_when=FIRST_COMPLETED)
                for fut in finished:
                    yield fut.result()
                    nxt = next(todo, None)
                    if nxt is not None:
                        running.add(pool.submit(_run_in_worker, nxt))
        finally:
            for fut in running:
                fut.cancel()


def connect_scheduler(scheduler):
    """A ``distributed.Client`` for a scheduler address (or the Client given); ConfigError when
    it cannot be reached within :data:`CONNECT_TIMEOUT_S` (checked before a store is made)."""
    try:
        from distributed import Client
    except ImportError as exc:  # pragma: no cover - optional extra
        raise ConfigError(
            "--scheduler needs dask.distributed: pip install 'wdtgen[distributed]'"
        ) from exc
    if isinstance(scheduler, Client):
        return scheduler
    try:
        return Client(scheduler, timeout=CONNECT_TIMEOUT_S)
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        raise ConfigError(
            f"cannot connect to the dask scheduler at {scheduler!r}: {exc}. Start one with "
            "`dask scheduler` and workers with `dask worker ADDRESS`, then pass "
            "--scheduler tcp://HOST:8786"
        ) from exc


def _distributed(units: Sequence[Unit], fn: ComputeFn, scheduler) -> Iterator[tuple[Unit, dict]]:
    from distributed import Client, as_completed

    own = not isinstance(scheduler, Client)
    client = connect_scheduler(scheduler)
    try:
        fn_future = client.scatter(fn, broadcast=True, hash=False)
        token = uuid.uuid4().hex[:8]
        futures = [
            client.submit(_apply, fn_future, u, key=f"wdtgen-{u.key}-{token}", pure=False)
            for u in units
        ]
        try:
            for fut in as_completed(futures):
                result = fut.result()
                fut.release()
                yield result
        finally:
            client.cancel(futures)
    finally:
        if own:
            client.close()


# --- driver -------------------------------------------------------------------------------------


def pending_units(writer: UnitWriter, units: Iterable[Unit]) -> list[Unit]:
    """The units whose completion record is not set, in the given order."""
    done = writer.done()
    return [u for u in units if not done[u.tx, u.block]]


def _check_units(writer: UnitWriter, units: Sequence[Unit]) -> None:
    lay = writer.layout
    name, seed = writer.attrs["map_name"], writer.attrs["seed"]
    keys = set()
    for u in units:
        if (u.map_name, u.run_seed) != (name, seed):
            raise ConfigError(
                f"unit {u.key} (seed {u.run_seed}) belongs to another run than the store "
                f"(map {name!r}, seed {seed}); make the units with make_units(..., map_name, seed)"
            )
        if not (0 <= u.tx < lay.n_tx and 0 <= u.block < lay.n_blocks):
            raise ConfigError(
                f"unit {u.key} lies outside the store ({lay.n_tx} tx, {lay.n_blocks} blocks)"
            )
        if (u.rx_start, u.rx_stop) != (
            u.block * lay.rx_per_unit,
            min((u.block + 1) * lay.rx_per_unit, lay.n_rx),
        ):
            raise ConfigError(
                f"unit {u.key} does not match the store's rx_per_unit {lay.rx_per_unit}"
            )
        if (u.tx, u.block) in keys:
            raise ConfigError(f"unit {u.key} is listed twice")
        keys.add((u.tx, u.block))


def run_units(
    store_path,
    units: Sequence[Unit],
    compute_fn: ComputeFn,
    workers: int = 1,
    scheduler=None,
    progress: bool = True,
    desc: str | None = None,
) -> RunReport:
    """Compute the missing ``units`` with ``compute_fn`` and write them into the store.

    workers    1: in this process; N > 1: N spawned (forkserver) processes
    scheduler  a dask.distributed scheduler address or ``Client`` (``workers`` is then ignored)
    progress   show a tqdm bar counting links (links/s)
    """
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ConfigError(f"--workers must be an integer >= 1, got {workers!r}")
    with build_lock(store_path):
        return _run_locked(store_path, units, compute_fn, workers, scheduler, progress, desc)


def _run_locked(store_path, units, compute_fn, workers, scheduler, progress, desc) -> RunReport:
    status = store_status(store_path)
    if not status.is_store:
        raise StoreError(f"{store_path} is not a wdtgen store; create it with create_store first")
    remove_partial_files(store_path)
    with UnitWriter(store_path) as writer:
        return _run_with(writer, units, compute_fn, workers, scheduler, progress, desc)


def _run_with(writer, units, compute_fn, workers, scheduler, progress, desc) -> RunReport:
    units = list(units)
    _check_units(writer, units)
    todo = pending_units(writer, units)
    skipped = len(units) - len(todo)
    total_links = sum(u.n_links for u in units)
    done_links = total_links - sum(u.n_links for u in todo)

    from tqdm.auto import tqdm

    bar = tqdm(
        total=total_links,
        initial=done_links,
        unit="link",
        unit_scale=True,
        desc=desc or (units[0].map_name if units else "units"),
        disable=not progress,
        smoothing=0.1,
    )
    t0 = time.perf_counter()
    links = 0
    if not todo:
        results: Iterator = iter(())
    elif scheduler is not None:
        results = _distributed(todo, compute_fn, scheduler)
    elif workers == 1 or len(todo) == 1:
        results = _serial(todo, compute_fn)
    else:
        results = _process_pool(todo, compute_fn, min(workers, len(todo)))
    stage_s: dict[str, float] = {}
    write_s = 0.0
    try:
        for unit, arrays in results:
            for stage, sec in pop_timings(arrays).items():
                stage_s[stage] = stage_s.get(stage, 0.0) + float(sec)
            tw = time.perf_counter()
            writer.write(unit.tx, unit.rx_slice, arrays)
            write_s += time.perf_counter() - tw
            links += unit.n_links
            bar.update(unit.n_links)
    finally:
        close = getattr(results, "close", None)
        if close is not None:
            close()
        bar.close()
    return RunReport(
        units_total=len(units),
        units_run=len(todo),
        units_skipped=skipped,
        links_run=links,
        seconds=time.perf_counter() - t0,
        stage_seconds={**stage_s, "store_write": write_s},
    )
