"""Running a sweep: every design of a study solved for every load case, streamed chunk by
chunk to a table (``run_sweep``, what ``pms sweep`` calls).

The designs are drawn chunk by chunk (``study.Designs``: never all at once) and each chunk
is solved in one batch (``sweep.run_chunk``) in this process, on local processes or on a
Dask cluster (``parallel.Pool``).  The chunk size (``chunk``, or the study's ``[study]
chunk``, or ``chunk_size``) is chosen from the measured solve time per design so that a
chunk takes at least ten times a task's round trip; it is kept in the manifest, so a resumed
run cuts the same chunks.  With ``out`` each finished chunk is kept on disk as it finishes
(``parts``: ``TABLE.parts/`` and its manifest, ``TABLE.lock``) and the table is written
when every chunk is there; an interrupted run keeps its finished chunks and ``resume``
solves only the others.
"""

from __future__ import annotations

import math
import os
import shutil
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal
from collections.abc import Iterator

import numpy as np

from pms_analytic.model.design import has_frequency_dependent, per_design, unused
from pms_analytic.model.model import Model, ModelError, connections
from pms_analytic.model.options import Options
from pms_analytic.model.requirements import Requirement
from pms_analytic.model.study import Designs, Study, design_count

from pms.files import check_output, clean_stale, model_inputs
from pms.studies.parallel import Pool, WorkerFault, address_problem, default_workers
from pms.studies.parts import Parts, TableJoin, TableLock, assemble_table, fingerprint, open_parts, streamed
from pms.studies.summary import SAMPLE, Summary, summary_text

if TYPE_CHECKING:
    import pyarrow as pa

__all__ = ["MAX_DESIGNS", "Executor", "SweepInterrupted", "SweepResult", "chunk_size", "design_seconds", "read_inputs",
           "run_sweep"]

#: measured solve time per design-case (s) by (kinematics, engine), chunk included (table,
#: requirements); benchmarks/bench_sweep.py and the compiled-kernel figures of the README
ROW_SECONDS = {("paper", "numpy"): 145e-6, ("paper", "compiled"): 13e-6,
               ("exact", "numpy"): 275e-6, ("exact", "compiled"): 42e-6}
MODES_SECONDS = 100e-6  #: the modes of one design (numpy on either engine)
#: a design solved on its own (``design.per_design``: an attachment's scale), measured on the
#: paper's model with attachments, 6 cases, paper kinematics; and the modes at their own
#: frequency of one design (a model with frequency-dependent laws: the hydraulic example)
ALONE_SECONDS = 0.02
OWN_FREQUENCY_SECONDS = 0.15
TASK_SECONDS = 0.020  #: a task's round trip on a worker (measured: Dask 4-18 ms, local processes 1-5 ms)
OVERHEAD = 0.10  #: a chunk takes at least TASK_SECONDS / OVERHEAD
MIN_CHUNKS = 16  #: and the designs are cut into at least this many chunks when that keeps to it
MAX_CHUNK_ROWS = 20_000  #: at most this many design-cases per chunk (memory: about 30 MB of table)
IN_PROCESS_SECONDS = 2.0  #: a sweep estimated below this runs in this process (workers cost their start-up)
MAX_DESIGNS = 10_000_000  #: designs a sweep takes unless ``max_designs`` (--max-designs) raises it
LHS_MAX_BYTES = 2 << 30  #: an LHS is drawn at once (study.Designs): at most this much memory

#: where the chunks run: None (every core, a small sweep in this process), a number of local
#: processes (1: this process), a Dask scheduler's address, or a ``distributed.Client``
Executor = None | int | str | Any


def design_seconds(cases: int, options: Options, with_modes: bool, extra: float = 0.0) -> float:
    """The measured solve time of one design (s): its cases and, when asked, its modes, plus
    ``extra`` (``extra_seconds``)."""
    row = ROW_SECONDS.get((options.kinematics, getattr(options, "engine", "numpy")), ROW_SECONDS["exact", "numpy"])
    return cases * row + (MODES_SECONDS if with_modes else 0.0) + extra + 1e-6


