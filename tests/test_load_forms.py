"""Load cases as engineers write them: ``acceleration_g`` (the inertia force m a at the CG)
and ``torque`` (engine torque x gear ratio x factor about an axis) fold into the plain force
and moment at reading, so every solver sees the same numbers as the raw form."""

import tomllib

import numpy as np
import pytest

from pms_analytic.model.model import ModelError
from pms_analytic.model.reader import parse_model
from pms_analytic.model.writer import Original, model_toml
from pms_analytic.statics.analysis import analyse
from tests.conftest import PAPER_MODEL, run_pms

PAPER_TEXT = PAPER_MODEL.read_text()
NO_CASES = PAPER_TEXT[:PAPER_TEXT.index("[[load_case]]")]
HEAD = parse_model(PAPER_TEXT, "paper.toml")
MASS, G = HEAD.powertrain.mass, HEAD.gravity
assert "\ncrank_axis = [0, 1, 0]" in NO_CASES
NO_CRANK = NO_CASES.replace("\ncrank_axis = [0, 1, 0]", "\n", 1)


def _case(body: str) -> str:
    return f'\n[[load_case]]\nname = "c"\n{body}\n'


def _solve(text: str) -> np.ndarray:
    res = analyse(parse_model(text, "m.toml"))
    assert all(o.converged for o in res.outcomes)
    return res.solutions


def test_acceleration_g_solves_exactly_as_the_force_m_a_g():
    formed = _solve(NO_CASES + _case("acceleration_g = [0, 3, 0]"))
    raw = _solve(NO_CASES + _case(f"force = [0, {MASS * (3 * G)!r}, 0]"))
    assert np.array_equal(formed, raw)
    assert np.abs(raw).max() > 1e-4  # a load that moves the powertrain, not a trivially zero case
    case = parse_model(NO_CASES + _case("acceleration_g = [0.5, 3, -1]"), "m.toml").load_cases[0]
    np.testing.assert_allclose(case.force, MASS * G * np.array([0.5, 3, -1]), rtol=1e-15)
    assert np.array_equal(case.moment, np.zeros(3))


def test_the_paper_typical1_case_is_3_g_lateral():
    # the paper model's 'typical1' (3 mg lateral, written as force = [0, 1954.5, 0]) is the same
    # load, to the paper's rounding
    case = parse_model(NO_CASES + _case("acceleration_g = [0, 3, 0]"), "m.toml").load_cases[0]
    assert case.force[1] == pytest.approx(1954.5, rel=1e-4)


def test_torque_solves_exactly_as_the_raw_moment():
    formed = _solve(NO_CASES + _case("torque = { engine_Nm = 150, gear_ratio = 3.5, factor = 1.2, axis = [0, 1, 0] }"))
    raw = _solve(NO_CASES + _case(f"moment = [0, {150 * 3.5 * 1.2!r}, 0]"))
    assert np.array_equal(formed, raw)
    assert np.abs(raw).max() > 1e-4


def test_torque_axis_is_normalised_and_defaults_apply():
    m = parse_model(NO_CASES + _case("torque = { engine_Nm = 200, axis = [3, 0, 4] }"), "m.toml").load_cases[0]
    np.testing.assert_allclose(m.moment, [120.0, 0.0, 160.0], rtol=1e-15)  # gear_ratio 1, factor 1
    m = parse_model(NO_CASES.replace("crank_axis = [0, 1, 0]", "crank_axis = [0, -2, 0]") + _case("torque = { engine_Nm = -100, gear_ratio = 2 }"), "m.toml").load_cases[0]
    np.testing.assert_allclose(m.moment, [0.0, 200.0, 0.0], rtol=1e-15)  # about the crank axis


def test_both_forms_add_to_a_written_force_and_moment():
    body = ("force = [10, 20, 30]\nmoment = [1, 2, 3]\nacceleration_g = [0, 0, 1]\n"
            "torque = { engine_Nm = 100, factor = 2, axis = [1, 0, 0] }")
    case = parse_model(NO_CASES + _case(body), "m.toml").load_cases[0]
    np.testing.assert_allclose(case.force, [10, 20, 30 + MASS * G], rtol=1e-15)
    np.testing.assert_allclose(case.moment, [201, 2, 3], rtol=1e-15)
    raw = _case(f"force = {list(map(float, case.force))!r}\nmoment = {list(map(float, case.moment))!r}")
    assert np.array_equal(_solve(NO_CASES + _case(body)), _solve(NO_CASES + raw))


