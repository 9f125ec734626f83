"""Outputs are written whole or not at all: an interrupted write leaves the old file (or no
file) and no temporary behind."""

import os

import pytest

from pms import files
from pms.cli.main import main

from .conftest import PAPER_MODEL, run_pms


def test_interrupted_write_keeps_the_old_file(tmp_path, monkeypatch):
    target = tmp_path / "report.md"
    target.write_text("old")

    def interrupted(src, dst):
        raise KeyboardInterrupt  # as if the run was stopped between write and rename

    monkeypatch.setattr(files.os, "replace", interrupted)
    with pytest.raises(KeyboardInterrupt):
        files.atomic_write(target, "new " * 100000)
    assert target.read_text() == "old"
    assert os.listdir(tmp_path) == ["report.md"]


def test_failure_while_writing_leaves_nothing(tmp_path):

    target = tmp_path / "out.csv"
    with pytest.raises(TypeError):
        files.atomic_write(target, 12345)  # not text or bytes: fails inside the write
    assert os.listdir(tmp_path) == []


def test_written_file_has_the_usual_mode(tmp_path):
    target = tmp_path / "m.xml"
    files.atomic_write(target, b"<mujoco/>")
    assert target.read_bytes() == b"<mujoco/>"
    assert (target.stat().st_mode & 0o777) == (0o666 & ~files._umask())


def test_cli_writes_no_file_for_a_bad_model(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[powertrain]\nmass = -1\ncg = [0, 0, 0]\n")
    out = tmp_path / "result.json"
    assert main(["solve", str(bad), "--format", "json", "-o", str(out)]) == 2
    assert not out.exists()
    assert main(["mjcf", str(bad), "-o", str(tmp_path / "m.xml")]) == 2
    assert not (tmp_path / "m.xml").exists()


def test_cli_output_file_is_complete(tmp_path):
    out = tmp_path / "result.csv"
    assert main(["solve", str(PAPER_MODEL), "--format", "csv", "-o", str(out)]) == 0
    lines = out.read_text().splitlines()
    assert len(lines) == 1 + 6 * 4 and lines[0].startswith("case,converged")


# ---- `-o` does not clobber what it names: each case runs `pms` as a user would ----------

import errno  # noqa: E402
import shutil  # noqa: E402
import stat  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import threading  # noqa: E402

#: runs pms with os.write failing with ENOSPC on every file it opens (as /dev/full would);
#: standard output and standard error still work
DISK_FULL = """
import errno, os, sys
real_write = os.write
def full(fd, data):
    if fd > 2:
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
    return real_write(fd, data)
os.write = full
from pms.cli.main import main
sys.exit(main(sys.argv[1:]))
"""

#: runs pms with fsync failing with ENOSPC (a full disk noticed when the data is flushed)
FSYNC_FULL = """
import errno, os, sys
def full(fd):
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
os.fsync = full
from pms.cli.main import main
sys.exit(main(sys.argv[1:]))
"""


def _pms(cwd, *args, stdout=subprocess.PIPE, script=None):
    """Run ``pms ARGS`` in ``cwd``: in the test process (``run_pms`` of tests/conftest.py), or,
    given another standard output or a ``script`` that patches the os first, as
    ``python -m pms.cli.main ARGS`` (or ``python -c SCRIPT ARGS``) in a subprocess."""
    if stdout is subprocess.PIPE and script is None:
        return run_pms(*args, cwd=cwd)
    head = [sys.executable, "-c", script] if script else [sys.executable, "-m", "pms.cli.main"]
    return subprocess.run([*head, *map(str, args)], cwd=cwd, stdout=stdout, stderr=subprocess.PIPE,
                          text=True, timeout=120)


@pytest.fixture
def model(tmp_path):
    """A copy of the paper's model in tmp_path, as ``m.toml``."""
    m = tmp_path / "m.toml"
    shutil.copyfile(PAPER_MODEL, m)
    return m


@pytest.fixture
def expected(model):
    """What ``pms solve m.toml`` prints to standard output."""
    run = _pms(model.parent, "solve", model.name)
    assert run.returncode == 0 and run.stderr == ""
    assert run.stdout.startswith("Model: ")
    return run.stdout


def _ok(run):
    assert "Traceback" not in run.stderr
    assert run.returncode == 0, run.stderr
    assert run.stderr == ""


def _one_line_error(run):
    assert "Traceback" not in run.stderr
    assert run.returncode == 2
    assert run.stderr.count("\n") == 1 and run.stderr.startswith("error: ")
    assert ".tmp" not in run.stderr  # never the internal temporary file
    return run.stderr.rstrip("\n")


def _no_temporaries(*dirs):
    for d in dirs:
        assert not [n for n in os.listdir(d) if n.endswith(".tmp")], os.listdir(d)


def test_symlink_to_a_regular_file_is_kept_and_its_target_written(tmp_path, model, expected):
    (tmp_path / "results").mkdir()
    (tmp_path / "links").mkdir()
    target = tmp_path / "results" / "out.txt"
    target.write_text("old contents\n")
    link = tmp_path / "links" / "out.txt"
    link.symlink_to("../results/out.txt")  # relative, from another folder
    chain = tmp_path / "latest"
    chain.symlink_to("links/out.txt")  # a link to the link
    for name in (link, chain):
        target.write_text("old contents\n")
        run = _pms(tmp_path, "solve", model.name, "-o", name)
        _ok(run)
        assert run.stdout == ""
        assert target.read_text() == expected
        assert link.is_symlink() and os.readlink(link) == "../results/out.txt"
        assert chain.is_symlink() and os.readlink(chain) == "links/out.txt"
        _no_temporaries(tmp_path, tmp_path / "results", tmp_path / "links")


def test_dangling_symlink_creates_its_target(tmp_path, model, expected):
    link = tmp_path / "out.txt"
    link.symlink_to("new.txt")
    run = _pms(tmp_path, "solve", model.name, "-o", link.name)
    _ok(run)
    assert link.is_symlink() and os.readlink(link) == "new.txt"
    assert (tmp_path / "new.txt").read_text() == expected


def _reader(path, into):
    """Start a thread that reads the FIFO ``path`` to its end into ``into``."""
    def read():
        with open(path, "rb") as fh:
            into.append(fh.read())
    t = threading.Thread(target=read, daemon=True)
    t.start()
    return t


@pytest.mark.parametrize("via_link", [False, True], ids=["fifo", "symlink-to-fifo"])
def test_fifo_reader_gets_the_whole_output(tmp_path, model, expected, via_link):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    name = fifo.name
    if via_link:
        (tmp_path / "link").symlink_to("pipe")
        name = "link"
    got = []
    reader = _reader(fifo, got)
    run = _pms(tmp_path, "solve", model.name, "-o", name)
    _ok(run)
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)  # still a FIFO, not replaced by a file
    reader.join(30)
    assert not reader.is_alive()
    assert got == [expected.encode()]
    assert sorted(os.listdir(tmp_path)) == sorted(["m.toml", "pipe"] + (["link"] if via_link else []))


