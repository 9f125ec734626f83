"""Writing output files: whole or not at all, and without clobbering what the path names.

``write_output`` is what the commands use for ``-o``: ``-`` is standard output; a regular
file (or a new one) is replaced atomically (temporary file + rename, keeping the old file's
mode and, when allowed, its owner); a symlink is followed and its target treated the same
way (the link stays a link); anything else (a FIFO, a device) is opened and written into, as
a shell's ``>`` would.  A path that is one of the command's inputs is refused: every command
passes what it read (``model_inputs``: the model and every file it names, its CSV curves
included; the study).  Every error names the user's path, never the temporary file.
``check_output`` makes the same checks before any work is done; ``open_output`` is the
streaming form (a table written chunk by chunk); ``link_output`` puts a file already written
and synced at an output by a hard link (a sweep's one-chunk table).  A temporary file is
named ``.NAME.<pid>.<random>.tmp`` beside its target; one left by a killed process (its pid gone)
is removed by the next write to that target.
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
import stat
import sys
import tempfile
from pathlib import Path
from typing import BinaryIO
from collections.abc import Iterator, Sequence

#: what ``write_output`` takes for standard output
STDOUT = "-"


class OutputError(OSError):
    """An output path that must not be written, e.g. one of the command's input files.

    An ``OSError`` (with ``filename`` the user's path and ``strerror`` the reason), so that
    whatever reports an ``OSError`` as ``path: reason`` reports this one the same way."""

    def __str__(self) -> str:
        return f"{self.filename}: {self.strerror}"


def write_output(path: str | Path, data: str | bytes, *, inputs: Sequence[str | Path] = ()) -> None:
    """Write ``data`` (text is written as UTF-8) to the output ``path`` the user named.

    ``"-"`` writes to standard output.  A regular file, or a path that does not exist yet, is
    written atomically (see ``atomic_write``); a symlink is followed and its target written by
    the same rule; a FIFO or a device is opened and written into.  Raises ``OutputError`` when
    ``path`` is (or links to) one of ``inputs``, and an ``OSError`` whose ``filename`` is
    ``path`` when the write fails."""
    if isinstance(path, str) and path == STDOUT:
        _write_stdout(data)
        return
    user = os.fspath(path)
    if user == "":
        raise OutputError(errno.ENOENT, "empty output file name", "''")
    _refuse_inputs(user, inputs)
    try:
        st = os.stat(user)  # follows symlinks: what the data would land in
    except FileNotFoundError:
        st = None  # a new file (or a symlink to a file not there yet)
    except OSError as exc:
        raise _named(exc, user) from None
    if st is None or stat.S_ISREG(st.st_mode):
        atomic_write(user, data)
    elif stat.S_ISDIR(st.st_mode):
        raise IsADirectoryError(errno.EISDIR, os.strerror(errno.EISDIR), user)
    else:
        _write_into(user, data)


def model_inputs(model: str | Path, *others: str | Path) -> list[str]:
    """The files a command reads: the model file, every file it names (a curve's or a
    dynamic stiffness's ``file``, relative to the model's directory as the reader takes
    it), and ``others`` (a study file).  Called after the model was read, so a model that
    cannot be read again simply names itself."""
    import tomllib

    path = Path(model)
    out = [os.fspath(model)]
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError, RecursionError):
        data = {}
    stack: list = [data]
    while stack:
        node = stack.pop()
        if isinstance(node, dict):
            name = node.get("file")
            if isinstance(name, str) and name:
                ref = Path(name).expanduser()
                out.append(os.fspath(ref if ref.is_absolute() else path.parent / ref))
            stack.extend(v for v in node.values() if isinstance(v, (dict, list)))
        elif isinstance(node, list):
            stack.extend(v for v in node if isinstance(v, (dict, list)))
    return out + [os.fspath(o) for o in others]


def check_output(path: str | Path, inputs: Sequence[str | Path] = ()) -> None:
    """Raise what ``write_output`` would raise for ``path``, before any work is done: an
    empty name, one of ``inputs``, a directory, a symlink or path whose directory does not
    exist (or is no directory, or is not writable).  Standard output passes."""
    if isinstance(path, str) and path == STDOUT:
        return
    user = os.fspath(path)
    if user == "":
        raise OutputError(errno.ENOENT, "empty output file name", "''")
    _refuse_inputs(user, inputs)
    try:
        st = os.stat(user)
    except FileNotFoundError:
        st = None
    except OSError as exc:
        raise _named(exc, user) from None
    if st is not None and stat.S_ISDIR(st.st_mode):
        raise IsADirectoryError(errno.EISDIR, os.strerror(errno.EISDIR), user)
    if st is not None and not stat.S_ISREG(st.st_mode):
        return  # a FIFO, a device: written into
    folder = os.path.dirname(os.path.realpath(user)) or "."
    if not os.path.isdir(folder):
        what = "its directory does not exist" if not os.path.exists(folder) else "its directory is not a directory"
        if os.path.islink(user):
            what = f"it is a symlink to {os.readlink(user)}, and {what}"
        raise OutputError(errno.ENOENT, f"{what} ({folder}); pms does not create directories", user)
    if not os.access(folder, os.W_OK | os.X_OK) or (st is not None and not os.access(user, os.W_OK)):
        raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), user)


def emit(data: str | bytes, output: str | None, inputs: Sequence[str | Path] = ()) -> None:
    """A command's output: to ``-o output``, or standard output when it is None or ``-``;
    refuses an output that is one of ``inputs`` (the files the command read)."""
    write_output(STDOUT if output is None else output, data, inputs=inputs)


def atomic_write(path: str | Path, data: str | bytes) -> None:
    """Write ``data`` to the regular file ``path`` so that an interrupted run leaves either
    the old file or the new one, never half of one, and no temporary file.

    A symlink is followed: its target is replaced and the link stays a link.  An existing
    file keeps its mode and, when the process may set it, its owner and group; a new file
    gets ``0666 & ~umask``.  An ``OSError`` names ``path``, not the temporary file."""
    user = os.fspath(path)
    with _atomic(user) as fh:
        try:
            fh.write(data.encode("utf-8") if isinstance(data, str) else data)
        except OSError as exc:
            raise _named(exc, user) from None


@contextlib.contextmanager
def open_output(path: str | Path, inputs: Sequence[str | Path] = ()) -> Iterator[BinaryIO]:
    """A binary stream onto the output ``path``, by the rules of ``write_output``: ``-`` is
    standard output; a regular or new file is written to a temporary file that replaces it
    when the block ends without an error (removed otherwise); a FIFO or a device is opened
    and written into.  Errors name ``path``."""
    if isinstance(path, str) and path == STDOUT:
        sys.stdout.flush()
        yield sys.stdout.buffer
        sys.stdout.buffer.flush()
        return
    user = os.fspath(path)
    check_output(user, inputs)
    try:
        st = os.stat(user)
    except FileNotFoundError:
        st = None
    if st is None or stat.S_ISREG(st.st_mode):
        with _atomic(user) as fh:
            yield fh
        return
    try:
        fh = open(user, "wb", buffering=1 << 20)  # no O_CREAT needed: a FIFO or device exists
    except OSError as exc:
        raise _named(exc, user) from None
    try:
        yield fh
    finally:
        try:
            fh.close()
        except OSError as exc:
            raise _named(exc, user) from None


@contextlib.contextmanager
def _atomic(user: str) -> Iterator[BinaryIO]:
    """The temporary file of an atomic write of ``user`` (see ``atomic_write``)."""
    real, old = _destination(user)
    target_dir, name = os.path.split(real)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{name}.{os.getpid()}.", suffix=".tmp", dir=target_dir or ".")
    except OSError as exc:
        raise _named(exc, user) from None
    with _dropped_on_failure(tmp, user):
        with os.fdopen(fd, "wb") as fh:
            yield fh
            fh.flush()
            _take_mode(tmp, old)
            os.fsync(fh.fileno())
        os.replace(tmp, real)


def link_output(source: str | Path, path: str | Path, inputs: Sequence[str | Path] = ()) -> bool:
    """Put the regular file ``source`` at the output ``path`` as ``atomic_write`` would put
    its bytes there, by a hard link instead of a copy (the bytes were written, and synced to
    the disk, once already); ``source`` is left in place.  False, with nothing changed, where
    a link cannot do it (``path`` is standard output, a FIFO or a device, or on another file
    system than ``source``): the caller then copies."""
    if isinstance(path, str) and path == STDOUT:
        return False
    user = os.fspath(path)
    check_output(user, inputs)
    real, old = _destination(user)
    if old is not None and not stat.S_ISREG(old.st_mode):
        return False
    target_dir, name = os.path.split(real)
    tmp = os.path.join(target_dir or ".", f".{name}.{os.getpid()}.{os.urandom(4).hex()}.tmp")
    try:
        os.link(source, tmp)
    except OSError:
        return False
    with _dropped_on_failure(tmp, user):
        _take_mode(tmp, old)
        os.replace(tmp, real)
    return True


def _destination(user: str) -> tuple[str, os.stat_result | None]:
    """(the real path a write of ``user`` replaces, its ``os.stat`` or None when it does not
    exist), the stale temporary files beside it removed; refuses, as '>' would, a file the
    process may not write."""
    real = os.path.realpath(user)
    try:
        old: os.stat_result | None = os.stat(real)
    except FileNotFoundError:
        old = None
    except OSError as exc:
        raise _named(exc, user) from None
    if old is not None and not os.access(real, os.W_OK):
        raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), user)
    target_dir, name = os.path.split(real)
    clean_stale(target_dir or ".", name)
    return real, old


@contextlib.contextmanager
def _dropped_on_failure(tmp: str, user: str) -> Iterator[None]:
    """Remove the temporary file ``tmp`` when the block fails (an ``OSError`` then names
    ``user``, not the temporary file)."""
    try:
        yield
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        if isinstance(exc, OSError):
            raise _named(exc, user) from None
        raise


def _take_mode(tmp: str, old: os.stat_result | None) -> None:
    """Give the temporary file ``tmp`` the mode (and, as far as permitted, the owner) of the
    file it replaces, ``old``, or for a new file the usual ``0666 & ~umask``."""
    if old is None:
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600
    else:
        _copy_owner(tmp, old)  # before the mode: chown may clear the set-id bits
        os.chmod(tmp, stat.S_IMODE(old.st_mode))


def clean_stale(folder: str | Path, name: str) -> list[str]:
    """Remove the temporary files of ``name`` in ``folder`` (``.NAME.<pid>.*.tmp``) that a
    process no longer alive left behind; returns their names."""
    # this module's names, and the `.NAME.tmp<pid>` of earlier versions of pms sweep
    pattern = re.compile(rf"^\.{re.escape(name)}\.(?:(\d+)\.[^.]+\.tmp|tmp(\d+))$")
    removed: list[str] = []
    try:
        entries = os.listdir(folder)
    except OSError:
        return removed
    for entry in entries:
        m = pattern.match(entry)
        if m and not pid_alive(int(m.group(1) or m.group(2))):
            try:
                os.unlink(os.path.join(folder, entry))
                removed.append(entry)
            except OSError:
                pass
    return removed


def pid_alive(pid: int) -> bool:
    """A process ``pid`` exists (on this machine)."""
    if pid <= 0:
        return False
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    except OverflowError:
        return False
    return True


def _refuse_inputs(user: str, inputs: Sequence[str | Path]) -> None:
    """Raise ``OutputError`` when the output ``user`` is the same file as one of ``inputs``
    (same device and inode: through symlinks, hard links and any spelling of the path)."""
    try:
        out = os.stat(user)
    except OSError:
        return  # nothing there (or unreadable): it cannot be an input that was read
    for inp in inputs:
        try:
            same = os.path.samestat(out, os.stat(inp))
        except OSError:
            continue
        if same:
            what = "is the input file" if os.fspath(inp) == user else f"is the input file {os.fspath(inp)}"
            raise OutputError(errno.EEXIST, f"{what}; refusing to overwrite it (choose another output file)",
                              user)


def _write_into(user: str, data: str | bytes) -> None:
    """Open ``user`` (a FIFO, a device) for writing, write all of ``data``, close it."""
    buf = memoryview(data.encode("utf-8") if isinstance(data, str) else data)
    try:
        # no O_CREAT: the object exists and is no regular file (a FIFO, a device)
        fd = os.open(user, os.O_WRONLY | getattr(os, "O_NOCTTY", 0))
    except OSError as exc:
        raise _named(exc, user) from None
    try:
        while buf:
            buf = buf[os.write(fd, buf):]
    except OSError as exc:
        os.close(fd)
        raise _named(exc, user) from None
    try:
        os.close(fd)
    except OSError as exc:
        raise _named(exc, user) from None


def _write_stdout(data: str | bytes) -> None:
    """Write ``data`` to standard output; a failure is an ``OSError`` naming standard output."""
    try:
        if isinstance(data, str):
            sys.stdout.write(data)
            sys.stdout.flush()
        else:
            sys.stdout.flush()
            sys.stdout.buffer.write(data)
            sys.stdout.buffer.flush()
    except OSError as exc:
        _discard_stdout()
        raise _named(exc, "standard output") from None


def _discard_stdout() -> None:
    """Point standard output at the null device, so that the data still buffered is not
    written (and fails again) when the interpreter exits."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):
        pass  # not a real file descriptor (e.g. captured): nothing is flushed at exit


def _named(exc: OSError, user: str) -> OSError:
    """The same error (same class, errno and message) naming the user's path."""
    if isinstance(exc, OutputError):
        return exc
    return OSError(exc.errno, exc.strerror or str(exc), user)


def _copy_owner(path: str, old: os.stat_result) -> None:
    """Give the file ``path`` the owner and group of ``old`` as far as permitted."""
    if not hasattr(os, "chown"):
        return
    now = os.stat(path)
    if (now.st_uid, now.st_gid) == (old.st_uid, old.st_gid):
        return
    try:
        os.chown(path, old.st_uid, old.st_gid)
    except PermissionError:
        try:
            os.chown(path, -1, old.st_gid)  # a member of the group may still set it
        except PermissionError:
            pass


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
