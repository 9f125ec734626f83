"""Task overhead of a sweep's chunks on local processes and on a Dask LocalCluster.

    PYTHONPATH=. python benchmarks/bench_chunks.py [--designs 4000] [--engine numpy]

For the chunk size ``pms sweep`` chooses (``pms.studies.run.chunk_size``), in one run: the
solve time of a chunk in the worker (timed inside the task), the wall time of all chunks on
2 local processes and on a 2-worker Dask LocalCluster, and the round trip of an empty task
on each; overhead = 1 - (sum of in-task times / workers) / wall, after a warm-up round.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def timed_chunk(job):
    """run_chunk, and the seconds it took in the worker."""
    from pms.studies.sweep import run_chunk

    t0 = time.perf_counter()
    out = run_chunk(job)
    return time.perf_counter() - t0, len(out.table)


def empty(x):
    return x


def main() -> None:
    from pms.studies.parallel import Pool
    from pms.studies.sweep import ChunkJob
    from pms.studies.run import chunk_size
    from pms_analytic.model.options import Options
    from pms_analytic.model.reader import read_model
    from pms_analytic.model.study import Designs, read_study

    ap = argparse.ArgumentParser()
    ap.add_argument("--designs", type=int, default=4000)
    ap.add_argument("--engine", default="numpy")
    a = ap.parse_args()
    model = read_model(ROOT / "models" / "shangguan2011.toml")
    study = read_study(ROOT / "models" / "studies" / "shangguan2011_lhs.toml", model)
    options = Options(engine=a.engine)
    K = len(model.load_cases)
    C = chunk_size(a.designs, K, options)
    src = Designs(study)
    jobs = [ChunkJob(i, model, options, study.parameters, src.block(s, min(s + C, a.designs)), s, False, ())
            for i, s in enumerate(range(0, min(a.designs, src.count), C))]
    print(f"{len(jobs)} chunks of {C} designs x {K} cases, engine {a.engine}; load {open('/proc/loadavg').read().split()[:3]}")
    for label, pool in (("local processes", Pool(2)), ("dask LocalCluster", None)):
        cluster = None
        if pool is None:
            import distributed

            cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None,
                                               host="127.0.0.1")
            pool = Pool(1, cluster.scheduler_address)
        with pool:
            list(pool.run(timed_chunk, jobs[:2]))  # warm-up: start, import
            t0 = time.perf_counter()
            res = [r for _, r in pool.run(timed_chunk, jobs)]
            wall = time.perf_counter() - t0
            t1 = time.perf_counter()
            n = 40
            list(pool.run(empty, list(range(n))))
            trip = (time.perf_counter() - t1) / n * 2  # 2 in flight per worker, 2 workers: ~per task
        busy = sum(r[0] for r in res)
        print(f"{label}: chunk solve {np.median([r[0] for r in res]) * 1e3:.0f} ms (median), wall {wall:.2f} s, "
              f"busy {busy:.2f} s / 2 workers, overhead {100 * (1 - busy / 2 / wall):.1f} %, "
              f"empty-task round trip ~{trip * 1e3:.1f} ms, Parquet per chunk {np.median([r[1] for r in res]) / 1e6:.2f} MB")
        if cluster is not None:
            cluster.close()


if __name__ == "__main__":
    main()