def test_existing_mode_is_kept(tmp_path, model, expected):
    out = tmp_path / "secret.json"
    out.write_text("{}")
    out.chmod(0o600)
    run = _pms(tmp_path, "solve", model.name, "--format", "json", "-o", out.name)
    _ok(run)
    assert stat.S_IMODE(out.stat().st_mode) == 0o600
    assert out.read_text().lstrip().startswith("{") and len(out.read_text()) > 100
    out.chmod(0o640)
    _ok(_pms(tmp_path, "solve", model.name, "-o", out.name))
    assert stat.S_IMODE(out.stat().st_mode) == 0o640
    assert out.read_text() == expected


def test_new_file_gets_the_usual_mode(tmp_path, model, expected):
    out = tmp_path / "new.txt"
    _ok(_pms(tmp_path, "solve", model.name, "-o", out.name))
    assert stat.S_IMODE(out.stat().st_mode) == 0o666 & ~files._umask()
    assert out.read_text() == expected


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() != 0, reason="setting an owner needs root")
def test_existing_owner_is_kept_as_root(tmp_path, model, expected):
    out = tmp_path / "theirs.txt"
    out.write_text("old")
    os.chown(out, 12345, 23456)
    _ok(_pms(tmp_path, "solve", model.name, "-o", out.name))
    st = out.stat()
    assert (st.st_uid, st.st_gid) == (12345, 23456)
    assert out.read_text() == expected


