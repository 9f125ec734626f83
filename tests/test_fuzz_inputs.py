"""Property-based fuzz of what a user hands ``pms``: model files (valid and mutated: wrong
types, huge, tiny, negative and non-finite numbers, missing and unknown keys, deep nesting,
odd strings, stray bytes), CSV curve files (random numbers, separators, few or unordered
points, bytes), study files, and command lines (random flags and values for solve, modes,
frf, sweep --limit and fit-curve).

Each run goes through ``pms.cli.main.main`` in the test process, with standard output and error
captured, under a memory cap (RLIMIT_AS: the process's size plus MEMORY_CAP_BYTES) and a
time limit (CASE_SECONDS, then counted as a hang), and is sorted into

- a clean error: exit status 2 and one line on stderr, ``error: ...``, naming the file (or
  ``pms CMD`` for a usage mistake);
- accepted and checked: exit status 0, 3 (not converged, said so), 4 (a requirement fails)
  or 5 (paper kinematics far beyond small angles, said so); no NaN or inf among the printed
  numbers; a converged ``solve`` re-checked by ``tests/equilibrium.py`` (balance, curves,
  compatibility) on the same model and options;
- a traceback (an exception out of ``main``) or a hang: never.

PMS_FUZZ_EXAMPLES (the variable of tests/test_fuzz.py; default 60) scales it: each kind
draws EXAMPLES // 3 examples (20 in CI, about 30 s in all).  The counts of a run are in
FUZZ_COUNTS (printed in the terminal summary)."""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import re
import resource
import signal
import tempfile
import traceback
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pms.cli.main import main
from pms_analytic.statics.analysis import analyse
from pms_analytic.model.options import Options
from pms_analytic.model.reader import read_model

from .conftest import FUZZ_COUNTS, models
from .equilibrium import assert_verified

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / "models"
PAPER_TEXT = (MODELS / "shangguan2011.toml").read_text(encoding="utf-8")
MEASURED_TEXT = (MODELS / "transverse_3mount_measured.toml").read_text(encoding="utf-8")
CURVES = {p.name: p.read_bytes() for p in (MODELS / "curves").glob("*.csv")}

EXAMPLES = max(5, int(os.environ.get("PMS_FUZZ_EXAMPLES", "60")) // 3)  #: examples per kind
CASE_SECONDS = 30  #: a run longer than this is a hang (the largest valid run takes about 2 s)
LOG = os.environ.get("PMS_FUZZ_LOG")  #: a file to append every run to (JSON lines), for a long campaign
MEMORY_CAP_BYTES = 1 << 30  #: a run may grow the process by at most this much (RLIMIT_AS)
FUZZ = settings(max_examples=EXAMPLES, deadline=(CASE_SECONDS + 30) * 1000, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                       HealthCheck.filter_too_much])
STATUSES = {0: "accepted", 2: "clean error", 3: "accepted", 4: "accepted", 5: "accepted", 6: "accepted"}
NON_FINITE = re.compile(r"(?<![\w.'\"-])[-+]?(nan|inf|infinity)(?![\w'\"])", re.IGNORECASE)


class _Hang(BaseException):
    """Raised by the alarm: the run took longer than CASE_SECONDS."""


@contextlib.contextmanager
def _time_limit(seconds: float):
    def ring(signum, frame):
        raise _Hang()

    old = signal.signal(signal.SIGALRM, ring)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


@contextlib.contextmanager
def _memory_cap(extra: int):
    """RLIMIT_AS (soft) at the process's present size plus ``extra`` bytes, restored after."""
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    size = int(Path("/proc/self/statm").read_text().split()[0]) * resource.getpagesize()
    cap = size + extra if hard == resource.RLIM_INFINITY else min(size + extra, hard)
    resource.setrlimit(resource.RLIMIT_AS, (cap, hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))


