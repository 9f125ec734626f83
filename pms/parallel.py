"""Running independent jobs on local processes or on a Dask distributed cluster.

``run_jobs(fn, jobs, workers, scheduler)`` yields ``(index, fn(job))`` as the jobs finish
(in any order): with a ``scheduler`` address ('tcp://HOST:PORT') on that Dask cluster; with
``workers`` > 1 on as many local processes (spawned, each with its BLAS held to one thread:
the jobs are the parallelism); with 1 in this process.  At most ``2 x workers`` jobs are in
flight, so that memory stays bounded however many jobs there are.  An interruption
(KeyboardInterrupt) cancels what has not started and is raised again; what has finished has
been yielded.
"""

from __future__ import annotations

import os
from typing import Any, Callable, Iterator, Sequence

THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def default_workers() -> int:
    """Every core this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def _one_thread() -> None:
    """Process initializer: BLAS on one thread (set before numpy is imported in a spawned
    process; see ``run_jobs``)."""
    for v in THREAD_VARIABLES:
        os.environ[v] = "1"


def run_jobs(fn: Callable[[Any], Any], jobs: Sequence[Any], workers: int = 1,
             scheduler: str | None = None) -> Iterator[tuple[int, Any]]:
    """Yield (index into ``jobs``, result) as each job finishes (see the module docstring)."""
    with Pool(workers, scheduler) as pool:
        yield from pool.run(fn, jobs)


class Pool:
    """Workers kept for many rounds of jobs (the optimiser's generations): local processes
    started once, or one connection to a Dask scheduler; a context manager."""

    def __init__(self, workers: int = 1, scheduler: str | None = None):
        self.workers = workers
        self.scheduler = scheduler
        self._pool = None
        self._client = None
        self._saved: dict = {}

    def __enter__(self) -> "Pool":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Stop the local processes (or close the connection)."""
        if self._pool is not None:
            self._pool.shutdown(wait=exc_free(), cancel_futures=True)
            self._pool = None
            for v, old in self._saved.items():
                if old is None:
                    os.environ.pop(v, None)
                else:
                    os.environ[v] = old
        if self._client is not None:
            self._client.close()
            self._client = None

    def run(self, fn: Callable[[Any], Any], jobs: Sequence[Any]) -> Iterator[tuple[int, Any]]:
        """Yield (index into ``jobs``, fn(job)) as each job finishes."""
        if self.scheduler is not None:
            yield from self._dask(fn, jobs)
        elif self.workers <= 1 or len(jobs) <= 1:
            for i, job in enumerate(jobs):
                yield i, fn(job)
        else:
            yield from self._processes(fn, jobs)

    def _processes(self, fn, jobs) -> Iterator[tuple[int, Any]]:
        import multiprocessing
        from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

        if self._pool is None:
            self._saved = {v: os.environ.get(v) for v in THREAD_VARIABLES}
            for v in THREAD_VARIABLES:  # the spawned interpreters inherit these before importing numpy
                os.environ[v] = "1"
            self._pool = ProcessPoolExecutor(max_workers=self.workers, initializer=_one_thread,
                                             mp_context=multiprocessing.get_context("spawn"))
        pool = self._pool

        def wait_one(pending):
            done, _ = wait(list(pending), return_when=FIRST_COMPLETED)
            fut = next(iter(done))
            return fut, fut.result()

        try:
            yield from _bounded(lambda job: pool.submit(fn, job), jobs, 2 * self.workers, wait_one)
        except BaseException:
            pool.shutdown(wait=False, cancel_futures=True)
            self._pool = None
            raise

    def _dask(self, fn, jobs) -> Iterator[tuple[int, Any]]:
        from distributed import Client, as_completed

        if self._client is None:
            self._client = Client(self.scheduler, set_as_default=False)
        client = self._client
        futures: list = []
        try:
            limit = 2 * max(1, sum(client.nthreads().values()))
            index: dict = {}
            it = iter(enumerate(jobs))

            def submit(i: int, job: Any):
                fut = client.submit(fn, job, pure=False)
                index[fut.key] = i
                futures.append(fut)
                return fut

            first = [submit(i, job) for i, job in (next(it) for _ in range(min(limit, len(jobs))))]
            queue = as_completed(first, loop=client.loop, with_results=True)
            for fut, result in queue:
                nxt = next(it, None)
                if nxt is not None:
                    queue.add(submit(*nxt))
                yield index[fut.key], result
        except BaseException:
            client.cancel(futures)
            raise


def exc_free() -> bool:
    """True unless an exception is being handled (then the pool is not waited for)."""
    import sys

    return sys.exc_info()[0] is None


def _bounded(submit, jobs: Sequence[Any], limit: int, wait_one) -> Iterator[tuple[int, Any]]:
    """Keep at most ``limit`` jobs in flight; ``wait_one(pending)`` returns a finished
    (future, index) and its result."""
    pending: dict = {}
    it = iter(enumerate(jobs))
    for i, job in it:
        pending[submit(job)] = i
        if len(pending) >= limit:
            break
    while pending:
        fut, result = wait_one(pending)
        i = pending.pop(fut)
        nxt = next(it, None)
        if nxt is not None:
            pending[submit(nxt[1])] = nxt[0]
        yield i, result