@pytest.mark.parametrize("spelling", ["m.toml", "./m.toml", "ABS", "../here/m.toml", "link", "hard"])
def test_output_naming_the_model_is_refused(tmp_path, spelling):
    here = tmp_path / "here"
    here.mkdir()
    model = here / "m.toml"
    shutil.copyfile(PAPER_MODEL, model)
    before = model.read_bytes()
    (here / "link").symlink_to("m.toml")
    os.link(model, here / "hard")
    out = str(model) if spelling == "ABS" else spelling
    run = _pms(here, "solve", "m.toml", "-o", out)
    line = _one_line_error(run)
    assert line.startswith(f"error: {out}: is the input file") and "refusing to overwrite it" in line
    assert run.stdout == ""
    assert model.read_bytes() == before
    assert (here / "link").is_symlink()
    _no_temporaries(here)


def test_output_naming_the_model_through_the_models_link_is_refused(tmp_path, model):
    (tmp_path / "alias.toml").symlink_to("m.toml")
    before = model.read_bytes()
    run = _pms(tmp_path, "solve", "alias.toml", "-o", "m.toml")
    assert _one_line_error(run) == ("error: m.toml: is the input file alias.toml; "
                                    "refusing to overwrite it (choose another output file)")
    assert model.read_bytes() == before


def test_crosscheck_output_naming_the_model_is_refused(tmp_path, model):
    before = model.read_bytes()
    run = _pms(tmp_path, "crosscheck", model.name, "--case", "typical1", "-o", "./m.toml")
    assert "refusing to overwrite it" in _one_line_error(run)
    assert model.read_bytes() == before


def test_nonexistent_folder_is_named_not_the_temporary(tmp_path, model):
    out = tmp_path / "no" / "such" / "dir" / "x.txt"
    run = _pms(tmp_path, "solve", model.name, "-o", out)
    assert _one_line_error(run) == f"error: {out}: No such file or directory"
    assert not (tmp_path / "no").exists()


def test_directory_as_output_is_refused(tmp_path, model):
    (tmp_path / "d").mkdir()
    run = _pms(tmp_path, "solve", model.name, "-o", "d")
    assert _one_line_error(run) == "error: d: Is a directory"
    assert os.listdir(tmp_path / "d") == []


def test_dash_is_standard_output(tmp_path, model, expected):
    run = _pms(tmp_path, "solve", model.name, "-o", "-")
    _ok(run)
    assert run.stdout == expected
    assert sorted(os.listdir(tmp_path)) == ["m.toml"]  # no file named '-'


def test_closed_standard_output_is_one_line(tmp_path, model):
    r, w = os.pipe()
    os.close(r)  # nobody reads: the write fails with EPIPE
    try:
        run = _pms(tmp_path, "solve", model.name, "-o", "-", stdout=w)
    finally:
        os.close(w)
    assert _one_line_error(run) == "error: standard output: Broken pipe"


def test_full_device_is_one_line_naming_the_path(tmp_path, model):
    fifo = tmp_path / "full"  # stands in for a device: written into, not replaced
    os.mkfifo(fifo)
    got = []
    reader = _reader(fifo, got)
    run = _pms(tmp_path, "solve", model.name, "-o", fifo.name, script=DISK_FULL)
    assert _one_line_error(run) == "error: full: No space left on device"
    assert run.stdout == ""
    reader.join(30)
    assert not reader.is_alive() and got == [b""]
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)


def test_disk_full_on_a_regular_file_keeps_the_old_one(tmp_path, model):
    out = tmp_path / "out.txt"
    out.write_text("old\n")
    run = _pms(tmp_path, "solve", model.name, "-o", out.name, script=FSYNC_FULL)
    assert _one_line_error(run) == "error: out.txt: No space left on device"
    assert out.read_text() == "old\n"
    assert sorted(os.listdir(tmp_path)) == ["m.toml", "out.txt"]


# ---- write_output itself ------------------------------------------------------------

def test_write_output_short_writes_are_completed(tmp_path, monkeypatch):
    fifo = tmp_path / "p"
    os.mkfifo(fifo)
    got = []
    reader = _reader(fifo, got)
    real = os.write
    monkeypatch.setattr(files.os, "write", lambda fd, buf: real(fd, bytes(buf[:7])))  # 7 bytes a call
    files.write_output(fifo, "é" * 1000)
    reader.join(30)
    assert got == [("é" * 1000).encode()]


