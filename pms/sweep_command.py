"""``pms sweep``: every design of a study solved for every load case, streamed to a table.

    pms sweep MODEL STUDY [-o TABLE.csv|TABLE.parquet] [--workers N] [--scheduler ADDRESS]
              [--kinematics paper|exact] [--strut generic|simplified] [--rotational ...]
              [--chunk N] [--resume] [--limit N] [--figure FILE.png]

The designs are cut into chunks (``--chunk``, or the study's ``[study] chunk``, or a size
chosen from the number of designs and cases alone, so that the same study always gives the
same chunks); each chunk is solved in one batch on a local process (``--workers``, default
every core) or on a Dask cluster (``--scheduler tcp://HOST:PORT``).  With ``-o`` each
finished chunk is written at once to ``TABLE.parts/`` (atomically); when every chunk is
there they are joined into TABLE in design order and the folder is removed.  An interrupted
run (Ctrl-C, a kill, ``--limit``) keeps its finished chunks; ``--resume`` solves only the
others (the model, study, options and chunking must be the same: it checks).

The summary (standard output): converged rows, the pass rate against the requirements (the
model's ``[requirements]`` and the study's), per output the min, percentiles and max over the
designs; ``--figure`` draws histograms and scatter against each parameter.

Exit status: 0 every case of every design converged and met every requirement (or none was
set); 3 some case did not converge (its rows say converged false); 4 every case converged but
some design fails a requirement; 2 bad input; 130 interrupted (finished chunks kept).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import shutil
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

EXIT_OK, EXIT_USAGE, EXIT_NOT_CONVERGED, EXIT_REQUIREMENT, EXIT_INTERRUPTED = 0, 2, 3, 4, 130
PARTS_FORMAT = "pms-sweep-parts 1"
CHUNK_ROWS = 3000  #: a chunk holds at most about this many (design, case) rows (in cache; measured)
MIN_CHUNKS = 16  #: and the designs are cut into at least this many chunks when they allow it
IN_PROCESS_ROWS = 6000  #: below this many rows a sweep runs in this process (no start-up cost)
SAMPLE = 100_000  #: percentiles and the figure use at most this many designs (every k-th)
PERCENTILES = (5, 50, 95)


def add_command(sub) -> None:
    """Register ``pms sweep`` on the ``pms`` parser's subparsers ``sub``."""
    from .arguments import add_engine, add_model, add_option, count

    p = sub.add_parser("sweep", help="solve every design of a study (grid, LHS, random, tolerance corners)")
    add_model(p, cases=False)  # MODEL, --strut, --rotational
    p.add_argument("study", help="study file (TOML, docs/study-format.md)")
    add_option(p, "kinematics")
    add_engine(p)
    p.add_argument("-o", "--output", metavar="TABLE", help="the result table: TABLE.csv or TABLE.parquet")
    p.add_argument("--workers", type=count, default=None, metavar="N",
                   help="local processes (default: every core; small sweeps run in this process)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="run the chunks on this Dask scheduler (tcp://HOST:PORT)")
    p.add_argument("--chunk", type=count, default=None, metavar="N", help="designs per chunk")
    p.add_argument("--resume", action="store_true", help="go on with an interrupted sweep into the same -o TABLE")
    p.add_argument("--limit", type=count, default=None, metavar="N",
                   help="solve only the chunks that hold the first N designs (the rest stays for --resume)")
    p.add_argument("--figure", metavar="FILE.png", help="histograms and scatter against each parameter")
    p.set_defaults(func=cmd_sweep)


def chunk_size(designs: int, cases: int, given: int | None = None) -> int:
    """Designs per chunk: ``given``, else from the sweep's size alone (never from the
    workers, so that a resumed or distributed run cuts the same chunks)."""
    if given:
        return given
    cap = max(1, CHUNK_ROWS // max(cases, 1))
    return int(max(1, min(cap, math.ceil(designs / MIN_CHUNKS))))


def _sha(path: str) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


@dataclass
class Summary:
    """What the summary needs, accumulated chunk by chunk (never the table).

    Attributes:
        metric_names: the per-design numbers (sweep.DESIGN_METRICS + each requirement's value).
        designs: designs summed so far.
        converged: designs with every case converged.
        passed: designs that meet every requirement (and converged).
        rows_not_converged: (design, case) rows that did not converge.
        satisfied: per requirement, designs that meet it.
        low, high: per metric, the min and max so far.
        sample_values, sample_metrics: the designs kept for percentiles and the figure
            (every ``stride``-th design).
        stride: see above.
    """

    metric_names: list[str]
    requirement_labels: list[str]
    stride: int
    designs: int = 0
    converged: int = 0
    passed: int = 0
    rows_not_converged: int = 0
    satisfied: np.ndarray | None = None
    low: np.ndarray | None = None
    high: np.ndarray | None = None
    sample_values: list = field(default_factory=list)
    sample_metrics: list = field(default_factory=list)

    def add(self, start: int, values: np.ndarray, metrics: np.ndarray, satisfied: np.ndarray,
            design_pass: np.ndarray, converged: np.ndarray, rows_not_converged: int) -> None:
        """Add one chunk's per-design numbers (designs start .. start + len - 1)."""
        self.designs += len(values)
        self.converged += int(converged.sum())
        self.passed += int(design_pass.sum())
        self.rows_not_converged += rows_not_converged
        sat = satisfied.sum(axis=0)
        self.satisfied = sat if self.satisfied is None else self.satisfied + sat
        with np.errstate(invalid="ignore"), _quiet():
            lo, hi = np.nanmin(metrics, axis=0), np.nanmax(metrics, axis=0)
        self.low = lo if self.low is None else np.fmin(self.low, lo)
        self.high = hi if self.high is None else np.fmax(self.high, hi)
        keep = (start + np.arange(len(values))) % self.stride == 0
        self.sample_values.append(values[keep])
        self.sample_metrics.append(metrics[keep])


class _quiet:
    def __enter__(self):
        import warnings

        self._w = warnings.catch_warnings()
        self._w.__enter__()
        warnings.simplefilter("ignore", RuntimeWarning)

    def __exit__(self, *exc):
        self._w.__exit__(*exc)


def summary_text(s: Summary, study, options, D: int, K: int, names: Sequence[str]) -> str:
    """The summary as text: convergence, pass rates, and per output min, percentiles, max."""
    lines = [f"Sweep: {D} designs x {K} load cases ({study.method}"
             + (f", seed {study.seed}" if study.method in ("lhs", "random") else "") + f"), kinematics "
             f"{options.kinematics}, strut {options.strut}, rotational {options.rotational}",
             f"Parameters: " + ", ".join(f"{p.name} ({p.target}, {p.kind} {p.low:g}..{p.high:g})"
                                          for p in study.parameters),
             f"Converged: {s.designs * K - s.rows_not_converged} of {s.designs * K} cases "
             f"({s.converged} of {s.designs} designs with every case converged)"]
    if s.requirement_labels:
        rate = 100.0 * s.passed / max(s.designs, 1)
        lines.append(f"Requirements: {s.passed} of {s.designs} designs meet every one ({rate:.1f} %)")
        for label, n in zip(s.requirement_labels, s.satisfied if s.satisfied is not None else []):
            lines.append(f"  {label}: {int(n)} of {s.designs} ({100.0 * n / max(s.designs, 1):.1f} %)")
    V = np.concatenate(s.sample_metrics) if s.sample_metrics else np.zeros((0, len(s.metric_names)))
    lines += ["", "Outputs over the designs" + (f" (percentiles from every {s.stride}th design, {len(V)} in all)"
                                                 if s.stride > 1 else "") + ":"]
    header = ["output", "min", *(f"p{p}" for p in PERCENTILES), "max"]
    rows = []
    for i, name in enumerate(s.metric_names):
        col = V[:, i] if len(V) else np.zeros(0)
        col = col[np.isfinite(col)]
        if not col.size:
            continue
        pct = np.percentile(col, PERCENTILES)
        rows.append([name, f"{s.low[i]:.4g}", *(f"{v:.4g}" for v in pct), f"{s.high[i]:.4g}"])
    widths = [max(len(r[j]) for r in [header] + rows) for j in range(len(header))]
    for r in [header, ["-" * w for w in widths]] + rows:
        lines.append("  ".join(c.ljust(w) if j == 0 else c.rjust(w) for j, (c, w) in enumerate(zip(r, widths))))
    return "\n".join(lines) + "\n"


def _manifest(args, options, D: int, C: int, columns: list[str]) -> dict:
    return {"format": PARTS_FORMAT, "model_sha256": _sha(args.model), "study_sha256": _sha(args.study),
            "options": {k: v for k, v in options.as_dict().items() if k != "engine"},  # both engines: one table
            "designs": D, "chunk": C, "columns": columns}


def _check_manifest(parts: Path, want: dict, resume: bool, output: str) -> None:
    from pms_analytic.model import ModelError

    path = parts / "manifest.json"
    if not path.exists():
        if resume:
            raise ModelError(f"{output}: --resume: there is no interrupted sweep here ({parts} is missing)")
        return
    if not resume:
        raise ModelError(f"{output}: an interrupted sweep into this file is in {parts}: continue it with --resume, "
                         "or remove that folder")
    have = json.loads(path.read_text())
    for key in ("format", "model_sha256", "study_sha256", "options", "designs", "chunk", "columns"):
        if have.get(key) != want.get(key):
            what = {"model_sha256": "the model file", "study_sha256": "the study file"}.get(key, key)
            raise ModelError(f"{output}: --resume: {what} differs from the interrupted sweep's "
                             f"({have.get(key)!r} there, {want.get(key)!r} now)")


def _write_atomic(path: Path, write) -> None:
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def _save_part(parts: Path, out) -> None:
    import pyarrow.parquet as pq

    stem = f"chunk-{out.index:06d}"
    _write_atomic(parts / f"{stem}.npz", lambda p: np.savez(open(p, "wb"), metrics=out.metrics, required=out.required,
                                                            satisfied=out.satisfied, design_pass=out.design_pass,
                                                            converged=out.converged,
                                                            rows_not_converged=np.array(out.rows_not_converged)))
    _write_atomic(parts / f"{stem}.parquet", lambda p: pq.write_table(out.table, p))


def _load_part(parts: Path, i: int):
    stem = f"chunk-{i:06d}"
    if not (parts / f"{stem}.parquet").exists() or not (parts / f"{stem}.npz").exists():
        return None
    with np.load(parts / f"{stem}.npz") as z:
        return {k: z[k] for k in z.files}


def assemble_table(parts: Path, nchunks: int, output: str) -> None:
    """Join the chunk files, in order, into ``output`` (.parquet or .csv), streaming one chunk
    at a time; written to a temporary file and renamed."""
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    target = Path(output)

    def write(tmp: Path) -> None:
        writer = None
        try:
            for i in range(nchunks):
                t = pq.read_table(parts / f"chunk-{i:06d}.parquet")
                if writer is None:
                    if target.suffix.lower() == ".parquet":
                        writer = pq.ParquetWriter(tmp, t.schema)
                    else:
                        writer = pacsv.CSVWriter(tmp, t.schema, write_options=pacsv.WriteOptions(quoting_header="none"))
                writer.write_table(t)
        finally:
            if writer is not None:
                writer.close()

    real = Path(os.path.realpath(target))
    _write_atomic(real, write)


def cmd_sweep(args) -> int:
    """``pms sweep``; returns the exit status."""
    from .arguments import options_from
    from .files import emit
    from pms_analytic.batch import warm_up
    from pms_analytic.design import unused
    from pms_analytic.model import ModelError, connections
    from pms_analytic.reader import read_model
    from pms_analytic.study import designs, read_study

    from .parallel import default_workers, run_jobs
    from .sweep import DESIGN_METRICS, ChunkJob, run_chunk

    model = read_model(args.model)
    study = read_study(args.study, model)
    options = options_from(args)
    conns = connections(model, options.strut, options.rotational)
    idle = unused(study.parameters, conns, [s.name for s in model.struts])
    if idle:
        p = idle[0]
        raise ModelError(f"{args.study}: parameter '{p.name}' target: {p.target!r}: the {options.strut} strut model "
                         f"has no mount {p.mount!r} (a strut's mounts are <strut>/mount1 and /mount2 in the generic "
                         "model, <strut>/simplified in the simplified one)")
    out_path = args.output
    if out_path is not None and Path(out_path).suffix.lower() not in (".csv", ".parquet"):
        raise ModelError(f"-o {out_path}: the table is written as .csv or .parquet (by the file's extension)")
    if out_path is not None and os.path.realpath(out_path) in {os.path.realpath(args.model), os.path.realpath(args.study)}:
        raise ModelError(f"-o {out_path}: is one of the input files")
    if args.resume and out_path is None:
        raise ModelError("--resume needs -o TABLE (the table the interrupted sweep was writing)")
    values = designs(study)
    D, K = len(values), len(model.load_cases)
    C = chunk_size(D, K, args.chunk or study.chunk)
    starts = list(range(0, D, C))
    reqs = tuple(model.requirements) + tuple(study.requirements)
    with_modes = study.needs_modes or any(r.per_mode for r in reqs)
    if with_modes and model.powertrain.inertia is None:
        raise ModelError(f"{args.study}: outputs.modes: the modes need powertrain.inertia, which {args.model} does not give")
    jobs = [ChunkJob(i, model, options, study.parameters, values[s:s + C], s, with_modes, reqs)
            for i, s in enumerate(starts)]
    labels = [r.label for r in reqs]
    summary = Summary(list(DESIGN_METRICS) + [f"{lab} ({r.unit})" for lab, r in zip(labels, reqs)], labels,
                      max(1, math.ceil(D / SAMPLE)))
    parts = None
    todo = list(range(len(jobs)))
    on_disk: list[int] = []
    if out_path is not None:
        parts = Path(str(out_path) + ".parts")
        want = _manifest(args, options, D, C, [])
        _check_manifest(parts, want, args.resume, out_path)
        parts.mkdir(parents=True, exist_ok=True)
        (parts / "manifest.json").write_text(json.dumps(want, indent=1))
        todo = []
        for i in range(len(jobs)):
            old = _load_part(parts, i) if args.resume else None
            if old is None:
                todo.append(i)
                continue
            on_disk.append(i)
            summary.add(jobs[i].start, jobs[i].values, np.hstack([old["metrics"], old["required"]]), old["satisfied"],
                        old["design_pass"],
                        old["converged"], int(old["rows_not_converged"]))
    limit_chunks = None
    if args.limit is not None:
        limit_chunks = {i for i in todo if jobs[i].start < args.limit}
        todo = [i for i in todo if i in limit_chunks]
    workers = args.workers or default_workers()
    if args.scheduler is None and D * K < IN_PROCESS_ROWS:
        workers = 1
    progress = _progress(sum(len(jobs[i].values) for i in todo))
    done = set(on_disk)
    if workers > 1 and args.scheduler is None and todo:  # compiled here once, loaded from the cache by the workers
        warm_up(model, options, study.parameters, values)
    try:
        for _, out in run_jobs(run_chunk, [jobs[i] for i in todo], workers, args.scheduler):
            job = jobs[out.index]
            if parts is not None:
                _save_part(parts, out)
            summary.add(job.start, job.values, np.hstack([out.metrics, out.required]), out.satisfied,
                        out.design_pass, out.converged, out.rows_not_converged)
            done.add(out.index)
            progress.update(len(job.values))
    except KeyboardInterrupt:
        progress.close()
        where = f"; the finished chunks are in {parts}: continue with --resume" if parts is not None else ""
        print(f"error: interrupted after {len(done)} of {len(jobs)} chunks{where}", file=sys.stderr)
        return EXIT_INTERRUPTED
    progress.close()
    text = summary_text(summary, study, options, D, K, study.names)
    if parts is not None:
        if len(done) == len(jobs):
            assemble_table(parts, len(jobs), out_path)
            shutil.rmtree(parts)
            text += f"\nTable: {out_path} ({D * K * len(conns)} rows)\n"
        else:
            text += (f"\nNot finished: {len(done)} of {len(jobs)} chunks done (--limit {args.limit}); the table is "
                     f"written when every chunk is: continue with --resume -o {out_path}\n")
    if args.figure:
        from .plots import sweep_figure

        sv = np.concatenate(summary.sample_values) if summary.sample_values else np.zeros((0, len(study.parameters)))
        sm = np.concatenate(summary.sample_metrics) if summary.sample_metrics else np.zeros((0, len(summary.metric_names)))
        emit(sweep_figure(study.names, sv, summary.metric_names, sm, f"{model.name}: {D} designs ({study.method})"),
             args.figure, [args.model, args.study])
    sys.stdout.write(text)
    if summary.rows_not_converged:
        return EXIT_NOT_CONVERGED
    if reqs and summary.passed < summary.designs:
        return EXIT_REQUIREMENT
    return EXIT_OK


def _progress(total: int):
    from tqdm import tqdm

    return tqdm(total=total, unit="design", file=sys.stderr, disable=not sys.stderr.isatty(), leave=False)
