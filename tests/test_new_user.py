"""What a new user hit: their own model (tests/new_user_model.py: 160 kg transverse
four-cylinder, three mounts and a rear strut, rig files) through every command, as they ran
it.  Each test names what went wrong before."""

from __future__ import annotations

import dataclasses
import json
import re
from pathlib import Path

import numpy as np
import pytest

from . import new_user_model as nu
from pms_analytic.statics.analysis import analyse
from pms_analytic.model.curves import five_range
from pms_analytic.model.design import apply_design
from pms_analytic.model.options import Options
from pms_analytic.model.reader import read_model
from pms_analytic.model.study import parse_study
from tests.conftest import run_pms

ROOT = Path(__file__).resolve().parents[1]


def pms(*args, cwd=None):
    """``pms`` as the user ran it (in the test process: ``run_pms`` of tests/conftest.py, with
    RuntimeWarnings as errors): (exit status, stdout, stderr); never a traceback or a warning."""
    rc, out, err = run_pms(*args, cwd=cwd, runtime_warnings_are_errors=True)
    assert "Warning" not in err, err
    return rc, out, err


@pytest.fixture
def user(tmp_path) -> Path:
    return nu.write(tmp_path)


def assert_same(a, b, path="model", rel=0.0):
    """Every field of two model objects equal (floats within ``rel``), recursively; the
    model's ``source`` (the file name) aside."""
    if dataclasses.is_dataclass(a):
        assert type(a) is type(b), path
        for f in dataclasses.fields(a):
            if f.name == "source" or (f.name == "measured" and rel):
                continue
            assert_same(getattr(a, f.name), getattr(b, f.name), f"{path}.{f.name}", rel)
    elif isinstance(a, (tuple, list)):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            assert_same(x, y, f"{path}[{i}]", rel)
    elif isinstance(a, (np.ndarray, float)) and not isinstance(a, bool):
        if rel:
            np.testing.assert_allclose(a, b, rtol=rel, atol=1e-9, err_msg=path)  # SI: N, m, N/m
        else:
            np.testing.assert_array_equal(a, b, err_msg=path)
    else:
        assert a == b, path


def assert_same_answers(m1, m2, rel=0.0):
    for opts in (Options(), Options(kinematics="exact")):
        a, b = analyse(m1, options=opts), analyse(m2, options=opts)
        for ca, cb in zip(a.cases, b.cases):
            np.testing.assert_allclose(ca.cg_translation_mm, cb.cg_translation_mm, rtol=rel, atol=1e-12 if rel else 0)
            for ma, mb in zip(ca.mounts, cb.mounts):
                np.testing.assert_allclose(ma.force_N, mb.force_N, rtol=rel, atol=1e-9 if rel else 0)


STUDY = '''[study]
seed = 4

[[parameter]]
name = "eu"
target = "engine.translational.u"
scale = [0.8, 1.2]

[[parameter]]
name = "fz"
target = "front.position.z"
offset = [-5, 5]

[objective]
maximize = "min_decoupling_percent"
'''


def optimize(user, study_text, tmp_path):
    study = tmp_path / "study.toml"
    study.write_text(study_text)
    out = tmp_path / "opt" / "best.toml"
    out.parent.mkdir()
    rc, text, err = pms("optimize", user, study, "--format", "json", "--generations", 2, "--popsize", 3,
                        "--workers", 1, "--write-model", out)
    assert rc in (0, 4), err
    d = json.loads(text)
    model = read_model(user)
    st = parse_study(study_text, model, sampled=False)
    edited = apply_design(model, st.parameters, [d["parameters"][p.name] for p in st.parameters])
    return out, edited


