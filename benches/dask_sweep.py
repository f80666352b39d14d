"""The 400-variant sweep of python/tests/test_dask.py, timed three ways on this machine: one
process on one thread, one process on every core (`threads=0`), and as 8 shard tasks on a Dask
LocalCluster of two worker processes (one thread each), the cluster started before the clock.
Each the best of three; the merged table is checked equal to the single-process one.

Run: python benches/dask_sweep.py   (needs `pip install './python[dask]'` and a release build)
"""

import pathlib
import time

import numpy as np
import ngpc_testbed as nt
from dask.distributed import Client, LocalCluster
from ngpc_testbed.dask import sweep as dask_sweep

ROOT = pathlib.Path(__file__).resolve().parent.parent
SCENARIO = ROOT / "models" / "scenarios" / "default.toml"
GRID = {"plant.coulomb_n": "0:0.4:400", "timing.duration_s": "3"}


def best(f, n=3):
    times, out = [], None
    for _ in range(n):
        t0 = time.perf_counter()
        out = f()
        times.append(time.perf_counter() - t0)
    return min(times), out


def main() -> None:
    one, whole = best(lambda: nt.sweep(SCENARIO, set=GRID, threads=1))
    every, _ = best(lambda: nt.sweep(SCENARIO, set=GRID, threads=0))
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None, silence_logs=40) as cluster, Client(cluster) as c:
        dask_sweep(c, SCENARIO, set=GRID, shards=8)  # workers warm (imports, first shard)
        cluster_s, merged = best(lambda: dask_sweep(c, SCENARIO, set=GRID, shards=8))
    for name in whole.columns:
        a, b = whole[name], merged[name]
        same = np.array_equal(a.view(np.uint64), b.view(np.uint64)) if a.dtype.kind == "f" \
            else list(a) == list(b)
        assert same, name
    print(f"400 variants ({len(whole)} rows): one process, 1 thread {one:.3f} s; "
          f"one process, every core {every:.3f} s; Dask, 2 workers x 1 thread, 8 shards "
          f"{cluster_s:.3f} s ({one / cluster_s:.2f}x the 1-thread process)")


if __name__ == "__main__":
    main()
