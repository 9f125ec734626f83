"""What a new user hit, run as a user runs it: the ``pms`` command in a subprocess, checking
the exit status, the stream and that no traceback appears."""

import csv
import io
import json
import re
import subprocess
import sys

import numpy as np
import pytest

from pms_analytic.statics.analysis import analyse
from pms_analytic.model.model import ModelError
from pms_analytic.model.reader import parse_model
from pms_analytic.model.results import UnknownName
from tests.conftest import PAPER_MODEL, run_pms

PAPER_TEXT = PAPER_MODEL.read_text()
NO_CASES = PAPER_TEXT[:PAPER_TEXT.index("[[load_case]]")]


def pms(*args, cwd=None):
    """Run ``pms`` as a user would (in the test process: ``run_pms`` of tests/conftest.py);
    returns (exit status, stdout, stderr), never a traceback."""
    return run_pms(*args, cwd=cwd)


@pytest.fixture
def model_file(tmp_path):
    def write(text, name="m.toml"):
        path = tmp_path / name
        path.write_text(text)
        return path
    return write


def test_a_model_without_load_cases_solves_the_static_step(model_file):
    path = model_file(NO_CASES)
    rc, out, err = pms("solve", path)
    assert rc == 0 and "No load cases" in out and "CG sag 0.171, 0.009, -4.385 mm" in out
    rc, out, _ = pms("solve", path, "--format", "json")
    data = json.loads(out)
    assert rc == 0 and data["cases"] == [] and data["static"]["mounts"]
    rc, out, _ = pms("solve", path, "--format", "csv")
    assert rc == 0 and out.count("\n") == 1  # the header alone


def test_crosscheck_without_load_cases(model_file):
    path = model_file(NO_CASES)
    rc, out, _ = pms("crosscheck", path)
    assert rc == 0 and "0 cases: 0 compared" in out and "nothing to compare" in out


def _no_cases_models(tmp_path):
    """A folder with the four-mount model of models/ (no strut: the quickest report) without
    its load cases."""
    text = (PAPER_MODEL.parent / "longitudinal_4mount.toml").read_text()
    (tmp_path / "models").mkdir()
    (tmp_path / "models" / "m.toml").write_text(text[:text.index("[[load_case]]")])
    return tmp_path / "models"


def test_the_report_of_a_model_without_load_cases(tmp_path):
    """Every section of the report (the figures: below) with no load case: the static point
    alone."""
    import mujoco

    from pms.report.validation import render, run_model

    run = run_model(_no_cases_models(tmp_path) / "m.toml")
    text = render([run], mujoco.__version__, "models")
    for heading in ("CG displacement: every case", "Mounts, every case", "Cross-check against MuJoCo", "Modes",
                    "Vibration", "Figures"):
        assert re.search(rf"^### 1\.\d+ {heading}", text, re.M), heading
    assert "nan" not in text.lower().split()


@pytest.mark.slow
def test_validate_without_load_cases(tmp_path):
    models = _no_cases_models(tmp_path)
    rc, out, err = pms("validate", "--models", models, "--out", tmp_path / "out")
    assert rc == 0, err
    assert (tmp_path / "out" / "report.md").exists()
    assert len(list((tmp_path / "out").glob("m_*.png"))) == len(list((tmp_path / "out").iterdir())) - 1


def test_no_cases_from_python_solves_none():
    model = parse_model(PAPER_TEXT, "paper.toml")
    res = analyse(model, [])
    assert res.cases == () and res.static.mounts
    assert len(analyse(model).cases) == len(model.load_cases)


def test_an_unknown_case_lists_the_known_ones():
    res = analyse(parse_model(PAPER_TEXT, "paper.toml"), ["typical1", "lateral"])
    with pytest.raises(UnknownName, match="no solved load case 'nope' \\(known: typical1, lateral\\)"):
        res.case("nope")
    with pytest.raises(KeyError):  # an UnknownName is a KeyError
        res.case("typical2")
    with pytest.raises(ModelError, match="no load case 'nope'"):
        analyse(parse_model(PAPER_TEXT, "paper.toml"), ["nope"])