@dataclass
class Run:
    """One ``pms`` run: its argv, status (None: no status, see ``kind``), output and kind."""

    argv: list[str]
    rc: int | None
    out: str
    err: str
    kind: str  # 'accepted', 'clean error', 'traceback', 'hang', 'bad status', 'unclean error'
    detail: str = ""


def attempt(argv: list[str]) -> Run:
    """Run ``pms argv`` in this process, captured, capped and timed, and sort the outcome."""
    out, err = io.StringIO(), io.StringIO()
    rc, kind, detail = None, "", ""
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), _memory_cap(MEMORY_CAP_BYTES), \
                _time_limit(CASE_SECONDS):
            rc = main(argv)
    except _Hang:
        kind = "hang"
    except KeyboardInterrupt:
        raise
    except BaseException:  # noqa: BLE001 (anything out of main is the finding)
        kind, detail = "traceback", traceback.format_exc(limit=-6)
    run = Run(argv, rc, out.getvalue(), err.getvalue(), kind, detail)
    if not run.kind:
        run.kind = STATUSES.get(rc, "bad status")
        if run.kind == "clean error":
            lines = run.err.splitlines()
            names = [a for a in argv if os.sep in a]
            ok = len(lines) == 1 and lines[0].startswith("error: ") and run.out == "" and (
                lines[0].startswith("error: pms ") or "''" in lines[0] or any(Path(n).name in lines[0] for n in names))
            usage = lines[0].startswith(("error: pms ", "error: option ")) if lines else False
            if not (ok or usage and len(lines) == 1 and run.out == ""):
                run.kind, run.detail = "unclean error", run.err[-600:]
    return run


def check_printed(run: Run) -> None:
    """No NaN or inf among the numbers an accepted run printed (JSON: no NaN/Infinity token)."""
    text = run.out
    if text.lstrip().startswith("{"):
        def refuse(token):
            raise AssertionError(f"{token} in the JSON of {run.argv}")
        json.loads(text, parse_constant=refuse)
    else:
        m = NON_FINITE.search(text)
        assert m is None, f"{m.group(0)!r} printed by {run.argv}: ...{text[max(0, m.start() - 200):m.end() + 50]}"


def converged_rows_finite(table: Path) -> int:
    """Every number of a converged row of a sweep's CSV table is finite; the rows checked."""
    import csv

    if not table.exists():  # --limit stopped it before the join: the chunks are checked by the sweep's tests
        return 0
    checked = 0
    with open(table, newline="", encoding="utf-8") as fh:
        for row in csv.DictReader(fh):
            if row.get("converged") == "true":
                bad = [k for k, v in row.items() if v and v.lower() in ("nan", "inf", "-inf")]
                assert not bad, f"converged design {row.get('design')}: {bad} not finite"
                checked += 1
    return checked


def check_balance(model_path: Path, kinematics: str, strut: str = "generic") -> int:
    """Solve the model as ``pms solve`` did and re-check every converged case independently;
    the number of cases checked."""
    model = read_model(model_path)
    res = analyse(model, options=Options(kinematics=kinematics, strut=strut))
    checked = 0
    for c in res.cases:
        if c.converged:
            assert_verified(model, res, c)
            checked += 1
    return checked


class Tally:
    """The counts of one kind of fuzz and the first few findings."""

    def __init__(self, kind: str):
        self.kind = kind
        self.counts: Counter = Counter()
        self.findings: list[str] = []

    def add(self, run: Run, check=None, data: bytes = b"") -> None:
        self.counts["tried"] += 1
        if run.kind == "accepted":
            try:
                check_printed(run)
                if check is not None:
                    self.counts["cases re-checked"] += check(run)
            except AssertionError as exc:
                run.kind, run.detail = "wrong answer", str(exc)[:800]
            else:
                run.kind = "accepted and checked"
        self.counts[run.kind] += 1
        if LOG:
            with open(LOG, "a", encoding="utf-8") as fh:
                fh.write(json.dumps({"kind": self.kind, "outcome": run.kind, "status": run.rc, "argv": run.argv,
                                     "err": run.err[-400:], "detail": run.detail[-1500:],
                                     "input": data.decode("utf-8", "replace")[:3000]}) + "\n")
        if run.kind not in ("accepted and checked", "clean error") and len(self.findings) < 5:
            self.findings.append(f"{run.kind}: {run.argv}: status {run.rc}: {run.err[-300:]!r} {run.detail}")

    def finish(self) -> None:
        FUZZ_COUNTS.update({f"inputs {self.kind}: {k}": v for k, v in self.counts.items()})
        bad = self.counts["tried"] - self.counts["clean error"] - self.counts["accepted and checked"]
        assert bad == 0, f"{self.kind}: {dict(self.counts)}\n" + "\n".join(self.findings)
        assert self.counts["tried"] >= EXAMPLES