def test_write_model_keeps_every_key_and_reads_back_to_the_edited_model(user, tmp_path):
    """Before: every loss_factor dropped, rig curves inlined (file, zero, branch lost)."""
    out, edited = optimize(user, STUDY, tmp_path)
    text = out.read_text()
    assert text.count("loss_factor = ") == 4  # 4 in the file, 4 written
    # the unchanged rig curves are referenced (relative to the written file), with their keys
    assert 'translational.w = { file = "../rig/engine_w.csv", interpolation = "pchip", zero = "subtract" }' in text
    assert 'translational.w = { file = "../rig/transmission_w_loop.csv", branch = "mean", zero = "subtract" }' in text
    assert 'translational.w = { file = "../rig/front_w_falling.csv" }' in text
    assert "points = " not in text and "the design changed" not in text
    assert 'description = "three mounts and a rear strut, rig curves"' in text
    assert "direction_angles = [[0, 90, 90], [90, 20, 70], [90, 110, 20]]" in text  # as the file wrote it
    back = read_model(out)
    assert_same(back, edited, rel=1e-12)  # every field; what the design changed to the round-off of the units
    for part in ("powertrain", "struts", "load_cases", "requirements", "gravity", "name"):
        assert_same(getattr(back, part), getattr(edited, part), part)  # what it left alone: exactly
    assert_same(back.mounts[1], edited.mounts[1], "transmission")
    assert_same(back.mounts[0].translational[1:], edited.mounts[0].translational[1:], "engine v, w")
    assert_same_answers(back, edited, rel=1e-9)
    def damping(model):  # pms frf's "Damping" block: which damping each mount uses
        rc, frf, err = pms("frf", model, "--force", 0, 0, 100, "--frequencies", "10,20")
        assert rc == 0, err
        lines = frf.splitlines()
        start = next(i for i, line in enumerate(lines) if line.startswith("Damping"))
        return lines[start: next(i for i in range(start, len(lines)) if lines[i].startswith("Modes"))]

    used = damping(out)
    assert sum("translational structural (loss factor)" in line for line in used) == 4
    assert used == damping(user)  # the written model's frf damps as the user's


def test_write_model_says_when_the_design_changed_a_measured_curve(user, tmp_path):
    study = STUDY.replace('target = "engine.translational.u"', 'target = "engine.translational.w"')
    out, edited = optimize(user, study, tmp_path)
    text = out.read_text()
    assert re.search(r"# translational\.w: the design changed this measured curve \(file = \"rig/engine_w.csv\", "
                     r"interpolation = \"pchip\", zero = \"subtract\"\): written as the points of its law", text)
    assert 'translational.w = { file = "../rig/transmission_w_loop.csv", branch = "mean", zero = "subtract" }' in text
    back = read_model(out)
    assert_same(back, edited, rel=1e-9)  # the inlined points: to the round-off of mm <-> m (a cubic's c3 on 0.2 mm: 3e-12)
    assert_same(back.mounts[1:], edited.mounts[1:], "mounts")  # the others: exactly
    assert_same_answers(back, edited, rel=1e-9)


def fit_line(out: str) -> str:
    return next(line for line in out.splitlines() if line.startswith("{ stiffness"))


def test_a_file_recorded_with_falling_deflection_is_one_branch(user, tmp_path):
    """Before: "the deflections rise to 10 (line 3) and then fall: a loading/unloading loop"."""
    falling = user.parent / "rig" / "front_w_falling.csv"
    rising = tmp_path / "rising.csv"
    lines = falling.read_text().splitlines()
    rising.write_text("\n".join([lines[0]] + lines[1:][::-1]) + "\n")
    rc, out_f, err = pms("fit-curve", falling, "--zero", "subtract")
    assert rc == 0, err
    rc, out_r, _ = pms("fit-curve", rising, "--zero", "subtract")
    assert fit_line(out_f) == fit_line(out_r) and "37 points from -10 to 8 mm" in out_f
    law_f = read_model(user).mounts[2].translational[2]
    (tmp_path / "m2.toml").write_text(user.read_text().replace("rig/front_w_falling.csv", str(rising)))
    law_r = read_model(tmp_path / "m2.toml").mounts[2].translational[2]
    assert law_f == law_r  # the model reads it as the same curve
    # a loop recorded falling first is a loop (its rising branch is still the rising deflection)
    loop = tmp_path / "loop.csv"
    loop.write_text("d,f\n4,80\n2,20\n0,-10\n-2,-50\n0,0\n2,40\n4,80\n")
    rc, out, err = pms("fit-curve", loop)
    assert rc == 2 and "the deflections fall to -2 (line 5) and then rise: a loop" in err
    rc, out, err = pms("fit-curve", loop, "--branch", "rising")
    assert rc == 0 and "4 points from -2 to 4 mm" in out
    # the older name of the rising branch still works
    assert fit_line(pms("fit-curve", loop, "--branch", "loading")[1]) == fit_line(out)


LAW = five_range((900.0, 400.0, 150.0, 450.0, 1000.0), (-14.0, -6.0, 4.0, 9.0))