@pytest.mark.parametrize("edited", [False, True])
def test_the_writer_writes_the_folded_loads_that_read_back_the_same(edited):
    text = NO_CASES + _case('description = "kept"\nforce = [0, 0, 5]\nacceleration_g = [0, 3, 0]\n'
                            'torque = { engine_Nm = 150, gear_ratio = 3.5, axis = [0, 1, 0] }')
    model = parse_model(text, "m.toml")
    original = Original(model, tomllib.loads(text)) if edited else None
    out = model_toml(model, original=original)
    written = out[out.index("[[load_case]]"):]
    assert "acceleration_g" not in written and "torque" not in written
    back = parse_model(out, "again.toml").load_cases[0]
    case = model.load_cases[0]
    assert np.array_equal(back.force, case.force) and np.array_equal(back.moment, case.moment)
    assert back.description == "kept"


BAD = [
    ("acceleration_g = [0, 3]", "load_case 'c' acceleration_g: must be a list of 3 numbers, got [0, 3]"),
    ('acceleration_g = [0, "3", 0]', "load_case 'c' acceleration_g[1]: must be a number, got '3'"),
    ("acceleration_g = [0, inf, 0]", "load_case 'c' acceleration_g[1]: must be finite, got inf"),
    ("acceleration_g = [0, nan, 0]", "load_case 'c' acceleration_g[1]: must be finite, got nan"),
    ("acceleration_g = 3", "load_case 'c' acceleration_g: must be a list of 3 numbers, got 3"),
    ("acceleration_g = [0, 1e300, 0]", "load_case 'c' acceleration_g: "),
    ("torque = 150", "load_case 'c' torque: must be a table, got 150"),
    ("torque = { engine_Nm = 150, axis = [0, 0, 0] }", "load_case 'c' torque.axis: must not be the zero vector"),
    ("torque = { engine_Nm = 150, axis = [0, 1] }", "load_case 'c' torque.axis: must be a list of 3 numbers, got [0, 1]"),
    ("torque = { engine_Nm = 150, axis = [0, nan, 1] }", "load_case 'c' torque.axis[1]: must be finite, got nan"),
    ("torque = { engine_Nm = 150, ratio = 3, axis = [0, 1, 0] }",
     "load_case 'c' torque.ratio: unknown key (did you mean 'gear_ratio'?)"),
    ("torque = { engine_Nm = 150, gear_ratio = 0, axis = [0, 1, 0] }",
     "load_case 'c' torque.gear_ratio: must be positive, got 0"),
    ("torque = { engine_Nm = 150, gear_ratio = -3, axis = [0, 1, 0] }",
     "load_case 'c' torque.gear_ratio: must be positive, got -3"),
    ("torque = { engine_Nm = 150, factor = 0, axis = [0, 1, 0] }", "load_case 'c' torque.factor: must be positive, got 0"),
    ('torque = { engine_Nm = "150", axis = [0, 1, 0] }', "load_case 'c' torque.engine_Nm: must be a number, got '150'"),
    ("torque = { engine_Nm = inf, axis = [0, 1, 0] }", "load_case 'c' torque.engine_Nm: must be finite, got inf"),
    ("torque = { axis = [0, 1, 0] }", "load_case 'c' torque.engine_Nm: required key is missing"),
    ("torque = { engine_Nm = 150 }", "load_case 'c' torque.axis: required key is missing (the model has no powertrain.crank_axis"),
    ("torque = { engine_Nm = 1e8, gear_ratio = 20, factor = 5, axis = [0, 1, 0] }", "load_case 'c' torque: "),
]


@pytest.mark.parametrize("body, message", BAD)
def test_bad_load_forms_are_one_line_naming_file_key_and_value(body, message):
    with pytest.raises(ModelError) as err:
        parse_model(NO_CRANK + _case(body), "m.toml")
    assert str(err.value).startswith("m.toml: " + message)
    assert "\n" not in str(err.value)


@pytest.mark.parametrize("body, message", [BAD[2], BAD[7], BAD[10], BAD[11]])
def test_pms_solve_exits_2_with_the_one_line(tmp_path, body, message):
    path = tmp_path / "m.toml"
    path.write_text(NO_CRANK + _case(body))
    run = run_pms("solve", str(path))
    code, out, err = run
    assert code == 2
    assert err.strip().startswith(f"error: {path}: {message}")
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
