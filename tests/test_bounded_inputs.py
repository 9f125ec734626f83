"""Inputs that ask for unbounded work or lie far outside any powertrain: each is refused at
once with one line on stderr (exit status 2) naming the file, the key or the argument and
the value, or its result is flagged as what it is.  Run through ``pms.cli.main.main`` in the test
process (what ``pms`` runs); a special file that could block is read in a subprocess with a
timeout, so that a regression fails instead of hanging the suite."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from pms.cli.main import main
from pms_analytic.model.model import LIMITS
from pms_analytic.model.reader import MAX_TEXT_BYTES, parse_model

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "models" / "shangguan2011.toml"
PAPER_TEXT = PAPER.read_text(encoding="utf-8")

#: one mount carries everything: a moment of 1000 N m on 1 N m/deg turns it 1000 deg in the
#: paper kinematics (linear curves: an exact answer of eq 29)
ONE_MOUNT = """
[powertrain]
mass = 100.0
cg = [0.0, 0.0, 0.0]
inertia = [5.0, 5.0, 5.0, 0.0, 0.0, 0.0]

[[mount]]
name = "only"
position = [0.0, 0.0, 0.0]
translational = { u = { linear = 100 }, v = { linear = 100 }, w = { linear = 100 } }
rotational = { u = { linear = 1 }, v = { linear = 1 }, w = { linear = 1 } }