# -- values --------------------------------------------------------------------------------------

EXTREME_NUMBERS = ["0", "-0.0", "1e308", "-1e308", "5e-324", "-5e-324", "1e-300", "nan", "inf", "-inf", "+inf",
                   "1e9", "-1e9", "1e6", "-1", "1" + "0" * 30, "0x7fffffffffffffff", "1_000", "2.5e-8", "1e-12"]
ODD_STRINGS = ["", " ", "a/b", "torque_strut/mount1", "engine", "x\\ny", "tab\\there", "ünïcödé ✓", "x" * 500,
               "nan", "a,b", "'quoted'", "..", "/etc/passwd", "\\u0000"]


_rarely = st.sampled_from([False] * 11 + [True])  #: true about once in 12 (hypothesis favours a list's first)


def toml_string(s: str) -> str:
    return '"' + s.replace('"', '\\"') + '"'


@st.composite
def toml_values(draw, depth: int = 0):
    """A random TOML value (text): numbers of every size, strings, booleans, arrays, tables, deep nesting."""
    kind = draw(st.sampled_from(["extreme", "float", "int", "string", "bool", "array", "table", "deep"]
                                if depth < 3 else ["extreme", "float", "int", "string", "bool"]))
    if kind == "extreme":
        return draw(st.sampled_from(EXTREME_NUMBERS))
    if kind == "float":
        x = draw(st.floats(allow_nan=True, allow_infinity=True))
        return "nan" if math.isnan(x) else ("inf" if x > 0 else "-inf") if math.isinf(x) else repr(x)
    if kind == "int":
        return str(draw(st.integers(-2**70, 2**70)))
    if kind == "string":
        return toml_string(draw(st.one_of(st.sampled_from(ODD_STRINGS), st.text(max_size=20).filter(
            lambda s: "\\" not in s and all(ord(c) >= 32 and c not in '"\x7f' for c in s)))))
    if kind == "bool":
        return draw(st.sampled_from(["true", "false"]))
    if kind == "array":
        return "[" + ", ".join(draw(st.lists(toml_values(depth + 1), max_size=4))) + "]"
    if kind == "table":
        keys = draw(st.lists(st.sampled_from(["linear", "stiffness", "tuning", "points", "file", "u", "x", "name"]),
                             max_size=3, unique=True))
        return "{ " + ", ".join(f"{k} = {draw(toml_values(depth + 1))}" for k in keys) + " }"
    n = draw(st.sampled_from([5, 50, 300, 1200]))
    return "[" * n + "1" + "]" * n


NUMBER = re.compile(r"(?<![\w.])-?\d+(\.\d+)?([eE][-+]?\d+)?(?![\w.])")


