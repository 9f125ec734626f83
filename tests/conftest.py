"""Shared fixtures and the shared hypothesis strategies.

- ``paper_model``: the paper's model, read once, from the project's own copy;
- ``curves``, ``orientation``, ``mount_body``, ``models``: random valid model files (TOML
  text) for the property-based tests (tests/test_fuzz.py, tests/test_crosscheck.py);
- ``FUZZ_COUNTS``: what the property-based tests tallied, printed in the terminal summary;
- ``pms``: the ``pms`` command run in the test process as a user runs it (see ``run_pms``);
- the markers: ``mujoco`` on every test that ran MuJoCo, ``slow`` on every test measured
  over SLOW_SECONDS of CPU (tests/measured.tsv), so that ``pytest -m "not slow"`` is the
  fast loop;
- under pytest-xdist (``-n 2``): the signal, kill and wall-clock tests in one group, run one
  after another on one worker, and the tests of a module-scoped fixture on one worker.
"""

from __future__ import annotations

import contextlib
import io
import os
import signal
import sys
import tempfile
import warnings
from collections import Counter
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import BinaryIO, NamedTuple

import numpy as np
import pytest
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from pms_analytic.model.reader import read_model

ROOT = Path(__file__).resolve().parents[1]
PAPER_MODEL = ROOT / "models" / "shangguan2011.toml"

#: counts of the property-based tests (models drawn, cases run, converged, ...), by test
FUZZ_COUNTS: Counter = Counter()


@pytest.fixture(scope="session")
def paper_model():
    return read_model(PAPER_MODEL)


# -- pms in the test process ----------------------------------------------------------------

class PmsRun(NamedTuple):
    """What one ``pms`` command line did: unpacks as ``rc, out, err`` and reads as a
    ``subprocess.CompletedProcess`` (``returncode``, ``stdout``, ``stderr``)."""

    returncode: int
    stdout: str
    stderr: str


@contextlib.contextmanager
def _fd_captured(fd: int) -> Iterator[BinaryIO]:
    """Point file descriptor ``fd`` at a temporary file for the block (what C code and child
    processes write there is kept too, as a pipe to a subprocess would keep it)."""
    saved = os.dup(fd)
    with tempfile.TemporaryFile() as f:
        os.dup2(f.fileno(), fd)
        try:
            yield f
        finally:
            os.dup2(saved, fd)
            os.close(saved)


def _flush_c_streams() -> None:
    """Flush the C library's buffered output (what a C extension printed with stdio)."""
    try:
        import ctypes

        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):
        pass


def _interrupted(seen: list[bool]):
    def handler(signum, frame):
        seen.append(True)
        raise KeyboardInterrupt
    return handler


class PmsTimeout(BaseException):
    """A ``pms`` command that ran past its ``timeout`` (a BaseException: no handler of the
    command's own catches it)."""


def _too_long(argv: list[str], timeout: float):
    def handler(signum, frame):
        raise PmsTimeout(f"pms {' '.join(argv)}: still running after {timeout:g} s")
    return handler


def _stream(buffer: io.BytesIO) -> io.TextIOWrapper:
    """A text stream like a pipe's into ``buffer``: UTF-8, a ``buffer``, no terminal."""
    return io.TextIOWrapper(buffer, encoding="utf-8", newline="", write_through=True)


