"""A sweep's table on disk while it is being written: ``TABLE.parts/`` (the finished chunks
and their manifest), ``TABLE.lock`` (one writer at a time), the fingerprint a resumed sweep
must share with the interrupted one, and the final join of the chunks into TABLE.

Each finished chunk is written at once to ``TABLE.parts/`` (atomically) and entered, with
its checksums, in ``TABLE.parts/manifest.json``; when every chunk is there they are joined
into TABLE in design order and the folder is removed.  A resume checks the inputs against
the manifest (naming what changed), verifies every chunk's checksum (solving again, and
saying so, what fails) and solves only the others.
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import json
import os
import shutil
import stat
import sys
from pathlib import Path
from typing import Any
from collections.abc import Iterable, Sequence

import numpy as np

from pms_analytic.model.model import ModelError
from pms_analytic.model.options import Options

from pms.files import atomic_write, clean_stale, link_output, open_output, pid_alive

__all__ = ["PARTS_FORMAT", "FREE_OPTIONS", "TableLock", "Parts", "fingerprint", "differences", "open_parts",
           "assemble_table", "TableJoin", "streamed"]

PARTS_FORMAT = "pms-sweep-parts 2"

def _sha_file(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()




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


def fingerprint(model_path: str, study_path: str, inputs: Sequence[str], options: Options, D: int, C: int) -> dict:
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


def streamed(output: str) -> bool:
    """The table ``output`` can be joined while the sweep runs (``TableJoin``): a regular file
    or a new one, written to a temporary file renamed at the end; a FIFO or a device is
    written into only once every chunk is there (``assemble_table``)."""
    try:
        return stat.S_ISREG(os.stat(output).st_mode)
    except FileNotFoundError:
        return True
    except OSError:
        return False


class TableJoin:
    """The join of the chunk files of ``parts`` (a folder) into ``output`` (.parquet or .csv),
    in design order, one chunk at a time through ``files.open_output`` (a temporary file
    renamed by ``finish``; a FIFO written into).

    ``add(done)`` appends every chunk that is next in order and in ``done`` (chunks finish in
    any order), so a sweep can join its chunks while the others are being solved instead of
    after the last one; ``abort`` drops what was written (the temporary file is removed; the
    chunk files stay for a resume)."""

    def __init__(self, parts: Path, nchunks: int, output: str, inputs: Sequence[str] = ()):
        self.parts, self.nchunks, self.output = parts, nchunks, output
        self.parquet = Path(output).suffix.lower() == ".parquet"
        self.next = 0  #: the first chunk not yet written
        self._writer: Any = None
        self._stack = contextlib.ExitStack()
        self._fh = self._stack.enter_context(open_output(output, inputs))

    def _named(self, exc: OSError) -> OSError:
        """A full disk, a closed FIFO: the error names the user's table, not a library's stream."""
        return OSError(exc.errno, exc.strerror or str(exc).split(". Detail")[0], self.output)

    def add(self, done: Iterable[int]) -> None:
        """Write the chunks in ``done`` that follow the last one written, in order."""
        import pyarrow.csv as pacsv
        import pyarrow.parquet as pq

        from pms.studies.sweep import parquet_options

        done = set(done)
        try:
            while self.next < self.nchunks and self.next in done:
                t = pq.read_table(self.parts / f"{_stem(self.next)}.parquet")
                if self._writer is None:
                    if self.parquet:
                        self._writer = pq.ParquetWriter(self._fh, t.schema, **parquet_options(t.schema))
                    else:
                        self._writer = pacsv.CSVWriter(self._fh, t.schema,
                                                       write_options=pacsv.WriteOptions(quoting_header="none"))
                self._writer.write_table(t)
                self.next += 1
        except OSError as exc:
            raise self._named(exc) from None

    def finish(self) -> None:
        """Close the table (every chunk written) and put it in place."""
        assert self.next == self.nchunks, "every chunk is written before the table is closed"
        try:
            if self._writer is not None:
                w, self._writer = self._writer, None
                w.close()
        except OSError as exc:
            self.abort()
            raise self._named(exc) from None
        self._stack.close()

    def abort(self) -> None:
        """Stop writing and remove the temporary file (nothing is raised)."""
        if self._writer is not None:
            try:
                self._writer.close()
            except OSError:
                pass
            self._writer = None
        stop = _JoinAborted()
        try:
            self._stack.__exit__(_JoinAborted, stop, None)
        except (_JoinAborted, OSError):
            pass


class _JoinAborted(Exception):
    """Thrown into the output's context to make it drop the temporary file."""


def assemble_table(parts: Path, nchunks: int, output: str, inputs: Sequence[str] = ()) -> None:
    """Join the chunk files, in order, into ``output`` (.parquet or .csv), streaming one chunk
    at a time (``TableJoin``); a Parquet table of one chunk is that chunk's file, linked
    (``files.link_output``: no copy, no second sync of the same bytes) or, where a link cannot
    be made, copied."""
    if Path(output).suffix.lower() == ".parquet" and nchunks == 1:  # not decoded and encoded again
        if link_output(parts / f"{_stem(0)}.parquet", output, inputs):
            return
        try:
            with open_output(output, inputs) as fh, open(parts / f"{_stem(0)}.parquet", "rb") as src:
                shutil.copyfileobj(src, fh, 1 << 20)
        except OSError as exc:
            raise OSError(exc.errno, exc.strerror or str(exc).split(". Detail")[0], output) from None
        return
    join = TableJoin(parts, nchunks, output, inputs)
    try:
        join.add(range(nchunks))
    except BaseException:
        join.abort()
        raise
    join.finish()