@st.composite
def mutated(draw, text: str) -> bytes:
    """``text`` with 0 to 3 mutations (a value, a number, a name replaced; a line dropped,
    doubled or added; bytes inserted)."""
    lines = text.splitlines()
    for _ in range(draw(st.sampled_from([0, 1, 2, 3]))):
        i = draw(st.integers(0, len(lines) - 1))
        how = "bytes" if draw(_rarely) else draw(st.sampled_from(["value", "number", "number", "name", "drop", "double",
                                                                 "unknown"]))
        line = lines[i]
        if how == "value" and "=" in line and not line.lstrip().startswith("#"):
            lines[i] = line.split("=", 1)[0] + "= " + draw(toml_values())
        elif how == "number" and NUMBER.search(line):
            spans = [m.span() for m in NUMBER.finditer(line)]
            a, b = spans[draw(st.integers(0, len(spans) - 1))]
            lines[i] = line[:a] + draw(st.sampled_from(EXTREME_NUMBERS)) + line[b:]
        elif how == "name" and line.startswith("name ="):
            lines[i] = "name = " + toml_string(draw(st.sampled_from(ODD_STRINGS)))
        elif how == "drop":
            del lines[i]
            if not lines:
                lines = [""]
        elif how == "double":
            lines.insert(i, line)
        elif how == "unknown":
            lines.insert(i + 1, f"{draw(st.sampled_from(['mas', 'extra', 'u', 'linear', 'Name']))} = 1")
        elif how == "bytes":
            data = draw(st.binary(min_size=1, max_size=8))
            return ("\n".join(lines[:i]) + "\n").encode() + data + ("\n".join(lines[i:]) + "\n").encode()
    return ("\n".join(lines) + "\n").encode()


def _workdir():
    d = tempfile.TemporaryDirectory(prefix="pms-fuzz-")
    path = Path(d.name)
    (path / "curves").mkdir()
    for name, data in CURVES.items():
        (path / "curves" / name).write_bytes(data)
    return d, path


# -- model files -----------------------------------------------------------------------------------

def test_fuzzed_model_files_fail_cleanly_or_give_checked_answers():
    tally = Tally("models")

    with_inertia = models().map(lambda t: t.replace("cg = [0.0, 0.0, 0.0]", "cg = [0.0, 0.0, 0.0]\n"
                                                    "inertia = [3.0, 4.0, 5.0, 0.1, 0.0, 0.0]", 1))  # for modes

    @FUZZ
    @given(st.one_of(with_inertia, st.sampled_from([PAPER_TEXT, MEASURED_TEXT])).flatmap(mutated),
           st.sampled_from(["paper", "exact"]), st.sampled_from(["solve", "solve", "modes"]))
    def check(data, kinematics, command):
        d, work = _workdir()
        with d:
            path = work / "m.toml"
            path.write_bytes(data)
            run = attempt([command, str(path), "--kinematics", kinematics, "--format", "json"])
            tally.add(run, (lambda r: check_balance(path, kinematics)) if command == "solve" else None, data)

    check()
    tally.finish()


# -- CSV curve files ------------------------------------------------------------------------------

CSV_MODEL = """
[powertrain]
mass = 40.0
cg = [0, 0, 0]
inertia = [1.5, 1.2, 1.6, 0.0, 0.0, 0.0]

[[mount]]
name = "engine"
position = [0, 300, 100]
translational.u = { linear = 100 }
translational.v = { linear = 100 }
translational.w = { file = "w.csv"KEYS }

[[mount]]
name = "other"
position = [0, -300, 100]
translational = { u = { linear = 100 }, v = { linear = 100 }, w = { linear = 100 } }

[[mount]]
name = "rear"
position = [400, 0, 100]
translational = { u = { linear = 100 }, v = { linear = 100 }, w = { linear = 100 } }

[[load_case]]
name = "up"
force = [0, 0, 100]
"""

CSV_NUMBERS = st.one_of(st.floats(-1e4, 1e4), st.floats(allow_nan=True, allow_infinity=True),
                        st.sampled_from([1e308, -1e308, 5e-324, 1e-300, 0.0, -0.0, 1e9, 1e12]))


def _csv_number(x: float, style: str) -> str:
    if style == "int" and math.isfinite(x) and abs(x) < 1e15:
        return str(int(x))
    return {"repr": repr(x), "g": f"{x:g}", "e": f"{x:.3e}"}.get(style, repr(x))


