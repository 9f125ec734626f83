"""``pms sweep``: every design of a study solved for every load case, streamed to a table.

    pms sweep MODEL STUDY [-o TABLE.csv|TABLE.parquet] [--workers N] [--scheduler ADDRESS]
              [--kinematics paper|exact] [--strut generic|simplified] [--rotational ...]
              [--chunk N] [--resume] [--limit N] [--max-designs N] [--figure FILE.png]

The designs are drawn chunk by chunk (``study.Designs``: never all at once) and each chunk
is solved in one batch on a local process (``--workers``, default every core) or on a Dask
cluster (``--scheduler tcp://HOST:PORT``).  The chunk size (``--chunk``, or the study's
``[study] chunk``, or ``chunk_size``) is chosen from the measured solve time per design so
that a chunk takes at least ten times a task's round trip; it is kept in the manifest, so a
resumed run cuts the same chunks.  With ``-o`` each finished chunk is written at once to
``TABLE.parts/`` (atomically) and entered, with its checksums, in ``TABLE.parts/manifest.json``;
when every chunk is there they are joined into TABLE in design order and the folder is
removed.  ``TABLE.lock`` (the owner's pid, an advisory lock) keeps a second run off the same
table.  An interrupted run (Ctrl-C, SIGTERM, SIGHUP, a kill, ``--limit``, a worker fault)
keeps its finished chunks; ``--resume`` checks the inputs against the manifest (naming what
changed), verifies every chunk's checksum (solving again, and saying so, what fails) and
solves only the others; ``--resume`` after an interruption before the first chunk simply
solves every chunk.

The summary (standard output): converged rows, the pass rate against the requirements (the
model's ``[requirements]`` and the study's), per output the min, percentiles and max over the
designs; ``--figure`` draws histograms and scatter against each parameter.

Exit status: 0 every case of every design converged and met every requirement (or none was
set); 3 some case did not converge (its rows say converged false); 4 every case converged but
some design fails a requirement; 5 not finished (``--limit``, or the workers failed: the
finished chunks are kept, ``--resume`` goes on); 2 bad input; 130 interrupted (finished
chunks kept).
"""

from __future__ import annotations

import errno
import hashlib
import json
import math
import os
import shutil
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from collections.abc import Iterator, Sequence

import numpy as np

from pms_analytic.model.model import ModelError
from pms_analytic.model.study import Designs, design_count

from pms.cli.files import atomic_write, check_output, clean_stale, emit, model_inputs, open_output, pid_alive
from pms.studies.parallel import WorkerFault, address_problem, default_workers, run_jobs

EXIT_OK, EXIT_USAGE, EXIT_NOT_CONVERGED, EXIT_REQUIREMENT, EXIT_UNFINISHED, EXIT_INTERRUPTED = 0, 2, 3, 4, 5, 130
PARTS_FORMAT = "pms-sweep-parts 2"
#: measured solve time per design-case (s) by (kinematics, engine), chunk included (table,
#: requirements); benchmarks/bench_sweep.py and the compiled-kernel figures of the README
ROW_SECONDS = {("paper", "numpy"): 130e-6, ("paper", "compiled"): 15e-6,
               ("exact", "numpy"): 430e-6, ("exact", "compiled"): 50e-6}
MODES_SECONDS = 100e-6  #: the modes of one design (numpy on either engine)
TASK_SECONDS = 0.020  #: a task's round trip on a worker (measured: Dask 4-18 ms, local processes 1-5 ms)
OVERHEAD = 0.10  #: a chunk takes at least TASK_SECONDS / OVERHEAD
MIN_CHUNKS = 16  #: and the designs are cut into at least this many chunks when that keeps to it
MAX_CHUNK_ROWS = 20_000  #: at most this many design-cases per chunk (memory: about 30 MB of table)
IN_PROCESS_SECONDS = 2.0  #: a sweep estimated below this runs in this process (workers cost their start-up)
MAX_DESIGNS = 10_000_000  #: designs a sweep takes unless --max-designs raises it
LHS_MAX_BYTES = 2 << 30  #: an LHS is drawn at once (study.Designs): at most this much memory
SAMPLE = 100_000  #: percentiles and the figure use at most this many designs (every k-th)
PERCENTILES = (5, 50, 95)