def noisy_file(path: Path, offset: float = 0.0, sep: str = ",", comma: bool = False) -> Path:
    rng = np.random.default_rng(11)
    x = np.round(np.arange(-21.0, 15.0 + 1e-9, 0.25), 10)
    f = np.array([LAW.force(v) for v in x]) + offset + rng.uniform(-0.5, 0.5, x.size)
    rows = [f"{a:g}{sep}{b:.2f}" for a, b in zip(x, f)]
    path.write_text(f"deflection{sep}force\n" + "\n".join(r.replace(".", ",") if comma else r for r in rows) + "\n")
    return path


def printed(out: str) -> tuple[np.ndarray, np.ndarray]:
    k, t = re.search(r"stiffness = \[(.*)\], tuning = \[(.*)\]", out).groups()
    return np.array(k.split(", "), float), np.array(t.split(", "), float)


def test_fit_curve_on_noisy_data_fits_through_the_noise(tmp_path):
    """Before: +-0.5 N noise on +-10 kN refused ("it gives 0.43 at 0")."""
    assert abs(LAW.force(-21.0)) > 10000
    rc, out, err = pms("fit-curve", noisy_file(tmp_path / "n.csv"))
    assert rc == 0, err
    k, t = printed(out)
    np.testing.assert_allclose(k, LAW.slopes, rtol=5e-3)
    np.testing.assert_allclose(t, LAW.breakpoints, atol=0.02)
    v, se = map(float, re.search(r"F\(0\) of the data: (\S+) \+- (\S+) N", out).groups())
    assert abs(v) < 5 * se and se < 0.5  # noise, not an offset
    # European exports: ';' with decimal commas, and tabs, read as the same numbers
    for name, sep, comma in (("semi.csv", ";", True), ("tab.csv", "\t", True), ("tabdot.csv", "\t", False)):
        rc, other, err = pms("fit-curve", noisy_file(tmp_path / name, sep=sep, comma=comma))
        assert rc == 0 and fit_line(other) == fit_line(out), err


def test_an_offset_the_noise_cannot_explain_is_refused_and_subtracted_from_a_local_fit(tmp_path):
    path = noisy_file(tmp_path / "off.csv", offset=3.0)
    rc, out, err = pms("fit-curve", path)
    assert rc == 2 and len(err.splitlines()) == 1
    assert re.search(r"more than 5\.\d+ standard errors from 0 \(noise alone goes that far in 0\.0001 of files: "
                     r"Student's t, 15 degrees of freedom\): an offset the noise cannot explain", err), err
    assert "--zero subtract" in err
    rc, out, err = pms("fit-curve", path, "--zero", "subtract")
    assert rc == 0, err
    v, se = map(float, re.search(r"zero offset removed: F\(0\) = (\S+) \+- (\S+) N \(a local fit of the (\d+)", out)
                .groups()[:2])
    assert abs(v - 3.0) < 3 * se and se < 0.3  # the local fit: not the one noisy point at 0
    k, _ = printed(out)
    np.testing.assert_allclose(k, LAW.slopes, rtol=5e-3)


def test_a_range_with_too_few_points_is_warned_about(tmp_path):
    """Before: three points on one 100 N/mm line gave k4 = 7 and k5 = 2.75 without a word."""
    path = tmp_path / "three.csv"
    path.write_text("d,f\n-1,-100\n0,0\n1,100\n")
    rc, out, err = pms("fit-curve", path)
    assert rc == 0
    warned = [line for line in err.splitlines() if line.startswith("warning: ")]
    assert len(warned) == 5 and all("is not determined by the data" in w for w in warned)
    assert any(re.search(r"range 4 \(c to d\) holds (no point|1 point): k4 = ", w) for w in warned)
    rc, out, err = pms("fit-curve", noisy_file(tmp_path / "n.csv"))
    assert rc == 0 and "warning" not in err  # every range of a well-sampled curve holds points