def test_write_output_enospc_names_the_path(tmp_path, monkeypatch):
    fifo = tmp_path / "p"
    os.mkfifo(fifo)
    reader = _reader(fifo, [])

    def full(fd, buf):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(files.os, "write", full)
    with pytest.raises(OSError) as info:
        files.write_output(str(fifo), b"data")
    assert info.value.errno == errno.ENOSPC and info.value.filename == str(fifo)
    reader.join(30)


def test_write_output_refuses_an_input_with_output_error(tmp_path):
    inp = tmp_path / "in.toml"
    inp.write_text("x")
    with pytest.raises(files.OutputError) as info:
        files.write_output(f"{tmp_path}/./in.toml", "y", inputs=[inp])
    assert isinstance(info.value, OSError)
    assert str(info.value).startswith(f"{tmp_path}/./in.toml: is the input file {inp};")
    assert inp.read_text() == "x"
    files.write_output(tmp_path / "other.txt", "y", inputs=[inp, tmp_path / "missing.toml"])
    assert (tmp_path / "other.txt").read_text() == "y"


def test_link_output_puts_the_file_there_without_a_copy(tmp_path):
    """A sweep's one-chunk table: the chunk's file linked at the output (the same inode, so
    no byte copied and none synced twice), with the usual mode, the source left, no temporary."""
    src = tmp_path / "chunk.parquet"
    files.atomic_write(src, b"PAR1 table bytes")
    out = tmp_path / "table.parquet"
    assert files.link_output(src, out)
    assert out.read_bytes() == b"PAR1 table bytes"
    assert out.stat().st_ino == src.stat().st_ino
    assert (out.stat().st_mode & 0o777) == (0o666 & ~files._umask())
    assert sorted(os.listdir(tmp_path)) == ["chunk.parquet", "table.parquet"]


def test_link_output_keeps_the_mode_of_the_file_it_replaces(tmp_path):
    src = tmp_path / "chunk.parquet"
    files.atomic_write(src, b"new")
    out = tmp_path / "table.parquet"
    out.write_bytes(b"old")
    out.chmod(0o640)
    assert files.link_output(src, out)
    assert out.read_bytes() == b"new" and (out.stat().st_mode & 0o777) == 0o640


def test_link_output_declines_a_fifo_and_standard_output(tmp_path):
    """Where a link cannot stand for the bytes, nothing is changed and the caller copies."""
    src = tmp_path / "chunk.parquet"
    files.atomic_write(src, b"bytes")
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    assert not files.link_output(src, fifo)
    assert not files.link_output(src, "-")
    assert sorted(os.listdir(tmp_path)) == ["chunk.parquet", "pipe"]


def test_link_output_refuses_an_input(tmp_path):
    src = tmp_path / "chunk.parquet"
    files.atomic_write(src, b"bytes")
    model = tmp_path / "m.toml"
    model.write_text("x")
    with pytest.raises(files.OutputError):
        files.link_output(src, model, inputs=[model])
    assert model.read_text() == "x"


def test_link_output_follows_a_symlink_and_keeps_it(tmp_path):
    src = tmp_path / "chunk.parquet"
    files.atomic_write(src, b"new")
    (tmp_path / "real").mkdir()
    target = tmp_path / "real" / "table.parquet"
    target.write_bytes(b"old")
    link = tmp_path / "table.parquet"
    link.symlink_to(target)
    assert files.link_output(src, link)
    assert link.is_symlink() and target.read_bytes() == b"new"
    assert os.listdir(tmp_path / "real") == ["table.parquet"]


def test_link_output_declines_another_file_system(tmp_path):
    """A hard link cannot cross file systems: nothing is made there, and the caller copies."""
    import tempfile

    if not os.path.isdir("/dev/shm") or os.stat("/dev/shm").st_dev == os.stat(tmp_path).st_dev:
        pytest.skip("no second file system to write into")
    src = tmp_path / "chunk.parquet"
    files.atomic_write(src, b"bytes")
    with tempfile.TemporaryDirectory(dir="/dev/shm") as other:
        assert not files.link_output(src, os.path.join(other, "table.parquet"))
        assert os.listdir(other) == []
