"""Writing output files: whole or not at all, and without clobbering what the path names.

``write_output`` is what the commands use for ``-o``: ``-`` is standard output; a regular
file (or a new one) is replaced atomically (temporary file + rename, keeping the old file's
mode and, when allowed, its owner); a symlink is followed and its target treated the same
way (the link stays a link); anything else (a FIFO, a device) is opened and written into, as
a shell's ``>`` would.  A path that is one of the command's inputs is refused.  Every error
names the user's path, never the temporary file.
"""

from __future__ import annotations

import errno
import os
import stat
import sys
import tempfile
from pathlib import Path
from typing import Sequence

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
    real = os.path.realpath(user)
    try:
        old = os.stat(real)
    except FileNotFoundError:
        old = None
    except OSError as exc:
        raise _named(exc, user) from None
    if old is not None and not os.access(real, os.W_OK):  # as '>' would refuse it
        raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), user)
    target_dir, name = os.path.split(real)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{name}.", suffix=".tmp", dir=target_dir or ".")
    except OSError as exc:
        raise _named(exc, user) from None
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data.encode("utf-8") if isinstance(data, str) else data)
            fh.flush()
            if old is None:
                os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the usual mode
            else:
                _copy_owner(tmp, old)  # before the mode: chown may clear the set-id bits
                os.chmod(tmp, stat.S_IMODE(old.st_mode))
            os.fsync(fh.fileno())
        os.replace(tmp, real)
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        if isinstance(exc, OSError):
            raise _named(exc, user) from None
        raise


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