def run_pms(*args: object, cwd: str | os.PathLike | None = None, env: Mapping[str, str] | None = None,
            stdin: str = "", runtime_warnings_are_errors: bool = False, timeout: float | None = None) -> PmsRun:
    """Run ``pms ARGS...`` in this process through ``pms.cli.main.main`` as the program does.

    Standard output and error are captured (the Python streams and file descriptors 1 and 2),
    ``cwd`` is the current folder and ``env`` is added to the environment for the call (both
    put back after), standard input reads ``stdin``, warnings are shown on standard error as
    a fresh interpreter shows them (with ``runtime_warnings_are_errors``: as ``python -W
    error::RuntimeWarning``), the signal handlers ``main`` installs are put back, and a
    ``SystemExit`` (``--help``, ``--version``) gives its exit status; with ``timeout`` (s), a
    command still running then fails the test (``PmsTimeout``).  An exception that
    escapes ``main`` (a traceback for the user) fails the test as it is raised.  Returns the
    exit status, standard output and standard error; never a traceback in either."""
    from pms.cli.main import main

    argv = [os.fspath(a) if isinstance(a, os.PathLike) else str(a) for a in args]
    handlers = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM, getattr(signal, "SIGHUP", None),
                                                 signal.SIGALRM) if s}
    old_env = {k: os.environ.get(k) for k in (env or {})}
    old_cwd = os.getcwd()
    streams = sys.stdin, sys.stdout, sys.stderr
    out_bytes, err_bytes = io.BytesIO(), io.BytesIO()
    out, err = _stream(out_bytes), _stream(err_bytes)
    try:
        os.environ.update(env or {})
        if cwd is not None:
            os.chdir(cwd)
        sys.stdin, sys.stdout, sys.stderr = io.StringIO(stdin), out, err
        with _fd_captured(1) as fd_out, _fd_captured(2) as fd_err, warnings.catch_warnings():
            warnings.simplefilter("default")  # a fresh interpreter's filters
            for category in (DeprecationWarning, PendingDeprecationWarning, ImportWarning, ResourceWarning):
                warnings.filterwarnings("ignore", category=category)
            if runtime_warnings_are_errors:
                warnings.filterwarnings("error", category=RuntimeWarning)
            ctrl_c: list[bool] = []
            signal.signal(signal.SIGINT, _interrupted(ctrl_c))
            if timeout is not None:
                signal.signal(signal.SIGALRM, _too_long(argv, timeout))
                signal.setitimer(signal.ITIMER_REAL, timeout)
            try:
                rc = main(argv)
            except SystemExit as exc:
                rc = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
                if isinstance(exc.code, str):
                    print(exc.code, file=sys.stderr)
            sys.stdout.flush()
            sys.stderr.flush()
            _flush_c_streams()
            fd_out.seek(0)
            fd_err.seek(0)
            c_out, c_err = fd_out.read().decode("utf-8", "replace"), fd_err.read().decode("utf-8", "replace")
    finally:
        if timeout is not None:
            signal.setitimer(signal.ITIMER_REAL, 0)
        sys.stdin, sys.stdout, sys.stderr = streams
        os.chdir(old_cwd)
        for k, v in old_env.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
        for s, h in handlers.items():
            signal.signal(s, h)
    stdout = out_bytes.getvalue().decode("utf-8", "replace") + c_out
    stderr = err_bytes.getvalue().decode("utf-8", "replace") + c_err
    if ctrl_c:  # the user's Ctrl-C (the command took it as its own): stop the tests too
        raise KeyboardInterrupt
    assert "Traceback" not in stdout + stderr, stderr
    return PmsRun(int(rc), stdout, stderr)


@pytest.fixture
def pms():
    """``pms(*args, cwd=None, env=None, stdin="", runtime_warnings_are_errors=False, timeout=None)``: run
    ``pms`` in the test process (``run_pms``); returns ``(exit status, stdout, stderr)``."""
    return run_pms


def pytest_terminal_summary(terminalreporter):
    if FUZZ_COUNTS:
        terminalreporter.write_line("fuzz counts: " + ", ".join(f"{k}: {v}" for k, v in sorted(FUZZ_COUNTS.items())))


# -- the markers slow and mujoco, from measurements -----------------------------------------

#: what each test measured (``pytest --measure-markers FILE`` writes it): node id, CPU
#: seconds (this process and its reaped children: what a quiet machine's wall time is close
#: to, unlike the wall time of a loaded one), and 1 when the test ran MuJoCo
MEASURED = Path(__file__).with_name("measured.tsv")
SLOW_SECONDS = 1.5  #: a test that takes more CPU seconds than this is marked slow (the fast loop: <= 90 s)
#: the MuJoCo calls that mark a test as running MuJoCo (building a model, or stepping one)
MUJOCO_CALLS = ("mj_step", "mj_forward", "mj_inverse", "mj_kinematics", "mj_com", "mj_full")


def pytest_addoption(parser):
    parser.addoption("--measure-markers", metavar="FILE", default=None,
                     help="measure every test's CPU time and MuJoCo use and write them to FILE "
                          "(tests/measured.tsv is what the slow and mujoco markers read)")


def _measured() -> dict[str, tuple[float, bool]]:
    out = {}
    if MEASURED.exists():
        for line in MEASURED.read_text(encoding="utf-8").splitlines():
            if line and not line.startswith("#"):
                node, cpu, mj = line.split("\t")
                out[node] = (float(cpu), mj == "1")
    return out


#: the files whose tests send signals, kill processes, start servers or bound a wall-clock
#: time: under pytest-xdist they run one after another on one worker (the group ``timing``)
TIMING_FILES = ("test_sweep_faults.py", "test_view.py", "test_hard_cases.py", "test_solver.py")