@st.composite
def csv_files(draw) -> bytes:
    """A rig CSV: a loop, a monotone curve or random points; odd separators, headers,
    comments, blank lines and line ends; sometimes bytes."""
    n = draw(st.integers(0, 40))
    shape = draw(st.sampled_from(["monotone", "loop", "monotone", "random"]))
    if shape == "random":
        pts = [(draw(CSV_NUMBERS), draw(CSV_NUMBERS)) for _ in range(n)]
    else:
        xs = sorted(set(draw(st.lists(st.floats(-20, 20), min_size=n, max_size=n)) + [-20.0, 0.0, 20.0]))
        k = draw(st.sampled_from([100.0, 1.0, 1e4, 1e12, 1e300]))
        pts = [(x, k * x * (1 + 0.01 * x * x)) for x in xs]
        if shape == "loop":
            pts += [(x, f - 5.0) for x, f in reversed(pts[:-1])]
    sep = draw(st.sampled_from([",", ", ", ";", "\t", " ", ",,"])) if draw(_rarely) else ","
    style = draw(st.sampled_from(["repr", "g", "e", "int"]))
    end = draw(st.sampled_from(["\n", "\r\n"]))
    lines = [draw(st.sampled_from(["deflection_mm,force_N", "", "# rig", "x;y", '"a","b"']))]
    for x, f in pts:
        lines.append(_csv_number(x, style) + sep + _csv_number(f, style))
        if draw(_rarely):
            lines.append(draw(st.sampled_from(["", "# note", "1,2,3", "abc", '"1","2"', "1_0,2"])))
    data = end.join(lines).encode() + end.encode()
    if draw(_rarely):
        at = draw(st.integers(0, len(data)))
        data = data[:at] + draw(st.binary(min_size=1, max_size=6)) + data[at:]
    return data


def test_fuzzed_curve_files_fail_cleanly_or_give_checked_answers():
    tally = Tally("curves")
    keys = st.lists(st.sampled_from([', interpolation = "pchip"', ', interpolation = "linear"', ', zero = "subtract"',
                                     ', zero = "strict"', ', branch = "mean"', ', branch = "loading"']),
                    max_size=3, unique_by=lambda k: k.split("=")[0])

    @FUZZ
    @given(csv_files(), keys, st.sampled_from(["solve", "solve", "fit-curve"]))
    def check(data, extra, command):
        d, work = _workdir()
        with d:
            (work / "w.csv").write_bytes(data)
            path = work / "m.toml"
            path.write_text(CSV_MODEL.replace("KEYS", "".join(extra)), encoding="utf-8")
            if command == "fit-curve":
                run = attempt(["fit-curve", str(work / "w.csv")] + (["--branch", "mean"] if "mean" in "".join(extra)
                                                                   else []))
                tally.add(run, data=data)
            else:
                run = attempt(["solve", str(path), "--format", "json"])
                tally.add(run, lambda r: check_balance(path, "paper"), data)

    check()
    tally.finish()


# -- study files --------------------------------------------------------------------------------

TARGETS = ["engine.translational.w", "engine.translational.v", "transmission.rotational.u", "loads", "engine.translational.u", "engine.position.z", "engine.orientation.u",
           "powertrain.mass", "powertrain.cg.x", "powertrain.inertia", "loads", "load_case.typical1",
           "torque_strut/mount1.translational.u", "torque_strut/mount2.position.x", "torque_strut/simplified",
           "nope.translational.w", "engine", "engine.translational.q", "", "powertrain.cg.x.y"]