def extra_seconds(model: Model, study: Study, with_modes: bool) -> float:
    """What a design of ``study`` costs beyond the batch (s): solved on its own
    (``design.per_design``), and its modes at their own frequency (with modes, on a model
    with frequency-dependent laws)."""
    return ((ALONE_SECONDS if per_design(study.parameters, model) else 0.0)
            + (OWN_FREQUENCY_SECONDS if with_modes and has_frequency_dependent(model) else 0.0))


def chunk_size(designs: int, cases: int, options: Options, with_modes: bool = False, given: int | None = None,
               extra: float = 0.0) -> int:
    """Designs per chunk: ``given``, else the fewest that keep a task's round trip under
    ``OVERHEAD`` of its solve time (from the measured time per design), more when that still
    leaves ``MIN_CHUNKS`` chunks, at most ``MAX_CHUNK_ROWS`` design-cases; never from the
    workers, so that a local and a distributed run cut the same chunks."""
    if given:
        return given
    floor = math.ceil(TASK_SECONDS / OVERHEAD / design_seconds(cases, options, with_modes, extra))
    cap = max(1, MAX_CHUNK_ROWS // max(cases, 1))
    return int(max(1, min(designs, cap, max(floor, math.ceil(designs / MIN_CHUNKS)))))


class SweepInterrupted(KeyboardInterrupt):
    """A sweep interrupted (Ctrl-C, SIGTERM, SIGHUP): its finished chunks are kept in
    ``parts`` (with ``out``) for a ``resume``; the message says how far it got.

    Attributes
    ----------
    done : int
        Chunks finished.
    chunks : int
        Chunks of the whole sweep.
    parts : str or None
        The folder of the finished chunks (None without ``out``).
    """

    def __init__(self, message: str, done: int, chunks: int, parts: str | None):
        super().__init__(message)
        self.done, self.chunks, self.parts = done, chunks, parts


@dataclass(frozen=True)
class SweepResult:
    """What a sweep gave.

    Attributes
    ----------
    status : {'finished', 'unfinished'}
        'finished': every chunk was solved (and, with ``out``, the table written);
        'unfinished': ``limit`` stopped it, or the workers failed (``error``): the finished
        chunks are kept with ``out`` and ``resume`` goes on.
    summary : Summary
        Per-design numbers accumulated over the solved designs: converged and passing
        designs, each requirement's count, per metric min and max, a sample of designs.
    study : Study
        The study swept.
    options : Options
        The analysis options.
    designs : int
        Designs of the study (D).
    cases : int
        Load cases per design (K).
    rows : int
        Rows of the whole table (designs x cases x mounts).
    chunk : int
        Designs per chunk.
    chunks : int
        Chunks of the whole sweep.
    chunks_done : int
        Chunks solved (in this run or kept from an interrupted one).
    requirements : tuple of Requirement
        The model's and the study's requirements, in the summary's order.
    path : str or None
        The table written (``out``, .csv or .parquet) when finished; else None.
    table : pyarrow.Table or None
        The whole table in memory when finished without ``out`` (and ``keep_table``); else None.
    error : str or None
        Why the workers stopped (one line), when they did.
    """

    status: Literal["finished", "unfinished"]
    summary: Summary
    study: Study
    options: Options
    designs: int
    cases: int
    rows: int
    chunk: int
    chunks: int
    chunks_done: int
    requirements: tuple[Requirement, ...]
    path: str | None = None
    table: pa.Table | None = None
    error: str | None = None

    @property
    def finished(self) -> bool:
        """Every chunk was solved."""
        return self.status == "finished"

    @property
    def converged_designs(self) -> int:
        """Designs solved whose every case (and static step) converged."""
        return self.summary.converged

    @property
    def failed_rows(self) -> int:
        """(design, case) rows that did not converge."""
        return self.summary.rows_not_converged

    @property
    def passed_designs(self) -> int:
        """Designs that converged and meet every requirement."""
        return self.summary.passed

    @property
    def requirements_met(self) -> bool | None:
        """Every solved design meets every requirement (None when there is none)."""
        return None if not self.requirements else self.summary.passed == self.summary.designs

    def summary_text(self) -> str:
        """The summary as ``pms sweep`` prints it (convergence, pass rates, outputs)."""
        return summary_text(self.summary, self.study, self.options, self.designs, self.cases)


def read_inputs(model: Model | str | os.PathLike[str], study: Study | str | os.PathLike[str],
           sampled: bool = True) -> tuple[Model, Study, str, str]:
    """The model and the study, each read when given as a path (``read_model``, ``read_study``
    with ``sampled``), and the files they came from ('' for a model built in code)."""
    from pms_analytic.model.reader import read_model
    from pms_analytic.model.study import read_study

    if not isinstance(model, Model):
        model = read_model(Path(model))
    if not isinstance(study, Study):
        study = read_study(Path(study), model, sampled=sampled)
    return model, study, model.source, study.source


def run_sweep(model: Model | str | os.PathLike[str], study: Study | str | os.PathLike[str],
              options: Options | None = None, *, executor: Executor = None, out: str | os.PathLike[str] | None = None,
              resume: bool = False, chunk: int | None = None, limit: int | None = None,
              max_designs: int = MAX_DESIGNS, keep_table: bool = True, progress: bool | None = None) -> SweepResult:
    """Solve every design of a study for every load case, as ``pms sweep`` does.

    Parameters
    ----------
    model : Model or path
        The model, or its file (read with ``read_model``).  With ``out`` it must come from a
        file (``model.source``): its contents are the resume fingerprint.
    study : Study or path
        The study (``read_study``), or its file.
    options : Options, optional
        The analysis options (default ``Options()``).
    executor : None, int, str or distributed.Client, optional
        Where the chunks run: None every core (a sweep estimated under 2 s in this process),
        N local processes (1: this process), a Dask scheduler's address ('tcp://HOST:PORT'),
        or a ``distributed.Client`` (left open).
    out : path, optional
        The table, TABLE.csv or TABLE.parquet: each finished chunk is kept in TABLE.parts/
        and the table written when every chunk is there (docs/study-format.md).
    resume : bool, optional
        Go on with an interrupted sweep into ``out`` (its inputs checked against the manifest).
    chunk : int, optional
        Designs per chunk (default: the study's ``chunk``, else chosen from the size).
    limit : int, optional
        Solve only the chunks that hold the first ``limit`` designs (the rest stays for
        ``resume``; the result is then 'unfinished').
    max_designs : int, optional
        Refuse a study of more designs than this.
    keep_table : bool, optional
        Without ``out``, keep the whole table in memory (``SweepResult.table``).
    progress : bool, optional
        A progress bar on standard error (default: when it is a terminal).

    Returns
    -------
    SweepResult
        The status, the summary and the table (its path, or in memory).

    Raises
    ------
    ModelError
        Bad input (one line naming the file, the key and the value).
    SweepInterrupted
        Interrupted; the finished chunks are kept with ``out``.
    """
    model, study, model_path, study_path = read_inputs(model, study)
    options = options or Options()
    out_path = os.fspath(out) if out is not None else None
    inputs = model_inputs(model_path, study_path) if model_path else [study_path]
    conns = connections(model, options.strut, options.rotational_set)
    idle = unused(study.parameters, conns, [s.name for s in model.struts])
    if idle:
        p = idle[0]
        raise ModelError(f"{study_path}: parameter '{p.name}' target: {p.target!r}: the {options.strut} strut model "
                         f"has no mount {p.mount!r} (a strut's mounts are <strut>/mount1 and /mount2 in the generic "
                         "model, <strut>/simplified in the simplified one)")
    if out_path is not None:
        if Path(out_path).suffix.lower() not in (".csv", ".parquet"):
            raise ModelError(f"-o {out_path}: the table is written as .csv or .parquet (by the file's extension)")
        check_output(out_path, inputs)
        if not (model_path and study_path and os.path.isfile(model_path) and os.path.isfile(study_path)):
            raise ModelError(f"{out_path}: a table written chunk by chunk needs the model and the study read from "
                             "files (their contents are what a resume is checked against)")
    if resume and out_path is None:
        raise ModelError("--resume needs -o TABLE (the table the interrupted sweep was writing)")
    if isinstance(executor, str) and address_problem(executor):
        raise ModelError(str(address_problem(executor)))
    D, K = design_count(study), len(model.load_cases)
    reqs = tuple(model.requirements) + tuple(study.requirements)
    with_modes = study.needs_modes or any(r.per_mode for r in reqs)
    if with_modes and model.powertrain.inertia is None:
        raise ModelError(f"{study_path}: outputs.modes: the modes need powertrain.inertia, which {model_path} does "
                         "not give")
    extra = extra_seconds(model, study, with_modes)
    _work_limits(study, D, K, options, with_modes, max_designs, extra)
    given = chunk or study.chunk
    C = chunk_size(D, K, options, with_modes, given, extra)
    lock = TableLock(out_path).acquire() if out_path is not None else None
    try:
        parts = None
        if out_path is not None:
            real = os.path.realpath(out_path)
            clean_stale(os.path.dirname(real) or ".", os.path.basename(real))
            want = fingerprint(model_path, study_path, inputs, options, D, C)
            parts = open_parts(out_path, want, resume, bool(given), model_path, study_path)
            C = want["chunk"]  # an interrupted run's, when it chose another
        run = _Run(model, study, options, len(conns), reqs, with_modes, D, C, parts, out_path, inputs, extra)
        return run.go(executor, limit, keep_table and out_path is None, progress)
    finally:
        if lock is not None:
            lock.release()


def _work_limits(study: Study, D: int, K: int, options: Options, with_modes: bool, max_designs: int,
                 extra: float = 0.0) -> None:
    """Refuse at once a study that asks for more than the limits (naming the count, the
    cost and how to go past it)."""
    what = {"lhs": "study.samples", "random": "study.samples", "grid": "the grid's levels",
            "corners": "the corners (2^parameters)"}[study.method]
    if D > max_designs:
        seconds = D * design_seconds(K, options, with_modes, extra)
        raise ModelError(f"{study.source}: {what}: {D:.4g} designs x {K} load cases, about {_duration(seconds)} of "
                         f"solving on one core ({options.kinematics} kinematics), over the limit of "
                         f"{max_designs:.4g} designs: raise it with --max-designs N (the designs are drawn and "
                         "written chunk by chunk, so only time and disk grow), or study fewer designs")
    need = D * len(study.parameters) * Designs.LHS_BYTES
    if study.method == "lhs" and need > LHS_MAX_BYTES:
        raise ModelError(f"{study.source}: study.samples: a Latin hypercube of {D:.4g} designs is drawn at once "
                         f"({need / 2**30:.1f} GiB, over the {LHS_MAX_BYTES / 2**30:.0f} GiB limit): use method "
                         "'random', which is drawn chunk by chunk, or fewer samples")


def _duration(seconds: float) -> str:
    for unit, size in (("years", 365.25 * 86400), ("days", 86400), ("hours", 3600), ("minutes", 60)):
        if seconds >= 2 * size:
            return f"{seconds / size:.3g} {unit}"
    return f"{seconds:.3g} s"


@dataclass
class _Run:
    """One run of a sweep whose inputs were checked: the chunks not done solved and kept."""

    model: Model
    study: Study
    options: Options
    mounts: int
    reqs: tuple[Requirement, ...]
    with_modes: bool
    D: int
    C: int
    parts: Parts | None
    out: str | None
    inputs: list[str]
    extra: float = 0.0  #: seconds per design beyond the batch (``extra_seconds``)

    def go(self, executor: Executor, limit: int | None, keep: bool, progress: bool | None) -> SweepResult:
        """Solve the chunks not done (``parts``: those on disk) and write the table."""
        from pms.studies.sweep import DESIGN_METRICS, ChunkJob, run_chunk, warm_up_chunk

        D, C, K, parts, source = self.D, self.C, len(self.model.load_cases), self.parts, Designs(self.study)
        nchunks = max(1, math.ceil(D / C)) if D else 0
        labels = [r.label for r in self.reqs]
        summary = Summary(list(DESIGN_METRICS) + [f"{lab} ({r.unit})" for lab, r in zip(labels, self.reqs)], labels,
                          max(1, math.ceil(D / SAMPLE)))
        todo: list[int] = []
        done: set[int] = set()
        for i in range(nchunks):
            old = parts.load(i) if parts is not None else None
            if old is None:
                todo.append(i)
                continue
            done.add(i)
            start = i * C
            summary.add(start, source.block(start, start + C), np.hstack([old["metrics"], old["required"]]),
                        old["satisfied"], old["design_pass"], old["converged"], int(old["rows_not_converged"]))
        if parts is not None and len(parts.done) != len(done):
            parts.done = {k: v for k, v in parts.done.items() if int(k.split("-")[1]) in done}
            parts.write_manifest()
        if limit is not None:
            todo = [i for i in todo if i * C < limit]
        todo_designs = sum(min(C, D - i * C) for i in todo)
        given = executor if isinstance(executor, int) and not isinstance(executor, bool) else None
        scheduler = executor if executor is not None and given is None else None
        workers = given or default_workers()
        if executor is None and todo_designs * design_seconds(K, self.options, self.with_modes, self.extra) < IN_PROCESS_SECONDS:
            workers = 1  # by default a small sweep runs here: workers would cost more to start than they save
        workers = min(workers, max(1, len(todo)))

        def jobs() -> Iterator[ChunkJob]:
            for i in todo:  # each chunk's designs drawn when it is submitted: never all at once
                start = i * C
                yield ChunkJob(i, self.model, self.options, self.study.parameters, source.block(start, start + C),
                               start, self.with_modes, self.reqs)

        bar = _progress(todo_designs, progress)
        stopped = None
        kept: dict[int, bytes] = {}
        join = None  # the table joined while the chunks are solved (a sweep of many chunks into a file)
        try:
            if parts is not None and self.out is not None and limit is None and nchunks > 1 and streamed(self.out):
                join = TableJoin(parts.dir, nchunks, self.out, self.inputs)
                join.add(done)  # the chunks of an interrupted run, as far as they go in order
            with Pool(workers, scheduler) as pool:
                if workers > 1 and scheduler is None and todo:
                    # one worker compiles the kernels (or loads them) alone; the others, started after it, load them
                    # from the disk cache it filled; this process never imports numba (about 150 MB resident)
                    first = next(jobs())
                    list(pool.run(warm_up_chunk, [first]))
                for _, out in pool.run(run_chunk, jobs()):
                    start = out.index * C
                    if parts is not None:
                        parts.save(out)
                    elif keep:
                        kept[out.index] = out.table
                    summary.add(start, source.block(start, start + C), np.hstack([out.metrics, out.required]),
                                out.satisfied, out.design_pass, out.converged, out.rows_not_converged)
                    done.add(out.index)
                    if join is not None:
                        join.add(done)
                    bar.update(len(out.converged))
        except KeyboardInterrupt:
            if join is not None:
                join.abort()
            bar.close()
            where = f"; the finished chunks are in {parts.dir}: continue with --resume" if parts is not None else ""
            raise SweepInterrupted(f"interrupted after {len(done)} of {nchunks} chunks{where}", len(done), nchunks,
                                   str(parts.dir) if parts is not None else None) from None
        except WorkerFault as exc:
            stopped = str(exc)
        except BaseException:
            if join is not None:
                join.abort()
            raise
        bar.close()
        finished = stopped is None and len(done) == nchunks
        if join is not None and not finished:
            join.abort()
        path = table = None
        if finished and parts is not None and self.out is not None:
            if join is not None:
                join.finish()
            else:
                assemble_table(parts.dir, nchunks, self.out, self.inputs)
            shutil.rmtree(parts.dir)
            path = self.out
        elif finished and keep:
            table = _join(kept, nchunks)
        return SweepResult("finished" if finished else "unfinished", summary, self.study, self.options, D, K,
                           D * K * self.mounts, C, nchunks, len(done), self.reqs, path, table, stopped)


def _join(tables: dict[int, bytes], nchunks: int) -> pa.Table | None:
    """The chunks' Parquet files, in order, as one table (None for a sweep of no design)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    if not nchunks:
        return None
    return pa.concat_tables([pq.read_table(pa.BufferReader(tables[i])) for i in range(nchunks)])


def _progress(total: int, show: bool | None) -> Any:
    from tqdm import tqdm

    return tqdm(total=total, unit="design", file=sys.stderr, disable=not (sys.stderr.isatty() if show is None else show),
                leave=False)