def _xdist_group(item) -> str | None:
    """The worker group of a test under ``pytest -n N``: ``timing`` for TIMING_FILES; the
    file itself for a test that uses a module-scoped fixture (computed once, on one worker);
    none for the rest (any worker)."""
    path = Path(str(item.fspath))
    if path.name in TIMING_FILES:
        return "timing"
    info = getattr(item, "_fixtureinfo", None)
    defs = info.name2fixturedefs.values() if info is not None else ()
    if any(d and d[-1].scope == "module" for d in defs):
        return path.name
    return None


def pytest_collection_modifyitems(config, items):
    """Mark ``slow`` the tests measured slower than SLOW_SECONDS and ``mujoco`` those that
    ran MuJoCo (tests/measured.tsv); a test's own ``pytestmark`` adds to these.  Under
    pytest-xdist, each test also gets its ``xdist_group`` (``_xdist_group``), and the groups
    run first, the one measured longest first (xdist hands out work in this order): the full
    ``pms validate`` then starts at once on one worker while the other runs the rest, instead
    of last, beside an idle worker; and the kernels that worker compiles meanwhile are in the
    cache when the first one gets to tests that use them."""
    measured = _measured()
    group_cpu: Counter[str] = Counter()
    groups = {}
    for item in items:
        cpu, mj = measured.get(item.nodeid, (0.0, False))
        if cpu > SLOW_SECONDS:
            item.add_marker(pytest.mark.slow)
        if mj:
            item.add_marker(pytest.mark.mujoco)
        group = _xdist_group(item)
        if group is not None:
            item.add_marker(pytest.mark.xdist_group(group))
            group_cpu[group] += cpu
        groups[item.nodeid] = group
    items.sort(key=lambda item: (groups[item.nodeid] is None, -group_cpu[groups[item.nodeid] or ""]))


class _Measure:
    """The ``--measure-markers`` plugin: CPU seconds and MuJoCo use per test (setup, call and
    teardown), written at the end of the session, merged into what the file held."""

    def __init__(self, path: Path):
        self.path = path
        self.rows: dict[str, list] = {}
        self.used = False

    def _cpu(self) -> float:
        t = os.times()
        return t.user + t.system + t.children_user + t.children_system

    def _wrap_mujoco(self) -> None:
        try:
            import mujoco
        except ImportError:
            return
        for name in MUJOCO_CALLS:
            fn = getattr(mujoco, name, None)
            if fn is None or getattr(fn, "_measured", False):
                continue

            def wrapped(*a, _fn=fn, **k):
                self.used = True
                return _fn(*a, **k)

            wrapped._measured = True  # type: ignore[attr-defined]
            setattr(mujoco, name, wrapped)
        build = mujoco.MjModel.from_xml_string
        if not getattr(build, "_measured", False):
            def from_xml(*a, _fn=build, **k):
                self.used = True
                return _fn(*a, **k)

            from_xml._measured = True  # type: ignore[attr-defined]
            mujoco.MjModel.from_xml_string = staticmethod(from_xml)

    @pytest.hookimpl(hookwrapper=True)
    def pytest_runtest_protocol(self, item, nextitem):
        self._wrap_mujoco()
        self.used = False
        t0 = self._cpu()
        yield
        self.rows[item.nodeid] = [self._cpu() - t0, self.used]

    def pytest_sessionfinish(self, session):
        old = _measured() if self.path == MEASURED else {}
        if self.path.exists() and self.path != MEASURED:
            old = {}
        rows = {k: [v[0], v[1]] for k, v in old.items()}
        rows.update(self.rows)
        lines = ["# node id\tCPU seconds\tran MuJoCo (written by pytest --measure-markers; see tests/conftest.py)"]
        lines += [f"{k}\t{v[0]:.2f}\t{int(v[1])}" for k, v in sorted(rows.items())]
        self.path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def pytest_configure(config):
    path = config.getoption("--measure-markers", None)
    if path and (getattr(config.option, "numprocesses", None) or hasattr(config, "workerinput")):
        raise pytest.UsageError("--measure-markers measures every test in one process: add -n 0")
    if path:
        config.pluginmanager.register(_Measure(Path(path).resolve()), "pms-measure-markers")


def _fmt(v) -> str:
    return "[" + ", ".join(repr(float(x)) for x in v) + "]"