def test_the_loop_plot_shows_both_branches_and_the_mean(user, tmp_path, monkeypatch):
    from pms import plots
    from pms.cli.main import main

    seen = {}

    def spy(x, f, fitted, title, x_unit="mm", f_unit="N", branches=None, label="measured points"):
        seen.update(branches=branches, label=label, n=len(x))
        return b"\x89PNG fake"

    monkeypatch.setattr(plots, "curve_fit", spy)
    loop = user.parent / "rig" / "transmission_w_loop.csv"
    assert main(["fit-curve", str(loop), "--zero", "subtract", "--branch", "mean", "--plot",
                 str(tmp_path / "p.png")]) == 0
    assert set(seen["branches"]) == {"rising deflection", "falling deflection"}
    assert seen["label"] == "the mean of the branches"
    rise, fall = seen["branches"]["rising deflection"], seen["branches"]["falling deflection"]
    assert len(rise) == len(fall) == 57 and np.all(np.diff(rise[:, 0]) > 0) and np.all(np.diff(fall[:, 0]) > 0)
    assert np.all(rise[1:-1, 1] > fall[1:-1, 1])  # the hysteresis: rising above falling


def test_simplified_strut_solves_and_names_the_requirements_that_do_not_apply(user):
    """Before: exit 2, "requirements: mount 'rear_strut/mount2'..." and no results."""
    rc, out, err = pms("solve", user, "--strut", "simplified")
    assert rc == 0 and not err
    assert "Load case reverse_max" in out and "rear_strut " in out
    assert ("Not checked under --strut simplified (the simplified strut model has no such mount; the exit status is "
            "as if they were absent): travel rear_strut/mount2 u") in out
    assert "travel engine w" in out
    rc, out, err = pms("solve", user, "--strut", "simplified", "--format", "json")
    d = json.loads(out)
    assert rc == 0 and d["requirements_not_applicable"] == ["travel rear_strut/mount2 u"]
    assert {r["requirement"] for r in d["requirements"]} == {"travel engine w", "frequency mode 1"}


def test_pms_solve_says_where_paper_and_exact_kinematics_part(user):
    """Before: paper differed from exact by 2 mm with no word."""
    from pms.checks.statics import largest
    from pms_analytic.model import tolerances as tol

    rc, out, err = pms("solve", user)
    assert rc == 0, err
    line = next(l for l in out.splitlines() if l.startswith("Kinematics:"))
    model = read_model(user)
    paper, exact = analyse(model), analyse(model, options=Options(kinematics="exact"))
    over = []
    for cp, ce in zip(paper.cases, exact.cases):
        d = largest(cp, ce)
        # independently: the largest |difference| over the CG and every mount deflection
        mm = max(np.abs(np.subtract(cp.cg_translation_mm, ce.cg_translation_mm)).max(),
                 *(np.abs(np.subtract(a.deflection_mm, b.deflection_mm)).max() for a, b in zip(cp.mounts, ce.mounts)))
        assert d.mm == pytest.approx(mm, rel=1e-12)
        if d.exceeds(tol.PAPER_EXACT_MM, tol.PAPER_EXACT_DEG):
            over.append(cp.name)
            assert f"{cp.name} ({d.mm:.3g} mm in {d.mm_where}," in line
        else:
            assert f"{cp.name} (" not in line
    assert set(over) == {"drive_max", "reverse_max"} and "--kinematics exact" in line
    rc, out, err = pms("solve", user, "--kinematics", "exact")
    assert rc == 0 and "Kinematics:" not in out
    rc, out, err = pms("solve", user, "--format", "json")
    check = json.loads(out)["kinematics_check"]
    assert check["tolerance_mm"] == tol.PAPER_EXACT_MM
    assert [c["case"] for c in check["cases"] if c["exceeds"]] == over


def test_crosscheck_names_the_paper_exact_quantity_and_the_inverse_unit(user):
    rc, out, err = pms("crosscheck", user, "--case", "reverse_max")
    assert rc == 0, err
    assert "inverse at exact N, N m" in out and "paper-exact mm (where) / deg (where)" in out
    row = next(l for l in out.splitlines() if l.startswith("reverse_max"))
    assert re.search(r"\d\.\d{3} \(front u\) / \d\.\d{3} \(rear_strut/mount1 rv\)", row), row