@pytest.mark.parametrize("value", ["inf", "nan", "-1", "0", "abc"])
def test_strut_mass_must_be_positive_and_finite(value):
    rc, _, err = pms("crosscheck", PAPER_MODEL, "--strut-mass", value)
    assert rc == 2 and err.startswith("error: ") and "--strut-mass" in err and err.count("\n") == 1


def test_version():
    rc, out, _ = pms("--version")
    assert rc == 0 and out.startswith("pms ")


def test_python_dash_m_pms_is_the_pms_command(tmp_path):
    """``python -m pms`` (what a user tries where the ``pms`` script is not on PATH) runs the
    command, as ``python -m pms.cli`` does."""
    runs = [subprocess.run([sys.executable, "-m", module, "--version"], capture_output=True, text=True, cwd=tmp_path,
                           timeout=60) for module in ("pms", "pms.cli")]
    assert [r.returncode for r in runs] == [0, 0] and runs[0].stdout == runs[1].stdout
    assert runs[0].stdout.startswith("pms ") and runs[0].stderr == ""


def test_help_states_the_defaults_and_explains_every_option():
    rc, out, _ = pms("solve", "--help")
    text = " ".join(out.split())
    assert rc == 0
    for phrase in ("(default: paper)", "(default: newton)", "(default: text)", "(default: generic)",
                   "(default: set I, 'all', for generic; 'none' for simplified)", "range-iteration: the paper's procedure",
                   "csv: one row per case and mount"):
        assert phrase in text, phrase
    rc, out, _ = pms("crosscheck", "--help")
    assert "(default: 1e-3 x the powertrain mass)" in " ".join(out.split())


def test_a_huge_load_is_flagged_extrapolated_in_both_kinematics(model_file):
    path = model_file(NO_CASES + '[[load_case]]\nname = "huge"\nforce = [0, 1e7, 0]\n')
    for kinematics in ("paper", "exact"):
        rc, out, _ = pms("solve", path, "--kinematics", kinematics, "--format", "json")
        case = json.loads(out)["cases"][0]
        assert case["flags"]["extrapolated"], kinematics
        beyond = [w for w in case["warnings"] if "beyond the curve's data" in w]
        # the engine's v curve: tuning points up to 6 mm, deflections of metres
        assert any(w.startswith("mount 'engine' translational.v: deflection") and "its last point is at 6 mm" in w
                   for w in beyond), beyond
    rc, out, _ = pms("solve", path, "--kinematics", "paper")
    assert "beyond the small-angle range" in out


def test_a_small_load_inside_the_data_is_not_flagged():
    text = NO_CASES + '[[load_case]]\nname = "small"\nforce = [0, 195.45, 0]\n'  # 0.3 g lateral
    res = analyse(parse_model(text, "paper.toml"))
    c = res.case("small")
    # every deflection within its curve's tuning points, so nothing is extrapolated
    assert max(abs(m.deflection_mm[1]) for m in c.mounts) < 3.0
    assert not c.extrapolated and not res.static.extrapolated
    assert not [w for w in c.warnings if "beyond" in w]


def test_an_absurd_mass_is_one_clear_line(model_file):
    path = model_file(PAPER_TEXT.replace("mass = 66.48", "mass = 1e308"))
    rc, out, err = pms("solve", path)
    assert rc == 2 and out == "" and err.count("\n") == 1
    # refused by the reader's physical range, before the static step could overflow
    assert "m.toml: powertrain.mass: must be at most 1e+06 kg in magnitude, got 1e+308" in err


def test_crosscheck_counts_what_it_could_not_compare():
    rc, out, _ = pms("crosscheck", PAPER_MODEL, "--rotational", "none", "--case", "typical1", "--case", "lateral")
    assert rc == 0
    assert "2 cases: 0 compared, 0 agree, 2 not comparable (ill-posed" in out and "NOTHING WAS CHECKED" in out
    assert "all agree" not in out


def test_csv_booleans_are_true_false():
    rc, out, _ = pms("solve", PAPER_MODEL, "--format", "csv", "--case", "typical1")
    rows = list(csv.DictReader(io.StringIO(out)))
    assert rc == 0 and {r["converged"] for r in rows} == {"true"}
    assert {r["extrapolated"] for r in rows} == {"true"} and {r["unstable"] for r in rows} == {"false"}