@st.composite
def curves(draw, k_lo, k_hi, t_lo, t_hi):
    """A TOML curve (N/mm and mm, or N m/deg and deg): five-range, linear or tabulated;
    stiffer away from the origin (k3 <= k2, k4 and k2 <= k1, k4 <= k5)."""
    kind = draw(st.sampled_from(["five", "five", "linear", "points"]))
    k3 = draw(st.floats(k_lo, k_hi))
    if kind == "linear":
        return f"{{ linear = {k3!r} }}"
    b = -draw(st.floats(t_lo, t_hi))
    c = draw(st.floats(t_lo, t_hi))
    a = b - draw(st.floats(0.5, t_hi))
    d = c + draw(st.floats(0.5, t_hi))
    k2, k4 = k3 * draw(st.floats(1.0, 4.0)), k3 * draw(st.floats(1.0, 4.0))
    k1, k5 = k2 * draw(st.floats(1.0, 3.0)), k4 * draw(st.floats(1.0, 3.0))
    if kind == "five":
        return f"{{ stiffness = {_fmt([k1, k2, k3, k4, k5])}, tuning = {_fmt([a, b, c, d])} }}"
    fa = k3 * b + k2 * (a - b)
    pts = [[a - 5, fa - 5 * k1], [a, fa], [b, k3 * b], [0.0, 0.0], [c, k3 * c], [d, k3 * c + k4 * (d - c)]]
    return "{ points = [" + ", ".join(_fmt(p) for p in pts) + "] }"


@st.composite
def orientation(draw):
    """A random mount orientation (a proper rotation matrix from a random quaternion)."""
    q = draw(st.lists(st.floats(-1, 1), min_size=4, max_size=4).filter(lambda v: sum(x * x for x in v) > 0.05))
    m = Rotation.from_quat(q).as_matrix()
    return "{ matrix = [" + ", ".join(_fmt(r) for r in m) + "] }"


@st.composite
def mount_body(draw, pos, k_scale=1.0, rot=True):
    """The TOML lines of one mount at ``pos`` (mm): orientation, translational curves
    (100-500 N/mm times ``k_scale``) and, with ``rot``, rotational ones."""
    lines = [f"position = {_fmt(pos)}", f"orientation = {draw(orientation())}"]
    for d in "uvw":
        lines.append(f"translational.{d} = {draw(curves(100 * k_scale, 500 * k_scale, 4.0, 12.0))}")
    if rot:
        for d in "uvw":
            lines.append(f"rotational.{d} = {draw(curves(0.2, 5.0, 3.0, 15.0))}")
    return lines


@st.composite
def models(draw):
    """A random valid model file: 40-250 kg, 2 to 6 mounts, 0 to 2 struts, three load cases
    (forces up to 3 g per axis, moments up to 1000 N m)."""
    mass = draw(st.floats(40, 250))
    n_mounts = draw(st.integers(2, 6))
    n_struts = draw(st.integers(0, 2))
    text = ["[model]", 'name = "fuzz"', "gravity = 9.81", "[powertrain]", f"mass = {mass!r}", "cg = [0.0, 0.0, 0.0]"]
    point = st.floats(-500, 500)
    for i in range(n_mounts):
        pos = [draw(point), draw(point), draw(st.floats(-200, 300))]
        text += ["[[mount]]", f'name = "m{i}"'] + draw(mount_body(pos, k_scale=mass / 100, rot=draw(st.booleans())))
    for j in range(n_struts):
        p1 = np.array([draw(point), draw(point), draw(st.floats(-300, 100))])
        direction = Rotation.from_rotvec(draw(st.lists(st.floats(-3, 3), min_size=3, max_size=3))).apply([1.0, 0, 0])
        p2 = p1 + draw(st.floats(100, 250)) * direction
        m1 = draw(mount_body(list(p1), k_scale=8.0))  # mount 1 keeps rotational stiffness: set I is well posed
        m2 = draw(mount_body(list(p2), k_scale=1.5))
        text += ["[[strut]]", f'name = "s{j}"', "[strut.mount1]"] + m1 + ["[strut.mount2]"] + m2
        text += ["[strut.simplified]", f"translational.u = {draw(curves(60, 400, 2.0, 8.0))}",
                 "translational.v = { linear = 15 }", "translational.w = { linear = 15 }"]
    g = mass * 9.81
    for k in range(3):
        f = [draw(st.floats(-3, 3)) * g for _ in range(3)]
        m = [draw(st.floats(-1000, 1000)) for _ in range(3)]
        text += ["[[load_case]]", f'name = "c{k}"', f"force = {_fmt(f)}", f"moment = {_fmt(m)}"]
    return "\n".join(text) + "\n"