def test_the_sweep_summary_explains_decoupling_above_100_percent():
    from pms.studies.sweep import DESIGN_METRICS, summary_notes

    high = np.full(len(DESIGN_METRICS), 50.0)
    assert summary_notes(DESIGN_METRICS, high) == []
    high[DESIGN_METRICS.index("decoupling_mode5_percent")] = 100.6
    (note,) = summary_notes(DESIGN_METRICS, high)
    assert note.startswith("Note: decoupling_mode5_percent above 100 %: with products of inertia")
    # where it is printed: under the summary's table of outputs
    from types import SimpleNamespace

    from pms.studies.summary import Summary, summary_text

    s = Summary(list(DESIGN_METRICS), [], 1)
    s.add(0, np.zeros((2, 1)), np.vstack([high, high - 1.0]), np.zeros((2, 0), bool), np.ones(2, bool),
          np.ones(2, bool), 0)
    text = summary_text(s, SimpleNamespace(method="grid", seed=0, parameters=[]), Options(), 2, 1, [])
    lines = text.splitlines()
    row = next(i for i, line in enumerate(lines) if line.startswith("decoupling_mode5_percent"))
    assert "100.6" in lines[row] and lines[-1] == note and row < len(lines) - 1


def test_validate_names_the_folders_given(user, tmp_path, monkeypatch):
    """Before: "from the models in `models/`" and `models/fwd_i4.toml` for --models elsewhere.
    (The whole report of this model takes minutes of MuJoCo runs: here every section but the
    names is left empty; the command, its arguments and the writing are the user's.)"""
    from pms.report import validation as report
    from pms.cli.main import main

    monkeypatch.setattr(report, "run_model", lambda path: report.ModelRun(path.stem, path, read_model(path), "", {}))
    for name in ("_measured_section", "_cg_tables", "_mount_tables", "_crosscheck_table"):
        monkeypatch.setattr(report, name, lambda run: [])
    monkeypatch.setattr(report.report_modes, "modes_section", lambda run: [])
    monkeypatch.setattr(report.report_vibration, "vibration_section", lambda run: [])
    monkeypatch.setattr(report, "figures", lambda run: {})
    monkeypatch.setattr(report, "failures", lambda runs: [])  # nothing compared here: nothing fails
    models, out = user.parent, tmp_path / "report_here"
    assert main(["validate", "--out", str(out), "--models", str(models)]) == 0
    text = (out / "report.md").read_text()
    assert f"from the models in `{models}/`" in text and f"`{models}/i4.toml`" in text
    assert "`models/" not in text


def bad_model(tmp_path: Path, curve: str) -> Path:
    path = nu.write(tmp_path)
    path.write_text(path.read_text().replace('{ file = "rig/front_w_falling.csv" }', curve))
    return path


def test_a_file_that_is_not_a_csv_is_described_not_quoted(tmp_path):
    """Before: a curve path to /etc/passwd quoted a whole line of it."""
    secret = tmp_path / "etc" / "passwd"
    secret.parent.mkdir()
    secret.write_text("root:x:0:0:root:/root:/bin/bash\ndaemon:x:1:1:daemon:/usr/sbin:/usr/sbin/nologin\n")
    m = bad_model(tmp_path, '{ file = "etc/passwd" }')
    rc, out, err = pms("solve", m)
    assert rc == 2 and len(err.splitlines()) == 1 and "daemon" not in err and "/bin/bash" not in err
    assert "etc/passwd: line 2: not a CSV of (deflection, force) numbers" in err
    rc, out, err = pms("fit-curve", secret)
    assert rc == 2 and "daemon" not in err and "not a CSV" in err
    long = tmp_path / "long.csv"
    long.write_text("d,f\n0,0\n1," + "9" * 20 + "x" * 60 + "\n")
    rc, out, err = pms("fit-curve", long)
    assert rc == 2 and "the force '" + "9" * 20 + "x" * 10 + "...' is not a number" in err and "x" * 11 not in err


def test_points_closer_than_the_resolution_and_underscored_numbers_are_refused(tmp_path):
    """Before: pchip on points 1e-300 apart warned and said "it gives inf at 0"; '1_0' read as 10."""
    m = bad_model(tmp_path, '{ points = [[-1, -100], [0, 0], [1e-300, 1e-298], [1, 100]], interpolation = "pchip" }')
    rc, out, err = pms("solve", m)
    assert rc == 2 and len(err.splitlines()) == 1
    assert "points[2]: the deflection 1e-300 is closer to 0.0 (points[1]) than 1e-09 of the data's " \
           "span" in err and "inf" not in err
    rig = tmp_path / "rig" / "u.csv"
    rig.write_text("d,f\n-1,-100\n0,0\n1_0,1000\n")
    m = bad_model(tmp_path, '{ file = "rig/u.csv" }')
    rc, out, err = pms("solve", m)
    assert rc == 2 and "rig/u.csv: line 4: the deflection '1_0' is not a number" in err