@st.composite
def study_files(draw) -> bytes:
    """A study of the paper's model: a method, a few parameters (targets valid or not, bounds
    of any size), outputs and requirements; then mutated."""
    method = draw(st.sampled_from(["lhs", "random", "grid", "corners", "sobol"] if draw(_rarely) else
                                  ["lhs", "random", "grid", "corners"]))
    n = draw(st.integers(1, 4))
    lines = ["[study]", f'method = "{method}"']
    if method in ("lhs", "random", "sobol"):
        lines.append(f"samples = {draw(st.integers(1, 40))}")
    if method == "grid":
        lines.append(f"levels = {draw(st.integers(1, 4))}")
    lines.append(f"seed = {draw(st.integers(0, 9))}")
    for i in range(n):
        target = draw(st.sampled_from(TARGETS))
        kind = ("offset" if ".position." in target or ".cg." in target else "angle" if ".orientation." in target
                else "scale")
        if draw(_rarely):
            kind = draw(st.sampled_from(["scale", "offset", "angle"]))
        lo, hi = draw(st.sampled_from([(0.9, 1.1), (0.5, 1.5), (-5.0, 5.0)]))
        if draw(_rarely):
            lo = draw(st.one_of(st.floats(-2, 2), st.sampled_from([0.5, 0.9, 1e-300, 1e300, -1.0])))
        if draw(_rarely):
            hi = draw(st.one_of(st.floats(-2, 2), st.sampled_from([1.1, 1.5, 1e300])))
        lines += ["[[parameter]]", f'name = "p{i}"', f'target = "{target}"', f"{kind} = [{lo!r}, {hi!r}]"]
    if draw(st.booleans()):
        lines += ["[outputs]", f"modes = {draw(st.sampled_from(['true', 'false']))}"]
    if draw(st.booleans()):
        lines += ["[requirements]", 'travel = [{ mount = "engine", direction = "w", min = -14.0, max = 6.0 }]']
    text = "\n".join(lines) + "\n"
    data = draw(mutated(text))
    # A count of designs the sweep accepts (up to its limit of 10^7) can still take hours to
    # solve: large counts are made small so that a run stays within the fuzz's time per case
    # (the refusal of counts over the limit is tested in tests/test_sweep_faults.py).
    return re.sub(rb"(samples|levels)\s*=\s*[-+0-9_.eE]{3,}", rb"\1 = 7", data)


def test_fuzzed_study_files_fail_cleanly_or_give_checked_answers():
    tally = Tally("studies")

    @FUZZ
    @given(study_files())
    def check(data):
        d, work = _workdir()
        with d:
            model = work / "m.toml"
            model.write_text(PAPER_TEXT, encoding="utf-8")
            study = work / "s.toml"
            study.write_bytes(data)
            table = work / "t.csv"
            tally.add(attempt(["sweep", str(model), str(study), "-o", str(table), "--limit", "3", "--workers", "1"]),
                      lambda r: converged_rows_finite(table), data)

    check()
    tally.finish()


# -- command lines --------------------------------------------------------------------------------

_PLAIN = st.floats(0.01, 2000).map(lambda x: f"{x:.4g}")
ARG_NUMBERS = st.one_of(_PLAIN, _PLAIN, st.sampled_from(EXTREME_NUMBERS + ["abc", "", " 5", "1,2", "-"]),
                        st.floats(allow_nan=True, allow_infinity=True).map(repr), st.integers(-10, 10**6).map(str))
MODEL_PATHS = [str(MODELS / "shangguan2011.toml"), str(MODELS / "transverse_3mount_measured.toml"),
               str(MODELS / "longitudinal_4mount.toml")]


@st.composite
def frequency_lists(draw) -> str:
    """A list or START:STOP:STEP: mostly plain, sometimes any numbers."""
    numbers = ARG_NUMBERS if draw(_rarely) or draw(_rarely) else _PLAIN
    if draw(st.booleans()):
        return ",".join(draw(st.lists(numbers, min_size=1, max_size=4)))
    start, stop, step = (draw(numbers) for _ in range(3))
    if numbers is _PLAIN:  # a range of at most a few hundred values
        start, stop, step = sorted([start, stop], key=float) + [f"{(float(stop) + float(start)) / 200 + 0.1:.4g}"]
    return f"{start}:{stop}:{step}"