def test_text_tables_never_show_minus_zero():
    rc, out, _ = pms("solve", PAPER_MODEL)
    assert rc == 0
    for token in out.split():
        try:
            value = float(token)
        except ValueError:
            continue
        assert not (token.startswith("-") and value == 0.0), token


def test_tabulated_directions_report_segments_not_ranges(model_file):
    text = PAPER_TEXT.replace(
        'translational.v = { stiffness = [15, 15, 15, 15, 15], tuning = [-6, -3, 3, 6] }',
        'translational.v = { points = [[-20, -600], [-1, -15], [0, 0], [1, 15], [20, 600]] }', 1)
    assert text != PAPER_TEXT
    path = model_file(text)
    rc, out, _ = pms("solve", path, "--case", "typical1", "--format", "json")
    engine = next(m for m in json.loads(out)["cases"][0]["mounts"] if m["name"] == "engine")
    assert engine["index_kind"]["translational"] == ["range", "segment", "range"]
    rc, out, _ = pms("solve", path, "--case", "typical1")
    case = out[out.index("Load case typical1"):]  # the case's table (the static preload table comes first)
    engine_row = next(line for line in case.splitlines() if line.startswith("engine "))
    assert engine_row.split()[7:10] == ["3", "s3", "4"]  # v: segment 3 (beyond the point at 1 mm), not a range


def test_simplified_rotational_data_is_refused_not_ignored(model_file):
    text = PAPER_TEXT.replace("[strut.simplified]\n", "[strut.simplified]\nrotational.u = { linear = 1 }\n", 1)
    assert text != PAPER_TEXT
    rc, _, err = pms("solve", model_file(text))
    assert rc == 2 and "strut 'torque_strut' simplified.rotational" in err and "no rotational stiffness" in err


def test_tangent_stiffness_and_mass_matrix_of_the_solved_system():
    model = parse_model(PAPER_TEXT, "paper.toml")
    paper = analyse(model, ["typical1"])
    K0 = paper.tangent_stiffness()  # the dead-weight point: the classical elastic matrix
    np.testing.assert_allclose(K0, paper.static_state.stiffness, rtol=1e-12, atol=1e-9 * np.abs(K0).max())
    exact = analyse(model, ["typical1"], kinematics="exact")
    Ke = exact.tangent_stiffness()
    # exact kinematics adds the geometric stiffness of the preload to the rotational block:
    # the static mount forces (they share the 651.5 N weight) at arms of 0.2-0.4 m give
    # terms of the order of F r, 10 to 1000 N m/rad
    rot = slice(3, 6)
    geometric = np.abs(Ke - K0)[rot, rot].max()
    assert 10.0 < geometric < 1000.0
    np.testing.assert_allclose(Ke[:3, :3], K0[:3, :3], rtol=1e-6, atol=1e-9 * np.abs(K0).max())
    M = paper.mass_matrix()
    assert M[0, 0] == model.powertrain.mass and np.array_equal(M[3:6, 3:6], model.powertrain.inertia)
    assert not M[6:].any()
    nodata = parse_model(PAPER_TEXT.replace("inertia = [", "# inertia = [").replace("inertia_assumed = true", ""),
                         "x.toml")
    with pytest.raises(ModelError, match="powertrain.inertia"):
        analyse(nodata, []).mass_matrix()


def test_mujoco_commands_do_not_clobber_what_o_names(model_file, tmp_path):
    path = model_file(PAPER_TEXT)
    before = path.read_text()
    rc, _, err = pms("mjcf", path, "-o", path)
    assert rc == 2 and "is the input file" in err and path.read_text() == before
    rc, out, _ = pms("mjcf", path, "-o", "-")
    assert rc == 0 and out.startswith("<mujoco") and not (tmp_path / "-").exists()
    rc, _, err = pms("simulate", path, "--case", "typical1", "-o", "-")
    assert rc == 2 and "-o -" in err and not (tmp_path / "-").exists()
