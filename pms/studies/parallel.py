"""Running independent jobs on local processes or on a Dask distributed cluster.

``run_jobs(fn, jobs, workers, scheduler)`` yields ``(index, fn(job))`` as the jobs finish
(in any order): with a ``scheduler`` address ('tcp://HOST:PORT') on that Dask cluster; with
``workers`` > 1 on as many local processes (spawned, each with its BLAS held to one thread:
the jobs are the parallelism); with 1 in this process.  ``jobs`` may be any iterable (a
generator that makes each job when it is needed): at most ``2 x workers`` jobs are in
flight, so that memory stays bounded however many jobs there are.

Faults: a local worker process that dies (killed, out of memory) breaks the pool; the pool
is started again and the jobs that were in flight are submitted again, each at most
``RETRIES`` more times, after which ``WorkerFault`` says what happened.  A local worker
dies with this process (a parent-death signal on Linux), ignores Ctrl-C (this process
handles it) and never outlives a killed caller holding its standard output.  On Dask a job
whose worker died is retried by the scheduler (``distributed.scheduler.allowed-failures``)
and then ends in ``WorkerFault``; so do an address that is not one, a scheduler that cannot
be reached within ``CONNECT_SECONDS``, a scheduler that goes away, and a cluster left
without workers for ``NO_WORKER_SECONDS`` (said on standard error when it starts waiting);
the environment variables PMS_DASK_CONNECT_SECONDS and PMS_DASK_NO_WORKER_SECONDS change
those two times.
An interruption (KeyboardInterrupt) cancels what has not started and is raised again; what
has finished has been yielded.
"""

from __future__ import annotations

import os
import re
import signal
import sys
import time
from typing import TYPE_CHECKING, Any
from collections.abc import Callable, Iterable, Iterator

if TYPE_CHECKING:
    from concurrent.futures import ProcessPoolExecutor

__all__ = ["Pool", "WorkerFault", "run_jobs", "address_problem", "default_workers"]

THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
RETRIES = 2  #: a job whose local worker died is submitted again at most this many times
CONNECT_SECONDS = 10.0  #: the time a Dask scheduler has to answer (env PMS_DASK_CONNECT_SECONDS)
NO_WORKER_SECONDS = 60.0  #: the time a Dask cluster may be without workers (env PMS_DASK_NO_WORKER_SECONDS)
POLL_SECONDS = 0.5  #: how often a Dask run looks at its cluster while it waits
EXIT_STATUS_SECONDS = 2.0  #: how long a worker whose pipe closed is waited for, for its exit status
_ADDRESS = re.compile(r"^((tcp|tls|ws|wss|ucx)://[^\s/]+|inproc://\S+)$")  # inproc: HOST/PID/N
PR_SET_PDEATHSIG = 1  #: prctl option (linux/prctl.h)


class WorkerFault(Exception):
    """The workers could not finish the jobs (a worker kept dying, the cluster went away or
    cannot be reached); the message is one line that says what happened."""


def default_workers() -> int:
    """Every core this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def _worker_start(parent: int) -> None:
    """Process initializer of a local worker: BLAS on one thread (set before numpy is
    imported in a spawned process; see ``Pool``), Ctrl-C left to the parent, and death
    with the parent (``prctl(PR_SET_PDEATHSIG, SIGKILL)`` on Linux; if the parent is
    already gone, exit at once)."""
    for v in THREAD_VARIABLES:
        os.environ[v] = "1"
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        import ctypes

        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent:  # the parent died before the signal was armed
        os._exit(1)


def run_jobs(fn: Callable[[Any], Any], jobs: Iterable[Any], workers: int = 1,
             scheduler: Any = None) -> Iterator[tuple[int, Any]]:
    """Yield (index into ``jobs``, result) as each job finishes (see the module docstring);
    ``scheduler`` a Dask scheduler's address or a ``distributed.Client`` (see ``Pool``)."""
    with Pool(workers, scheduler) as pool:
        yield from pool.run(fn, jobs)


def address_problem(address: str) -> str | None:
    """What is wrong with a Dask scheduler address ('tcp://HOST:PORT'), or None."""
    if not _ADDRESS.match(address):
        return f"--scheduler {address!r}: not a Dask scheduler address (tcp://HOST:PORT)"
    return None


def _seconds(variable: str, default: float) -> float:
    """A time limit from the environment variable ``variable`` (seconds > 0), else ``default``."""
    try:
        value = float(os.environ.get(variable, ""))
    except ValueError:
        return default
    return value if value > 0 and value == value else default


