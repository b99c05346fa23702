"""Throughput of channel synthesis + top-5 extraction (links/s), the issue-4 target >= 1,000.

    python benchmarks/bench_channel_extract.py [--links 5000] [--workers 1 2] [--method cp svd]

One "Bowlus-sized" transmitter: ~5,000 RX points with random indoor-like multipath (up to 25
paths per link, wdtgen.testing.paths). ``--workers 2`` splits the links over two processes
(one thread each), which is how the pipeline runs a transmitter on a 2-core machine; each
configuration runs ``--repeat`` times and the best is reported.

BLAS runs single-threaded per process (``OPENBLAS_NUM_THREADS=1`` unless set): the batched small
matmuls gain nothing from BLAS threads, and on a loaded machine spinning BLAS threads make a
single process several times slower.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import multiprocessing  # noqa: E402
import time  # noqa: E402
from concurrent.futures import ProcessPoolExecutor  # noqa: E402

import numpy as np  # noqa: E402


def _run(args: tuple[int, int, str]) -> tuple[float, float, int]:
    lo, hi, method = args
    from wdtgen.antenna import load_device
    from wdtgen.channel import ChannelConfig, link_seeds, synthesize
    from wdtgen.extract import ExtractConfig, estimate
    from wdtgen.testing import random_indoor_paths

    rx, tx = load_device("rx-3x-ula-1x8"), load_device("tx-3x-upa-2x4")
    paths = random_indoor_paths(hi - lo, np.random.default_rng(lo))
    seeds = link_seeds(0, "bench", 0, np.arange(lo, hi))
    ccfg, ecfg = ChannelConfig(), ExtractConfig(method=method)
    t0 = time.perf_counter()
    meas = synthesize(paths, rx, tx, ccfg, seeds)
    t1 = time.perf_counter()
    est = estimate(meas, rx, tx, ecfg)
    t2 = time.perf_counter()
    return t1 - t0, t2 - t1, int(est.valid.sum())


def _warm(method: str) -> None:
    _run((0, 64, method))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--links", type=int, default=5000)
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--method", nargs="+", default=["cp", "svd"])
    ap.add_argument("--repeat", type=int, default=2)
    a = ap.parse_args()
    blas = os.environ["OPENBLAS_NUM_THREADS"]
    print(f"links={a.links} cpu_count={os.cpu_count()} blas_threads={blas} load={os.getloadavg()}")
    for method in a.method:
        for workers in a.workers:
            best = np.inf
            for _ in range(a.repeat):
                if workers == 1:
                    _warm(method)
                    t = time.perf_counter()
                    ts, te, nv = _run((0, a.links, method))
                    wall = time.perf_counter() - t
                else:
                    edges = np.linspace(0, a.links, workers + 1).astype(int)
                    jobs = [
                        (int(lo), int(hi), method)
                        for lo, hi in zip(edges[:-1], edges[1:], strict=True)
                    ]
                    ctx = multiprocessing.get_context("spawn")
                    with ProcessPoolExecutor(workers, mp_context=ctx) as pool:
                        list(pool.map(_warm, [method] * workers))
                        t = time.perf_counter()
                        res = list(pool.map(_run, jobs))
                        wall = time.perf_counter() - t
                    ts, te = max(r[0] for r in res), max(r[1] for r in res)
                    nv = sum(r[2] for r in res)
                best = min(best, wall)
                print(
                    f"method={method} workers={workers}: {a.links / wall:8.0f} links/s "
                    f"(wall {wall:.2f} s; synthesis {ts:.2f} s, extraction {te:.2f} s; "
                    f"{nv / a.links:.2f} valid paths/link)"
                )
            print(f"BEST method={method} workers={workers}: {a.links / best:.0f} links/s")


if __name__ == "__main__":
    main()