@st.composite
def command_lines(draw, out: str) -> list[str]:
    """Random flags and values for solve, modes, frf, sweep --limit and fit-curve: valid
    choices mostly, a wrong one now and then."""
    def pick(valid: list[str], wrong: list[str]) -> str:
        return draw(st.sampled_from(wrong if draw(_rarely) else valid))

    cmd = draw(st.sampled_from(["solve", "modes", "frf", "sweep", "fit-curve"]))
    out = f"{out}{draw(st.integers(0, 10**9))}"
    argv = [cmd]
    if cmd == "fit-curve":
        argv.append(str(MODELS / "curves" / draw(st.sampled_from(sorted(CURVES)))))
        for flag, valid, wrong in (("--direction", ["translational", "rotational"], ["x", ""]),
                                   ("--zero", ["subtract", "strict"], [""]),
                                   ("--branch", ["mean", "loading", "unloading"], ["no"])):
            if draw(st.booleans()):
                argv += [flag, pick(valid, wrong)]
        return argv
    if cmd == "sweep":
        argv += [pick(MODEL_PATHS[:1], MODEL_PATHS[1:]),
                 str(MODELS / "studies" / draw(st.sampled_from(["shangguan2011_lhs.toml", "shangguan2011_tolerances.toml"]))),
                 "-o", out + ".csv", "--limit", pick(["1", "2"], ["0", "-1", "x", "1e3"]), "--workers", "1"]
        if draw(st.booleans()):
            argv += ["--chunk", pick(["1", "2", "50"], ["0", "-3", "1e9", "x"])]
        return argv
    argv.append(draw(st.sampled_from(MODEL_PATHS)))
    if draw(st.booleans()):
        argv += ["--kinematics", pick(["paper", "exact"], ["exactly"])]
    if draw(st.booleans()):
        argv += ["--case", pick(["typical1", "large_torque", "lateral", "bump_3g"], ["nope", ""])]
    if cmd != "frf" and draw(st.booleans()):
        argv += ["--strut", pick(["generic", "simplified"], ["rigid"])]
    if draw(st.booleans()):
        argv += ["--rotational", pick(["all", "strut-mount1", "none"], ["half"])]
    if cmd == "solve" and draw(st.booleans()):
        argv += ["--method", pick(["newton", "range-iteration"], ["bisection"])]
    if cmd in ("modes", "frf") and draw(st.booleans()):
        argv += ["--strut-mass", draw(ARG_NUMBERS)]
    if cmd in ("modes", "frf") and draw(st.booleans()):
        argv.append("--no-dynamic")
    if cmd == "frf":
        load = draw(st.sampled_from(["--force", "--moment", "--inline4", "--torque-pulse"]))
        argv += [load] + [draw(ARG_NUMBERS) for _ in range(2 if load == "--torque-pulse" else 3)]
        if draw(st.booleans()):
            argv += ["--frequencies", draw(frequency_lists())]
        else:
            argv += ["--rpm", draw(frequency_lists()), "--order", draw(ARG_NUMBERS)]
    argv += ["--format", pick(["text", "json", "csv"], ["xml"])]
    if draw(_rarely):
        argv += ["-o", draw(st.sampled_from([out, "", "/dev/full", "/nonexistent/x.txt", MODEL_PATHS[0]]))]
    return argv


def test_fuzzed_command_lines_fail_cleanly_or_give_checked_answers():
    tally = Tally("command lines")

    def balance(run: Run) -> int:
        if run.argv[0] != "solve" or "--method" in run.argv or "--case" in run.argv or "-o" in run.argv:
            return 0
        kin = run.argv[run.argv.index("--kinematics") + 1] if "--kinematics" in run.argv else "paper"
        strut = run.argv[run.argv.index("--strut") + 1] if "--strut" in run.argv else "generic"
        if "--rotational" in run.argv:
            return 0
        return check_balance(Path(run.argv[1]), kin, strut)

    with tempfile.TemporaryDirectory(prefix="pms-fuzz-") as d:
        @FUZZ
        @given(command_lines(str(Path(d) / "out")))
        def check(argv):
            tally.add(attempt(argv), balance)

        check()
    tally.finish()