class Pool:
    """Workers kept for many rounds of jobs (the optimiser's generations): local processes
    started once, or one connection to a Dask scheduler; a context manager.  ``scheduler``
    is a Dask scheduler's address ('tcp://HOST:PORT'; the connection is closed with the
    pool) or a ``distributed.Client`` (used as it is and left open)."""

    def __init__(self, workers: int = 1, scheduler: Any = None):
        self.workers = workers
        self._pool: ProcessPoolExecutor | None = None
        self._client = None
        self._own_client = True
        if scheduler is not None and not isinstance(scheduler, str):  # a distributed.Client
            self._client, self._own_client = scheduler, False
            scheduler = getattr(getattr(scheduler, "scheduler", None), "address", None) or "of the Dask client"
        self.scheduler: str | None = scheduler
        self._saved: dict = {}
        self._lost: float | None = None  # when the Dask client began reconnecting
        problem = address_problem(scheduler) if scheduler is not None and self._own_client else None
        if problem:
            raise WorkerFault(problem)
        self.connect_seconds = _seconds("PMS_DASK_CONNECT_SECONDS", CONNECT_SECONDS)
        self.no_worker_seconds = _seconds("PMS_DASK_NO_WORKER_SECONDS", NO_WORKER_SECONDS)

    def __enter__(self) -> Pool:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Stop the local processes (or close the connection)."""
        self._stop_processes(wait=exc_free())
        if self._client is not None and self._own_client:
            try:
                self._client.close(timeout=self.connect_seconds)
            except Exception:  # a scheduler that went away: nothing left to close
                pass
            self._client = None

    def run(self, fn: Callable[[Any], Any], jobs: Iterable[Any]) -> Iterator[tuple[int, Any]]:
        """Yield (index into ``jobs``, fn(job)) as each job finishes."""
        if self.scheduler is not None:
            yield from self._dask(fn, jobs)
        elif self.workers <= 1:
            for i, job in enumerate(jobs):
                yield i, fn(job)
        else:
            yield from self._processes(fn, jobs)

    # local processes

    def _start_processes(self):
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        if self._pool is None:
            if not self._saved:
                self._saved = {v: os.environ.get(v) for v in THREAD_VARIABLES}
            for v in THREAD_VARIABLES:  # the spawned interpreters inherit these before importing numpy
                os.environ[v] = "1"
            self._pool = ProcessPoolExecutor(max_workers=self.workers, initializer=_worker_start,
                                             initargs=(os.getpid(),),
                                             mp_context=multiprocessing.get_context("spawn"))
        return self._pool

    def _stop_processes(self, wait: bool) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=wait, cancel_futures=True)
            self._pool = None
        for v, old in self._saved.items():
            if old is None:
                os.environ.pop(v, None)
            else:
                os.environ[v] = old
        self._saved = {}

    def _exit_codes(self) -> list[int]:
        """The exit statuses of the pool's workers that have ended (non-zero ones).

        A process's pipe closes a moment before the kernel has its exit status, and the pool
        may notice the pipe first: an ended process is waited for (up to EXIT_STATUS_SECONDS)
        until its status is there.  Once one worker has died the broken pool stops the others
        with SIGTERM; those are left out when another status explains the death."""
        from multiprocessing.connection import wait

        procs = list((getattr(self._pool, "_processes", None) or {}).values())
        try:
            ended = set(wait([p.sentinel for p in procs], timeout=0))
        except (OSError, ValueError):  # a process already closed
            ended = set()
        codes = []
        for p in procs:
            if p.sentinel in ended:
                deadline = time.monotonic() + EXIT_STATUS_SECONDS
                while p.exitcode is None and time.monotonic() < deadline:
                    p.join(0.01)
                if p.exitcode not in (None, 0):
                    codes.append(p.exitcode)
        cause = [c for c in codes if c != -signal.SIGTERM]
        return cause or codes

    def _processes(self, fn, jobs) -> Iterator[tuple[int, Any]]:
        from concurrent.futures import FIRST_COMPLETED, wait
        from concurrent.futures.process import BrokenProcessPool

        limit = 2 * self.workers
        source = iter(enumerate(jobs))
        pending: dict = {}  # future -> (index, job)
        attempts: dict[int, int] = {}
        retry: list = []  # (index, job) to submit again on a fresh pool

        def fill() -> None:
            pool = self._start_processes()
            while len(pending) < limit:
                item = retry.pop(0) if retry else next(source, None)
                if item is None:
                    return
                try:
                    pending[pool.submit(fn, item[1])] = item
                except BrokenProcessPool:  # it broke since the last wait: the item goes with the others
                    retry.insert(0, item)
                    raise

        def recover() -> None:
            """A worker died: a fresh pool, and every job in flight counted and queued again."""
            codes = self._exit_codes()
            retry.extend(pending.values())
            pending.clear()
            if self._pool is not None:
                self._pool.shutdown(wait=True, cancel_futures=True)
                self._pool = None
            for i, _ in retry:
                attempts[i] = attempts.get(i, 0) + 1
            worst = max(retry, key=lambda item: attempts[item[0]])[0]
            if attempts[worst] > RETRIES:
                raise WorkerFault(f"a worker process died ({_how(codes)}) {attempts[worst]} times while solving "
                                  f"job {worst}; stopped")
            print(f"warning: a worker process died ({_how(codes)}); solving its {len(retry)} job(s) again",
                  file=sys.stderr)
            retry.sort(key=lambda item: item[0])

        try:
            while True:
                try:
                    fill()
                    if not pending:
                        return
                    done, _ = wait(list(pending), return_when=FIRST_COMPLETED)
                    for fut in done:
                        exc = fut.exception()
                        if isinstance(exc, BrokenProcessPool):
                            raise exc
                        i, _ = pending.pop(fut)
                        yield i, fut.result()
                except BrokenProcessPool:
                    recover()
        except BaseException:
            self._stop_processes(wait=False)
            raise

    # Dask

    def _connect(self):
        if self._client is None:
            import logging

            from distributed import Client

            # the faults are reported here, each in one line: not as distributed's logged tracebacks
            for name in ["tornado", "asyncio", *(n for n in list(logging.root.manager.loggerDict)
                                                 if n.split(".")[0] == "distributed")]:
                logging.getLogger(name).setLevel(logging.CRITICAL + 1)

            try:
                self._client = Client(self.scheduler, set_as_default=False, timeout=self.connect_seconds)
            except (OSError, TimeoutError) as exc:
                raise WorkerFault(f"--scheduler {self.scheduler}: no Dask scheduler answered within "
                                  f"{self.connect_seconds:g} s ({type(exc).__name__}: {str(exc)[:80] or 'no answer'})") \
                    from None
        return self._client

    def _dask(self, fn, jobs) -> Iterator[tuple[int, Any]]:
        from distributed.client import FutureCancelledError

        try:
            from distributed.scheduler import KilledWorker
        except ImportError:  # pragma: no cover - older distributed
            from distributed import KilledWorker

        client = self._connect()
        futures: dict = {}  # future -> index
        try:
            limit = 2 * max(1, sum(client.nthreads().values()), self.workers)
            source = iter(enumerate(jobs))

            def fill() -> None:
                while len(futures) < limit:
                    item = next(source, None)
                    if item is None:
                        return
                    futures[client.submit(fn, item[1], pure=False)] = item[0]

            fill()
            idle_since, looked = None, time.monotonic()
            while futures:
                done = [f for f in futures if f.done()]
                if not done:
                    time.sleep(0.01)
                    if time.monotonic() - looked > POLL_SECONDS:
                        idle_since, looked = self._watch(client, idle_since), time.monotonic()
                    continue
                idle_since = None
                for fut in done:
                    i = futures.pop(fut)
                    if fut.status == "error":
                        exc = fut.exception()
                        if isinstance(exc, KilledWorker):
                            raise WorkerFault(f"job {i}: the Dask workers that ran it died (KilledWorker, after the "
                                              "scheduler's retries); stopped") from None
                        fut.result()  # the job's own error, raised here
                    if fut.status != "finished":
                        raise WorkerFault(f"job {i} was cancelled: the Dask scheduler {self.scheduler} went away "
                                          "or dropped it; stopped")
                    try:
                        result = fut.result()
                    except (FutureCancelledError, OSError) as exc:
                        raise WorkerFault(f"job {i}: lost the Dask scheduler {self.scheduler} "
                                          f"({type(exc).__name__}); stopped") from None
                    yield i, result
                fill()
        except BaseException:
            try:
                client.cancel(list(futures))
            except Exception:
                pass
            raise

    def _watch(self, client, idle_since: float | None) -> float | None:
        """While a Dask run waits: stop when the scheduler is gone, and say so (then stop after
        NO_WORKER_SECONDS) when it has no worker; returns when the cluster went idle."""
        if client.status not in ("running", "connecting"):
            raise WorkerFault(f"lost the Dask scheduler {self.scheduler} (client {client.status}); stopped")
        if client.status == "connecting":  # reconnecting: the workers it last saw say nothing now
            now = time.monotonic()
            self._lost = self._lost or now
            if now - self._lost > self.connect_seconds:
                raise WorkerFault(f"lost the Dask scheduler {self.scheduler}: no answer for {self.connect_seconds:g} s; "
                                  "stopped")
            return idle_since
        self._lost = None
        try:
            workers = client.scheduler_info().get("workers", {})
        except Exception:
            workers = {}
        if workers:
            return None
        now = time.monotonic()
        if idle_since is None:
            print(f"warning: the Dask scheduler {self.scheduler} has no workers: waiting up to "
                  f"{self.no_worker_seconds:g} s for one", file=sys.stderr)
            return now
        if now - idle_since > self.no_worker_seconds:
            raise WorkerFault(f"the Dask scheduler {self.scheduler} has had no workers for "
                              f"{self.no_worker_seconds:g} s; "
                              "stopped")
        return idle_since


def _how(codes: list[int]) -> str:
    """How worker processes ended, from their exit codes ('killed by signal 9')."""
    if not codes:
        return "it ended abruptly"
    out = []
    for c in sorted(set(codes)):
        if c < 0:
            try:
                out.append(f"killed by {signal.Signals(-c).name}")
            except ValueError:
                out.append(f"killed by signal {-c}")
        else:
            out.append(f"exit status {c}")
    return ", ".join(out)


def exc_free() -> bool:
    """True unless an exception is being handled (then the pool is not waited for)."""
    return sys.exc_info()[0] is None