def add_command(sub) -> None:
    """Register ``pms sweep`` on the ``pms`` parser's subparsers ``sub``."""
    from pms.cli.arguments import add_engine, add_model, add_option, count

    p = sub.add_parser("sweep", help="solve every design of a study (grid, LHS, random, tolerance corners)")
    add_model(p, cases=False)  # MODEL, --strut, --rotational
    p.add_argument("study", help="study file (TOML, docs/study-format.md)")
    add_option(p, "kinematics")
    add_engine(p)
    p.add_argument("-o", "--output", metavar="TABLE", help="the result table: TABLE.csv or TABLE.parquet")
    p.add_argument("--workers", type=count, default=None, metavar="N",
                   help="local processes (default: every core, and a sweep estimated under 2 s runs in this process)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="run the chunks on this Dask scheduler (tcp://HOST:PORT)")
    p.add_argument("--chunk", type=count, default=None, metavar="N", help="designs per chunk")
    p.add_argument("--resume", action="store_true", help="go on with an interrupted sweep into the same -o TABLE")
    p.add_argument("--limit", type=count, default=None, metavar="N",
                   help="solve only the chunks that hold the first N designs (the rest stays for --resume)")
    p.add_argument("--max-designs", type=count, default=MAX_DESIGNS, metavar="N",
                   help=f"refuse a study of more designs than this (default {MAX_DESIGNS:.0e})")
    p.add_argument("--figure", metavar="FILE.png", help="histograms and scatter against each parameter")
    p.set_defaults(func=cmd_sweep)


def design_seconds(cases: int, options, with_modes: bool) -> float:
    """The measured solve time of one design (s): its cases and, when asked, its modes."""
    row = ROW_SECONDS.get((options.kinematics, getattr(options, "engine", "numpy")), ROW_SECONDS["exact", "numpy"])
    return cases * row + (MODES_SECONDS if with_modes else 0.0) + 1e-6


def chunk_size(designs: int, cases: int, options, with_modes: bool = False, given: int | None = None) -> int:
    """Designs per chunk: ``given``, else the fewest that keep a task's round trip under
    ``OVERHEAD`` of its solve time (from the measured time per design), more when that still
    leaves ``MIN_CHUNKS`` chunks, at most ``MAX_CHUNK_ROWS`` design-cases; never from the
    workers, so that a local and a distributed run cut the same chunks."""
    if given:
        return given
    floor = math.ceil(TASK_SECONDS / OVERHEAD / design_seconds(cases, options, with_modes))
    cap = max(1, MAX_CHUNK_ROWS // max(cases, 1))
    return int(max(1, min(designs, cap, max(floor, math.ceil(designs / MIN_CHUNKS)))))


def _sha_file(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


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
             "Parameters: " + ", ".join(f"{p.name} ({p.target}, {p.kind} {p.low:g}..{p.high:g})"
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
    low, high = s.low if s.low is not None else np.full(len(s.metric_names), np.nan), \
        s.high if s.high is not None else np.full(len(s.metric_names), np.nan)
    for i, name in enumerate(s.metric_names):
        col = V[:, i] if len(V) else np.zeros(0)
        col = col[np.isfinite(col)]
        if not col.size:
            continue
        pct = np.percentile(col, PERCENTILES)
        rows.append([name, f"{low[i]:.4g}", *(f"{v:.4g}" for v in pct), f"{high[i]:.4g}"])
    widths = [max(len(r[j]) for r in [header] + rows) for j in range(len(header))]
    for r in [header, ["-" * w for w in widths]] + rows:
        lines.append("  ".join(c.ljust(w) if j == 0 else c.rjust(w) for j, (c, w) in enumerate(zip(r, widths))))
    from pms.studies.sweep import summary_notes

    lines += summary_notes(s.metric_names, s.high)
    return "\n".join(lines) + "\n"


def _work_limits(study, D: int, K: int, options, with_modes: bool, max_designs: int) -> None:
    """Refuse at once a study that asks for more than the limits (naming the count, the
    cost and how to go past it)."""
    what = {"lhs": "study.samples", "random": "study.samples", "grid": "the grid's levels",
            "corners": "the corners (2^parameters)"}[study.method]
    if D > max_designs:
        seconds = D * design_seconds(K, options, with_modes)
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


class TableLock:
    """``TABLE.lock``: one sweep at a time writes TABLE.  The file holds the owner's pid and
    an advisory lock (``fcntl.flock``) that the system releases when the owner dies, so a
    lock left by a killed run is taken over; where flock is not available, a lock whose pid
    is no longer alive is."""

    def __init__(self, table: str):
        self.table = table
        self.path = f"{table}.lock"
        self.fd: int | None = None

    def acquire(self) -> TableLock:
        """Take the lock or raise ModelError naming the running sweep's pid."""
        import fcntl

        for _ in range(10):
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                owner = _read_pid(fd)
                os.close(fd)
                raise ModelError(f"{self.table}: another pms sweep (pid {owner or '?'}) is writing this table "
                                 f"({self.path}); wait for it to finish, or stop it and continue with --resume") \
                    from None
            except OSError as exc:  # no flock here (some network file systems): the pid decides
                if exc.errno not in (errno.ENOLCK, errno.EOPNOTSUPP, errno.EINVAL):
                    raise
                owner = _read_pid(fd)
                if owner and owner != os.getpid() and pid_alive(owner):
                    os.close(fd)
                    raise ModelError(f"{self.table}: another pms sweep (pid {owner}) is writing this table "
                                     f"({self.path}); wait for it to finish, or stop it") from None
            try:
                same = os.path.samestat(os.fstat(fd), os.stat(self.path))
            except FileNotFoundError:
                same = False
            if not same:  # the previous owner removed the file between our open and our lock
                os.close(fd)
                continue
            os.ftruncate(fd, 0)
            os.write(fd, f"{os.getpid()}\n".encode())
            self.fd = fd
            return self
        raise ModelError(f"{self.table}: cannot take the lock {self.path}")

    def release(self) -> None:
        """Remove the lock file and let go of it."""
        if self.fd is not None:
            try:
                os.unlink(self.path)
            except OSError:
                pass
            os.close(self.fd)
            self.fd = None

    def __enter__(self) -> TableLock:
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()


def _read_pid(fd: int) -> int | None:
    try:
        text = os.pread(fd, 64, 0).decode("ascii", "replace").strip()
        return int(text) if text.isdigit() else None
    except OSError:
        return None


def _toml_data(path: str) -> Any:
    import tomllib

    try:
        return json.loads(json.dumps(tomllib.loads(Path(path).read_text(encoding="utf-8")), default=str))
    except (OSError, UnicodeDecodeError, ValueError, RecursionError):
        return None


def fingerprint(model_path: str, study_path: str, inputs: Sequence[str], options, D: int, C: int) -> dict:
    """What a resumed sweep must share with the interrupted one: the model's and the study's
    contents (as data, so a changed comment does not count), every other file the model reads
    (its CSV curves: by SHA-256), the options, the number of designs and the chunking."""
    files: dict[str, str | None] = {}
    for f in inputs:
        if os.path.realpath(f) not in (os.path.realpath(model_path), os.path.realpath(study_path)):
            try:
                files[os.path.relpath(f, os.path.dirname(model_path) or ".")] = _sha_file(f)
            except OSError:
                files[f] = None
    return {"format": PARTS_FORMAT, "model": _toml_data(model_path), "study": _toml_data(study_path),
            "files": files, "options": options.as_dict(), "designs": D, "chunk": C}


#: options a resumed run may change: the engines give the same numbers (held by a test)
FREE_OPTIONS = ("engine",)


def differences(have: dict, want: dict, model_path: str, study_path: str) -> list[str]:
    """What differs between the interrupted sweep's fingerprint ``have`` and this run's
    ``want``, in words naming the keys (empty when they agree)."""
    out = []
    if have.get("format") != want["format"]:
        return [f"the chunk files' format ({have.get('format')!r} there, {want['format']!r} now)"]
    for key, path in (("model", model_path), ("study", study_path)):
        keys = _changed_keys(have.get(key), want[key])
        if keys:
            shown = ", ".join(keys[:6]) + (f" and {len(keys) - 6} more" if len(keys) > 6 else "")
            out.append(f"the {key} file {path}: {shown}")
    old, new = have.get("files", {}), want["files"]
    for name in sorted(set(old) | set(new)):
        if old.get(name) != new.get(name):
            how = "no longer read" if name not in new else "newly read" if name not in old else "its contents changed"
            out.append(f"the file {name} read by the model: {how}")
    ho, wo = have.get("options", {}), want["options"]
    for k in sorted(set(ho) | set(wo)):
        if k not in FREE_OPTIONS and ho.get(k) != wo.get(k):
            out.append(f"option {k} ({ho.get(k)!r} there, {wo.get(k)!r} now)")
    for k, what in (("designs", "the number of designs"), ("chunk", "--chunk")):
        if have.get(k) != want[k]:
            out.append(f"{what} ({have.get(k)} there, {want[k]} now)")
    return out


def _changed_keys(a: Any, b: Any, at: str = "") -> list[str]:
    """The dotted keys (``mount[0].position``) where the TOML data ``a`` and ``b`` differ."""
    if isinstance(a, dict) and isinstance(b, dict):
        out = []
        for k in list(a) + [k for k in b if k not in a]:
            where = f"{at}.{k}" if at else str(k)
            if k not in a:
                out.append(f"{where} (added)")
            elif k not in b:
                out.append(f"{where} (removed)")
            else:
                out += _changed_keys(a[k], b[k], where)
        return out
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b) and any(isinstance(x, (dict, list)) for x in a):
        return [k for i, (x, y) in enumerate(zip(a, b)) for k in _changed_keys(x, y, f"{at}[{i}]")]
    if a != b:
        shown = f" ({_short(a)} there, {_short(b)} now)" if not isinstance(a, (dict, list)) or not isinstance(b, (dict, list)) else ""
        return [f"{at or 'the whole file'}{shown}"]
    return []


def _short(v: Any) -> str:
    text = json.dumps(v)
    return text if len(text) <= 30 else text[:27] + "..."


def _stem(i: int) -> str:
    return f"chunk-{i:06d}"


class Parts:
    """``TABLE.parts/``: the finished chunks of a sweep (a Parquet file and an ``.npz`` of its
    per-design numbers each) and ``manifest.json``: the sweep's fingerprint and, per chunk,
    the SHA-256 of both files (entered after they are written, so a chunk is done exactly
    when the manifest says so and its files match)."""

    def __init__(self, table: str, fingerprint: dict):
        self.table = table
        self.dir = Path(f"{table}.parts")
        self.manifest = self.dir / "manifest.json"
        self.fingerprint = fingerprint
        self.done: dict[str, dict[str, str]] = {}

    def read_manifest(self) -> dict | None:
        """The manifest on disk; None when missing; raises ValueError when unreadable."""
        try:
            text = self.manifest.read_text(encoding="utf-8")
        except FileNotFoundError:
            return None
        except (OSError, UnicodeDecodeError) as exc:
            raise ValueError(str(exc)) from None
        data = json.loads(text)
        if not isinstance(data, dict) or not isinstance(data.get("done", {}), dict):
            raise ValueError("not a manifest")
        return data

    def chunk_files(self) -> list[str]:
        """The chunk files in the folder."""
        try:
            return sorted(n for n in os.listdir(self.dir) if n.startswith("chunk-"))
        except OSError:
            return []

    def write_manifest(self) -> None:
        """Write the manifest (atomically)."""
        atomic_write(self.manifest, json.dumps({**self.fingerprint, "done": self.done}, indent=1) + "\n")

    def save(self, out) -> None:
        """Write a finished chunk's two files and enter them in the manifest."""
        import io

        stem = _stem(out.index)
        buf = io.BytesIO()
        np.savez(buf, metrics=out.metrics, required=out.required, satisfied=out.satisfied,
                 design_pass=out.design_pass, converged=out.converged,
                 rows_not_converged=np.array(out.rows_not_converged))
        npz = buf.getvalue()
        atomic_write(self.dir / f"{stem}.parquet", out.table)
        atomic_write(self.dir / f"{stem}.npz", npz)
        self.done[stem] = {"parquet": out.table_sha256, "npz": hashlib.sha256(npz).hexdigest()}
        self.write_manifest()

    def load(self, i: int) -> dict | None:
        """Chunk ``i``'s per-design numbers if it is done and its files match their checksums,
        else None (and a chunk entered in the manifest that fails is dropped from it and said so)."""
        stem = _stem(i)
        sums = self.done.get(stem)
        if sums is None:
            return None
        try:
            ok = all(_sha_file(self.dir / f"{stem}.{ext}") == sums.get(ext) for ext in ("parquet", "npz"))
            if ok:
                with np.load(self.dir / f"{stem}.npz") as z:
                    data = {k: z[k] for k in z.files}
        except (OSError, ValueError, KeyError, EOFError) as exc:
            ok, why = False, f"unreadable ({type(exc).__name__})"
        else:
            why = "its files do not match the checksums in the manifest"
        if not ok:
            print(f"warning: {self.dir / stem}: {why}: solving chunk {i} again", file=sys.stderr)
            del self.done[stem]
            return None
        return data


def open_parts(table: str, want: dict, resume: bool, given_chunk: bool, model_path: str, study_path: str) -> Parts:
    """The sweep's ``Parts``, checked against an interrupted run's (see the module docstring):
    refuses a folder left by an interrupted sweep without ``--resume`` and a resume whose
    inputs differ (naming the keys); a resume with no usable manifest starts afresh, saying so."""
    parts = Parts(table, want)
    there = parts.dir.exists()
    if there and not parts.dir.is_dir():
        raise ModelError(f"{table}: {parts.dir} is in the way (not a folder of chunks): remove it")
    if there and not resume:
        raise ModelError(f"{table}: an interrupted sweep into this file is in {parts.dir}: continue it with --resume, "
                         "or remove that folder")
    if not there:
        if resume:
            print(f"note: {table}: no chunk of an interrupted sweep was finished ({parts.dir} is not there): "
                  "solving every chunk", file=sys.stderr)
        parts.dir.mkdir()  # its parent exists: checked with the output
        parts.write_manifest()
        return parts
    clean_stale(parts.dir, "manifest.json")
    for name in parts.chunk_files():
        clean_stale(parts.dir, name)
    try:
        have = parts.read_manifest()
    except ValueError:
        have, why = None, f"{parts.manifest} is unreadable"
    else:
        why = f"{parts.manifest} is missing"
    if have is None:
        files = [n for n in parts.chunk_files() if not n.endswith(".tmp")]
        if files:
            print(f"warning: {table}: {why}, so its {len(files)} chunk files cannot be checked against this sweep: "
                  "solving every chunk again", file=sys.stderr)
        shutil.rmtree(parts.dir)
        parts.dir.mkdir()
        parts.write_manifest()
        return parts
    if not given_chunk and isinstance(have.get("chunk"), int) and have["chunk"] >= 1:
        want["chunk"] = have["chunk"]  # the interrupted run's chunking (it may have been chosen otherwise)
    diff = differences(have, want, model_path, study_path)
    if diff:
        raise ModelError(f"{table}: --resume: the interrupted sweep was run on other inputs: " + "; ".join(diff)
                         + f" (run without --resume after removing {parts.dir}, or restore them)")
    parts.done = {k: v for k, v in have.get("done", {}).items() if isinstance(v, dict)}
    parts.write_manifest()  # the engine of this run, and the chunks that fail their check dropped as found
    return parts


def assemble_table(parts: Path, nchunks: int, output: str, inputs: Sequence[str] = ()) -> None:
    """Join the chunk files, in order, into ``output`` (.parquet or .csv), streaming one chunk
    at a time, through ``files.open_output`` (a temporary file renamed at the end; a FIFO
    written into)."""
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    with open_output(output, inputs) as fh:
        writer = None
        try:
            for i in range(nchunks):
                t = pq.read_table(parts / f"{_stem(i)}.parquet")
                if writer is None:
                    if Path(output).suffix.lower() == ".parquet":
                        writer = pq.ParquetWriter(fh, t.schema)
                    else:
                        writer = pacsv.CSVWriter(fh, t.schema, write_options=pacsv.WriteOptions(quoting_header="none"))
                writer.write_table(t)
            if writer is not None:
                w, writer = writer, None
                w.close()
        except OSError as exc:  # a full disk, a closed FIFO: name the user's table, not a library's stream
            raise OSError(exc.errno, exc.strerror or str(exc).split(". Detail")[0], output) from None
        finally:
            if writer is not None:
                try:
                    writer.close()
                except OSError:
                    pass


def cmd_sweep(args) -> int:
    """``pms sweep``; returns the exit status."""
    from pms_analytic.model.design import unused
    from pms_analytic.model.model import connections
    from pms_analytic.model.reader import read_model
    from pms_analytic.model.study import read_study

    from pms.cli.arguments import options_from

    model = read_model(args.model)
    study = read_study(args.study, model)
    options = options_from(args)
    inputs = model_inputs(args.model, args.study)
    conns = connections(model, options.strut, options.rotational_set)
    idle = unused(study.parameters, conns, [s.name for s in model.struts])
    if idle:
        p = idle[0]
        raise ModelError(f"{args.study}: parameter '{p.name}' target: {p.target!r}: the {options.strut} strut model "
                         f"has no mount {p.mount!r} (a strut's mounts are <strut>/mount1 and /mount2 in the generic "
                         "model, <strut>/simplified in the simplified one)")
    out_path = args.output
    if out_path is not None:
        if Path(out_path).suffix.lower() not in (".csv", ".parquet"):
            raise ModelError(f"-o {out_path}: the table is written as .csv or .parquet (by the file's extension)")
        check_output(out_path, inputs)
    if args.figure:
        check_output(args.figure, inputs + ([out_path] if out_path else []))
    if args.resume and out_path is None:
        raise ModelError("--resume needs -o TABLE (the table the interrupted sweep was writing)")
    if args.scheduler is not None and address_problem(args.scheduler):
        raise ModelError(address_problem(args.scheduler))
    D, K = design_count(study), len(model.load_cases)
    reqs = tuple(model.requirements) + tuple(study.requirements)
    with_modes = study.needs_modes or any(r.per_mode for r in reqs)
    if with_modes and model.powertrain.inertia is None:
        raise ModelError(f"{args.study}: outputs.modes: the modes need powertrain.inertia, which {args.model} does not give")
    _work_limits(study, D, K, options, with_modes, args.max_designs)
    given = args.chunk or study.chunk
    C = chunk_size(D, K, options, with_modes, given)
    lock = TableLock(out_path).acquire() if out_path is not None else None
    try:
        parts = None
        if out_path is not None:
            clean_stale(os.path.dirname(os.path.realpath(out_path)) or ".", os.path.basename(os.path.realpath(out_path)))
            want = fingerprint(args.model, args.study, inputs, options, D, C)
            parts = open_parts(out_path, want, args.resume, bool(given), args.model, args.study)
            C = want["chunk"]  # an interrupted run's, when it chose another
        return _run(args, model, study, options, len(conns), reqs, with_modes, D, C, parts, inputs)
    finally:
        if lock is not None:
            lock.release()


def _run(args, model, study, options, mounts: int, reqs, with_modes: bool, D: int, C: int, parts: Parts | None,
         inputs: list[str]) -> int:
    """Solve the chunks not done (``parts``: those on disk), write the table, print the
    summary; returns the exit status."""
    from pms.studies.sweep import DESIGN_METRICS, ChunkJob, run_chunk

    K, source = len(model.load_cases), Designs(study)
    nchunks = max(1, math.ceil(D / C)) if D else 0
    labels = [r.label for r in reqs]
    summary = Summary(list(DESIGN_METRICS) + [f"{lab} ({r.unit})" for lab, r in zip(labels, reqs)], labels,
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
    if args.limit is not None:
        todo = [i for i in todo if i * C < args.limit]
    workers = args.workers or default_workers()
    if args.workers is None and sum(min(C, D - i * C) for i in todo) * design_seconds(K, options, with_modes) \
            < IN_PROCESS_SECONDS:
        workers = 1  # by default a small sweep runs here: workers would cost more to start than they save
    workers = min(workers, max(1, len(todo)))

    def jobs() -> Iterator:
        for i in todo:  # each chunk's designs drawn when it is submitted: never all at once
            start = i * C
            yield ChunkJob(i, model, options, study.parameters, source.block(start, start + C), start, with_modes, reqs)

    progress = _progress(sum(min(C, D - i * C) for i in todo))
    stopped = None
    if workers > 1 and args.scheduler is None and todo:  # compiled here once, loaded from the cache by the workers
        from pms_analytic.statics.batch import warm_up

        warm_up(model, options, study.parameters, source.block(0, 1))
    try:
        for _, out in run_jobs(run_chunk, jobs(), workers, args.scheduler):
            start = out.index * C
            if parts is not None:
                parts.save(out)
            summary.add(start, source.block(start, start + C), np.hstack([out.metrics, out.required]), out.satisfied,
                        out.design_pass, out.converged, out.rows_not_converged)
            done.add(out.index)
            progress.update(len(out.converged))
    except KeyboardInterrupt:
        progress.close()
        where = f"; the finished chunks are in {parts.dir}: continue with --resume" if parts is not None else ""
        print(f"error: interrupted after {len(done)} of {nchunks} chunks{where}", file=sys.stderr)
        return EXIT_INTERRUPTED
    except WorkerFault as exc:
        stopped = str(exc)
    progress.close()
    if stopped is not None:
        where = (f"; the {len(done)} finished chunks of {nchunks} are in {parts.dir}: continue with --resume"
                 if parts is not None else f" after {len(done)} of {nchunks} chunks")
        print(f"error: {stopped}{where}", file=sys.stderr)
        return EXIT_UNFINISHED
    text = summary_text(summary, study, options, D, K, study.names)
    finished = len(done) == nchunks
    if parts is not None and finished:
        assemble_table(parts.dir, nchunks, args.output, inputs)
        shutil.rmtree(parts.dir)
        text += f"\nTable: {args.output} ({D * K * mounts} rows)\n"
    elif not finished:
        text += (f"\nNot finished: {len(done)} of {nchunks} chunks ({summary.designs} of {D} designs) solved "
                 f"(--limit {args.limit}); " +
                 (f"no table is written until every chunk is: continue with --resume -o {args.output}\n"
                  if parts is not None else "without -o nothing is kept\n"))
    if args.figure:
        from pms.plots import sweep_figure

        sv = np.concatenate(summary.sample_values) if summary.sample_values else np.zeros((0, len(study.parameters)))
        sm = np.concatenate(summary.sample_metrics) if summary.sample_metrics else np.zeros((0, len(summary.metric_names)))
        emit(sweep_figure(study.names, sv, summary.metric_names, sm, f"{model.name}: {D} designs ({study.method})"),
             args.figure, inputs)
    sys.stdout.write(text)
    if not finished:
        print(f"error: not finished: {len(done)} of {nchunks} chunks solved (--limit {args.limit}); no table was "
              "written" + (f": continue with --resume -o {args.output}" if parts is not None else ""), file=sys.stderr)
        return EXIT_UNFINISHED
    if summary.rows_not_converged:
        return EXIT_NOT_CONVERGED
    if reqs and summary.passed < summary.designs:
        return EXIT_REQUIREMENT
    return EXIT_OK


def _progress(total: int):
    from tqdm import tqdm

    return tqdm(total=total, unit="design", file=sys.stderr, disable=not sys.stderr.isatty(), leave=False)
