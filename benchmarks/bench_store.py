"""Benchmark of reading a finished store: integrity check, channel responses, exports.

    python benchmarks/bench_store.py STORE [--repeat 3] [--tx 0] [--out DIR]

Prints best-of-``--repeat`` wall times of ``verify_store`` (every chunk read, checksums, value
rules; target <= 10 s for a 10-TX Bowlus store), ``cir`` + ``cfr`` of every link of one TX
(target <= 5 s), the quick check ``wdtgen inspect`` runs, and the netCDF / MAT export round
trips (checked exact). The machine is shared: run ``uptime`` beside it.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np


def best(fn, repeat: int):
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("store")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--tx", type=int, default=0)
    ap.add_argument("--out", default=None, help="folder for the exports [default: a temp dir]")
    args = ap.parse_args()

    import xarray as xr
    from scipy.io import loadmat

    from wdtgen.channel import cfr, cir
    from wdtgen.store import open_dataset, to_mat, to_netcdf, verify_store

    ds = open_dataset(args.store)
    n_tx, n_rx = ds.sizes["tx"], ds.sizes["rx"]
    print(f"{args.store}: {n_tx} TX x {n_rx} RX, load {os.getloadavg()[0]:.2f}")
    t, rep = best(lambda: verify_store(args.store), args.repeat)
    print(
        f"verify_store: {t:.2f} s ({rep.chunks_read} chunks, {rep.bytes_read / 1e6:.1f} MB), "
        f"ok={rep.ok}"
    )
    t, rep = best(lambda: verify_store(args.store, quick=True), args.repeat)
    print(f"verify_store(quick=True): {t:.3f} s, ok={rep.ok}")
    t, resp = best(lambda: cir(ds, args.tx), args.repeat)
    print(f"cir(tx={args.tx}): {t:.3f} s for {n_rx} links, a {resp.a.shape}")
    t, (h, _) = best(lambda: cfr(resp, n_subcarriers=64, bandwidth_hz=400e6), args.repeat)
    print(f"cfr(64 subcarriers): {t:.3f} s, H {h.shape}")
    t, resp2 = best(lambda: cir(ds, args.tx, rx_array="rx-3x-ula-1x8", tx_array="tx-3x-upa-2x4"), 1)
    print(f"cir(tx={args.tx}) with the 24-element RX and TX devices: {t:.2f} s, a {resp2.a.shape}")
    out = Path(args.out or tempfile.mkdtemp(prefix="wdtgen-bench-"))
    out.mkdir(parents=True, exist_ok=True)
    loaded = ds.load()
    t, _ = best(lambda: to_netcdf(loaded, out / "x.nc"), 1)
    back = open_dataset(out / "x.nc").load()
    xr.testing.assert_identical(back, loaded)
    print(f"to_netcdf: {t:.2f} s, {os.path.getsize(out / 'x.nc') / 1e6:.1f} MB; round trip exact")
    t, _ = best(lambda: to_mat(loaded, out / "x.mat"), 1)
    m = loadmat(out / "x.mat")
    for name in ("path_gain_db", "link_state", "path_vertices", "est_snr_db"):
        for k in range(n_tx):
            got = m[f"tx_{k + 1}"][0, 0][name]
            want = loaded[name].values[k]
            assert got.dtype == want.dtype
            np.testing.assert_array_equal(got.reshape(want.shape), want)
    print(f"to_mat: {t:.2f} s, {os.path.getsize(out / 'x.mat') / 1e6:.1f} MB; round trip exact")


if __name__ == "__main__":
    main()