[[load_case]]
name = "twist"
moment = [0, 0, MOMENT]
"""


def run(capsys, *argv) -> tuple[int, str, str]:
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def one_line(rc: int, err: str) -> str:
    assert rc == 2, err
    assert err.count("\n") == 1 and err.startswith("error: ") and "Traceback" not in err, err
    return err


def write(tmp_path: Path, text: str, name: str = "m.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


# -- item 7: special and huge files ----------------------------------------------------------------

def _pms(*argv, timeout: float = 60) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "pms.cli.main", *map(str, argv)], capture_output=True, text=True,
                          timeout=timeout, env=env, cwd=ROOT, check=False)


def test_a_model_that_is_a_fifo_is_refused_without_waiting(tmp_path):
    fifo = tmp_path / "m.toml"
    os.mkfifo(fifo)
    r = _pms("solve", fifo)  # no writer: a blocking open would wait forever
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr == f"error: {fifo}: not a regular file (a FIFO); give the path of a file\n"


def test_a_curve_file_that_is_a_fifo_or_dev_zero_is_refused(tmp_path):
    fifo = tmp_path / "w.csv"
    os.mkfifo(fifo)
    for target, kind in ((fifo, "a FIFO"), ("/dev/zero", "a character device")):
        text = PAPER_TEXT.replace(
            "translational.w = { stiffness = [800, 300, 60, 300, 800], tuning = [-14, -9, 2, 5] }",
            f'translational.w = {{ file = "{target}" }}', 1)
        assert text != PAPER_TEXT
        r = _pms("solve", write(tmp_path, text))
        assert r.returncode == 2, r.stderr
        assert r.stderr.count("\n") == 1
        assert f"translational.w.file: {target}: not a regular file ({kind})" in r.stderr


def test_a_study_file_that_is_a_device_is_refused(capsys):
    rc, _, err = run(capsys, "sweep", PAPER, "/dev/zero", "--limit", "1")
    assert one_line(rc, err) == "error: /dev/zero: not a regular file (a character device); give the path of a file\n"


def test_a_file_larger_than_the_limit_is_refused_before_it_is_read(tmp_path, capsys):
    big = tmp_path / "m.toml"
    with open(big, "wb") as fh:  # sparse: nothing is written but the size
        fh.truncate(MAX_TEXT_BYTES + 1)
    rc, _, err = run(capsys, "solve", big)
    assert one_line(rc, err) == (f"error: {big}: 32.0 MiB is larger than 32 MiB, the limit of a model, study or "
                                 "curve file\n")


def test_a_directory_still_reads_is_a_directory(tmp_path, capsys):
    rc, _, err = run(capsys, "solve", tmp_path)
    assert one_line(rc, err) == f"error: {tmp_path}: cannot read the file: Is a directory\n"


def test_animate_refuses_a_million_frames_at_once(capsys, tmp_path):
    out = tmp_path / "a.gif"
    rc, _, err = run(capsys, "animate", PAPER, "--mode", "1", "--frames", "1000000", "-o", out)
    one_line(rc, err)
    assert "--frames 1000000: would take about 8 days to draw (0.7 s a frame) and about 1500 GB of memory" in err
    assert "the limit is 1000 frames (--max-frames N raises it)" in err
    assert not out.exists()
    rc, _, err = run(capsys, "animate", PAPER, "--mode", "1", "--frames", "20", "--max-frames", "10", "-o", out)
    assert "the limit is 10 frames" in one_line(rc, err)


# -- item 9: extreme but finite numbers -------------------------------------------------------------

def test_a_value_nested_1000_deep_is_malformed_toml(tmp_path, capsys):
    path = write(tmp_path, PAPER_TEXT.replace("mass = 66.48", "mass = " + "[" * 1000 + "]" * 1000))
    rc, _, err = run(capsys, "solve", path)
    assert one_line(rc, err) == (f"error: {path}: malformed TOML: arrays or tables nested too deeply "
                                 "(hundreds of levels)\n")


def test_a_value_nested_a_few_hundred_deep_is_cut_short(tmp_path, capsys):
    path = write(tmp_path, PAPER_TEXT.replace("mass = 66.48", "mass = " + "[" * 300 + "]" * 300))
    rc, _, err = run(capsys, "solve", path)
    assert one_line(rc, err) == f"error: {path}: powertrain.mass: must be a number, got {'[' * 57}...\n"


@pytest.mark.parametrize("old, new, message", [
    ("mass = 66.48", "mass = 5e-324", "powertrain.mass: must be at least 0.001 kg in magnitude, got 4.94066e-324"),
    ("mass = 66.48", "mass = 1e7", "powertrain.mass: must be at most 1e+06 kg in magnitude, got 1e+07"),
    ("gravity = 9.8", "gravity = 1e300", "model.gravity: must be at most 1000 m/s^2 in magnitude, got 1e+300"),
    ("inertia = [1.8, 1.3, 1.9, 0.0, 0.0, 0.0]", "inertia = [1e-300, 1e-300, 1e-300, 0.0, 0.0, 0.0]",
     "powertrain.inertia[0]: must be 0 or at least 1e-09 kg m^2 in magnitude, got 1e-300"),
    ("cg = [1203.96, 31.09, 373.2]", "cg = [1e200, 31.09, 373.2]",
     "powertrain.cg[0]: must be at most 100000 mm in magnitude, got 1e+200"),
    ("force = [0, 1954.5, 0]", "force = [0, 1e308, 0]",
     "load_case 'typical1' force[1]: must be at most 1e+09 N in magnitude, got 1e+308"),
    ("translational.v = { stiffness = [15, 15, 15, 15, 15], tuning = [-6, -3, 3, 6] }",
     "translational.v = { stiffness = [15, 15, 5e-324, 15, 15], tuning = [-6, -3, 3, 6] }",
     "mount 'engine' translational.v.stiffness[2]: must be 0 or at least 1e-09 N/mm in magnitude"),
    ("rotational.v = { stiffness = [0.2, 0.2, 0.2, 0.2, 0.2], tuning = [-20, -10, 10, 20] }",
     "rotational.v = { linear = 1e300 }",
     "mount 'engine' rotational.v.linear: must be at most 1e+09 N m/deg in magnitude, got 1e+300"),
    ("mass = 66.48", "mass = 1" + "0" * 400,
     "powertrain.mass: must be finite, got 1" + "0" * 56 + "...\n"),
], ids=["tiny mass", "huge mass", "gravity", "tiny inertia", "far cg", "huge load", "tiny stiffness",
        "huge rotational stiffness", "integer beyond double"])
def test_a_number_outside_the_physical_range_is_one_line(tmp_path, capsys, old, new, message):
    assert old in PAPER_TEXT
    path = write(tmp_path, PAPER_TEXT.replace(old, new, 1))
    rc, _, err = run(capsys, "modes", path)
    assert message in one_line(rc, err)
    assert "outside the physical range" in err or "must be finite" in err


@pytest.mark.parametrize("rows, message", [
    ("-1,-1e308\n0,0\n1,1e308\n", "the force at the point (-1, -1e+308) must be at most 1e+09 N in magnitude"),
    ("-1e300,-1\n0,0\n1,1\n", "the deflection at the point (-1e+300, -1) must be at most 100000 mm in magnitude"),
    ("-1e-300,-1\n0,0\n1,1\n", "the slope between deflections -1e-300 and 0 mm exceeds 1e+09 N/mm"),
], ids=["forces 1e308", "deflection 1e300", "slope"])
def test_extreme_csv_curves_are_refused_by_the_reader(tmp_path, capsys, rows, message):
    write(tmp_path, "deflection,force\n" + rows, "w.csv")
    text = PAPER_TEXT.replace(
        "translational.w = { stiffness = [800, 300, 60, 300, 800], tuning = [-14, -9, 2, 5] }",
        'translational.w = { file = "w.csv" }', 1)
    rc, _, err = run(capsys, "solve", write(tmp_path, text))
    assert "mount 'engine' translational.w.file: w.csv: " + message in one_line(rc, err)


def test_inline_points_have_the_same_range():
    text = PAPER_TEXT.replace("translational.v = { stiffness = [15, 15, 15, 15, 15], tuning = [-6, -3, 3, 6] }",
                              "translational.v = { points = [[-1, -2e9], [0, 0], [1, 2e9]] }", 1)
    with pytest.raises(ValueError, match=r"translational.v.points: the force at the point \(-1, -2e\+09\) must be at "
                                         r"most 1e\+09 N"):
        parse_model(text, "m.toml")


def test_the_limits_are_those_documented():
    doc = (ROOT / "docs" / "model-format.md").read_text(encoding="utf-8")
    for quantity, r in LIMITS.items():
        row = f"| {quantity} | {r.unit or '-'} | {r.smallest:g} | {r.largest:g} |"
        assert row in doc, row


@pytest.mark.parametrize("argv, message", [
    (["modes", PAPER, "--strut-mass", "1e-308"],
     "argument --strut-mass: must be at least 1e-06 kg in magnitude, got 1e-308 (the physical range of a strut mass)"),
    (["modes", PAPER, "--strut-mass", "1e-6"], "1e-06 kg is below 1e-07 of the powertrain's mass (66.48 kg"),
    (["frf", PAPER, "--force", "1", "0", "0", "--frequencies", "0:1e300:1e-300"],
     "argument --frequencies: '0:1e300:1e-300' gives more than 100000 values (at most 100000"),
    (["frf", PAPER, "--force", "1", "0", "0", "--frequencies", "0:1e300:1"],
     "argument --frequencies: '0:1e300:1' gives 1e+300 values (at most 100000"),
    (["frf", PAPER, "--force", "1", "0", "0", "--frequencies", "10,1e300"],
     "a frequency of 1e+300 Hz is above 1e+06 Hz"),
    (["frf", PAPER, "--moment", "0", "0", "1e308", "--frequencies", "10"],
     "argument --moment: must be at most 1e+09 N m in magnitude, got 1e+308"),
    (["frf", PAPER, "--torque-pulse", "100", "1", "--rpm", "1e300", "--order", "2"],
     "a frequency of 3.33e+298 Hz is above 1e+06 Hz"),
    (["frf", PAPER, "--inline4", "1e300", "40", "140", "--rpm", "1000"],
     "argument --inline4: M_REC_KG must be at most 1e+06 kg in magnitude, got 1e+300"),
    (["frf", ROOT / "models" / "longitudinal_4mount.toml", "--torque-pulse", "0", "0", "--frequencies", "236.9"],
     "--torque-pulse: the excitation is zero at every frequency (torque pulse 0 x 0 N m = 0 N m about the crank axis"),
    (["frf", PAPER, "--inline4", "0", "40", "140", "--rpm", "1000"], "--inline4: inline four: need a reciprocating mass > 0"),
], ids=["strut mass 1e-308", "strut mass vs powertrain", "step 1e-300", "count 1e300", "frequency 1e300",
        "moment 1e308", "rpm 1e300", "inline4 mass", "zero torque pulse (found by the fuzz: nan printed)",
        "zero inline4"])
def test_extreme_command_line_numbers_are_one_line(capsys, argv, message):
    rc, out, err = run(capsys, *argv)
    assert message in one_line(rc, err) and out == ""


def test_the_largest_accepted_moment_gives_finite_numbers(capsys):
    rc, out, err = run(capsys, "frf", PAPER, "--moment", "0", "0", "1e9", "--frequencies", "10", "--format", "csv")
    assert rc == 0, err
    values = [float(v) for v in out.splitlines()[1].split(",") if v]
    assert all(abs(v) < 1e300 for v in values)


# -- item 11: names ----------------------------------------------------------------------------------

@pytest.mark.parametrize("name, message", [
    ("torque_strut/mount1", ("mount[0].name: '/' is kept for a strut's mounts ('<strut>/mount1', '<strut>/mount2'): "
                             "name a mount or strut without it, got 'torque_strut/mount1'")),
    ("a/b", "mount[0].name: '/' is kept for a strut's mounts"),
    ("two\\nlines", "mount[0].name: must not hold a control character (a line break, a tab), got 'two\\nlines'"),
    ("next\\u0085line", "mount[0].name: must not hold a control character (a line break, a tab), got 'next\\x85line'"),
    ("para\\u2029graph", "mount[0].name: must not hold a control character (a line break, a tab), got"),
    ("x" * 101, "mount[0].name: must be at most 100 characters, got 101"),
])
def test_an_ordinary_mount_may_not_be_named_like_a_strut_mount(tmp_path, capsys, name, message):
    path = write(tmp_path, PAPER_TEXT.replace('name = "engine"', f'name = "{name}"', 1))
    rc, _, err = run(capsys, "solve", path)
    assert message in one_line(rc, err)


def test_a_strut_name_with_a_slash_is_refused():
    text = PAPER_TEXT.replace('name = "torque_strut"', 'name = "upper/strut"', 1)
    with pytest.raises(ValueError, match=r"strut\[0\].name: '/' is kept for a strut's mounts"):
        parse_model(text, "m.toml")


# -- paper kinematics far beyond small angles -----------------------------------------------------------

def test_a_thousand_degree_paper_answer_has_an_exit_status_of_its_own(tmp_path, capsys):
    path = write(tmp_path, ONE_MOUNT.replace("MOMENT", "1000"))
    rc, out, err = run(capsys, "solve", path, "--format", "json")
    assert rc == 6, err
    assert '"converged": true' in out and '"small_angle_exceeded": true' in out
    assert err == (f"warning: {path}: load case 'twist': a body turns 1000.0 deg, more than 10 times the small-angle "
                   "range of the paper kinematics: the answer is not meaningful; use --kinematics exact "
                   "(exit status 6)\n")


@pytest.mark.parametrize("moment, status", [("50", 0), ("99", 0), ("101", 6)])
def test_the_small_angle_exit_status_starts_at_ten_times_the_range(tmp_path, capsys, moment, status):
    rc, _, err = run(capsys, "solve", write(tmp_path, ONE_MOUNT.replace("MOMENT", moment)))
    assert rc == status, err
    assert ("more than 10 times the small-angle range" in err) == (status == 6)


# -- found by the fuzz in files of other parts ---------------------------------------

def test_a_study_nested_1000_deep_is_malformed_toml(tmp_path, capsys):
    study = write(tmp_path, '[study]\nmethod = "lhs"\nsamples = 3\nx = ' + "[" * 1000 + "]" * 1000 + "\n", "s.toml")
    rc, _, err = run(capsys, "sweep", PAPER, study, "-o", tmp_path / "t.csv")
    assert one_line(rc, err) == f"error: {study}: malformed TOML: arrays or tables nested too deeply (hundreds of levels)\n"


def test_a_parameter_name_with_a_line_break_is_refused_in_one_line(tmp_path, capsys):
    study = write(tmp_path, '[study]\nmethod = "corners"\n[[parameter]]\nname = "a\\u0085b"\n'
                            'target = "engine.translational.u"\nangle = [-5.0, 5.0]\n', "s.toml")
    rc, _, err = run(capsys, "sweep", PAPER, study, "-o", tmp_path / "t.csv")
    assert len(err.splitlines()) == 1 and rc == 2, err


def _capped_pms(*argv, timeout: float) -> subprocess.CompletedProcess:
    import resource

    def cap():  # 1 GiB of address space: a read without end fails instead of filling the machine
        resource.setrlimit(resource.RLIMIT_AS, (1 << 30, 1 << 30))

    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "pms.cli.main", *map(str, argv)], capture_output=True, text=True,
                          timeout=timeout, env=env, cwd=ROOT, preexec_fn=cap, check=False)


@pytest.mark.parametrize("special", ["fifo", "/dev/zero"])
def test_fit_curve_refuses_a_special_file(tmp_path, special):
    path = tmp_path / "w.csv" if special == "fifo" else Path(special)
    if special == "fifo":
        os.mkfifo(path)
    r = _capped_pms("fit-curve", path, timeout=4)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "not a regular file" in r.stderr, r.stderr[-300:]


def test_fit_curve_refuses_forces_outside_the_physical_range(tmp_path, capsys):
    import signal

    def ring(signum, frame):
        raise TimeoutError("fit-curve took more than 3 s")

    csv = write(tmp_path, "deflection,force\n-20,-1e+302\n-5,-6e+300\n0,0\n5,7e+300\n20,1e+302\n", "w.csv")
    old = signal.signal(signal.SIGALRM, ring)
    signal.alarm(3)
    try:
        rc, _, err = run(capsys, "fit-curve", csv)
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
    assert "the force at the point (-20, -1e+302) must be at most 1e+09 N" in one_line(rc, err)


@pytest.mark.parametrize("target, scale, message", [
    ("engine.translational.w", "[1e-300, 1e300]", "at 1e-300 the stiffness must be 0 or at least 1e-09 N/mm"),
    ("powertrain.mass", "[0.5, 1e300]", "at 1e+300 the mass must be at most 1e+06 kg"),
    ("loads", "[1e-3, 1e12]", "at 1e+12 the force must be at most 1e+09 N"),
])
def test_a_study_scale_that_leaves_the_physical_range_is_refused_before_solving(tmp_path, capsys, target, scale,
                                                                               message):
    study = write(tmp_path, f'[study]\nmethod = "lhs"\nsamples = 3\n[[parameter]]\nname = "p"\ntarget = "{target}"\n'
                            f"scale = {scale}\n", "s.toml")
    rc, _, err = run(capsys, "sweep", PAPER, study, "-o", tmp_path / "t.csv")
    assert "parameter 'p' scale: " in one_line(rc, err) and message in err
    assert not (tmp_path / "t.csv").exists()
