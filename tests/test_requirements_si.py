"""Requirements held and checked in SI, shown in the field's units; frequency windows given in
engine speed (order x rpm / 60) checked by pms solve, a sweep's chunk and the optimiser, with
answers worked out by hand."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from pms_analytic.linear.modes import operating_modes
from pms_analytic.model import units
from pms_analytic.model.model import ModelError
from pms_analytic.model.options import Options
from pms_analytic.model.reader import parse_model
from pms_analytic.model.requirements import CaseQuantities, Requirement, check, mode_values
from pms_analytic.model.study import parse_study
from pms_analytic.model.writer import Original, model_toml
from pms_analytic.statics.analysis import analyse
from pms.report.requirements import check_rows, check_solved
from pms.studies.optimize import Problem, evaluate_batch
from pms.studies.sweep import ChunkJob, run_chunk
from tests.conftest import PAPER_MODEL
from tests.test_dynamic_stiffness import KW, MASS, four_mount_model

F_BOUNCE = math.sqrt(4 * KW * units.N_PER_MM / MASS) / (2 * math.pi)  #: Hz, the vertical mode: 10.066


def four_mounts(requirements: str = "") -> str:
    """Four equal linear mounts in the CG's plane, symmetric about it (``four_mount_model``), a
    load case and ``requirements``: the vertical mode is one mass on 4 KW, f = sqrt(4 KW / m) / 2 pi."""
    return four_mount_model(tail='[[load_case]]\nname = "up"\nforce = [0, 0, 300]\n' + requirements)


@pytest.fixture(scope="module")
def bounce():
    """The four-mount model's solved system and the number (1..6) of its vertical mode."""
    system = analyse(parse_model(four_mounts()))
    f = np.array(operating_modes(system, [None])[0].frequencies_Hz)
    j = int(np.argmin(np.abs(f - F_BOUNCE)))
    assert f[j] == pytest.approx(F_BOUNCE, rel=1e-9)  # the closed form
    return system, j + 1, f


def test_limits_are_held_in_si_and_shown_as_read():
    text = PAPER_MODEL.read_text() + (
        '\n[requirements]\ntravel = [{ mount = "engine", direction = "w", min = -2.2, max = 0.3 }]\n'
        'cg = [{ component = "rotation", max = 2.1 }]\nforce = [{ mount = "engine", max = 4000.0 }]\n'
        'frequency = [{ mode = 1, min = 5.0 }]\n')
    travel, force, rot, freq = parse_model(text, "m.toml").requirements
    assert (travel.min, travel.max) == (-2.2 * units.MM, 0.3 * units.MM)
    assert rot.max == 2.1 * units.DEG and force.max == 4000.0 and freq.min == 5.0
    assert (travel.min_in_unit, travel.max_in_unit, rot.max_in_unit) == (-2.2, 0.3, 2.1)
    assert travel.limits_text() == "in [-2.2, 0.3] mm" and rot.limits_text() == "<= 2.1 deg"


def test_a_check_compares_si_and_shows_the_field_units():
    """A deflection of 5 mm against max 8 mm: margin 3 mm, held as 0.003 m."""
    req = Requirement("mount_deflection_mm", "travel m w", "m", "w", max=8.0 * units.MM)
    q = CaseQuantities(("a",), ("m",), np.zeros((1, 1, 3)), np.zeros((1, 1, 3)),
                       np.array([0.0, 0.0, 5e-3]).reshape(1, 1, 1, 3), np.zeros((1, 1, 1, 3)), np.ones((1, 1), bool))
    (c,) = check([req], q)
    assert c.value[0, 0] == 5e-3 and c.margin[0, 0] == pytest.approx(3e-3, rel=1e-12)
    assert c.value_in_unit[0, 0] == pytest.approx(5.0, rel=1e-15)
    assert c.margin_in_unit[0, 0] == pytest.approx(3.0, rel=1e-12)
    assert c.relative[0, 0] == pytest.approx(3.0 / 8.0, rel=1e-12) and c.satisfied.all()


ODD = ('\n[requirements]\ntravel = [{ mount = "engine", direction = "w", min = -14.000000000000002, max = 0.3 },'
       ' { mount = "engine", direction = "u", max = 1.2345678901234567, cases = ["lateral"] }]\n'
       'cg = [{ component = "gamma", min = -0.7, max = 2.2 }, { component = "translation", max = 15.1 }]\n'
       'frequency = [{ mode = 2, order = 2, rpm = [700.0, 900.0] },'
       ' { mode = 4, order = 2, rpm = 700, keep = "below", factor = 0.5 }, { order = 1.5, rpm = [600, 1000.5] }]\n'
       'decoupling = [{ min = 80.0 }]\n')


def test_a_model_read_written_and_read_has_the_same_requirements_bit_for_bit():
    model = parse_model(PAPER_MODEL.read_text() + ODD, "m.toml")
    assert len(model.requirements) == 2 + 2 + 2 + 6 + 6
    for written in (model_toml(model), model_toml(model, original=Original(model, {}))):
        back = parse_model(written, "m.toml").requirements
        assert back == model.requirements  # the dataclasses: SI limits, labels, windows
        assert [(r.min, r.max) for r in back] == [(r.min, r.max) for r in model.requirements]
        again = parse_model(model_toml(parse_model(written, "m.toml")), "m.toml").requirements
        assert again == model.requirements


def test_engine_speed_windows_are_order_times_rpm_over_60():
    text = PAPER_MODEL.read_text() + ODD
    reqs = parse_model(text, "m.toml").requirements
    idle = next(r for r in reqs if r.mode == 2 and r.quantity == "frequency_Hz")
    assert (idle.min, idle.max, idle.outside) == (700.0 / 60 * 2, 900.0 / 60 * 2, True)  # 23.33..30 Hz
    assert idle.label == "frequency mode 2 outside order 2 at 700-900 rpm"
    roll = next(r for r in reqs if r.mode == 4 and r.speed is not None and r.speed.keep == "below")
    assert roll.min is None and roll.max == pytest.approx(700.0 / 60 * 2 * 0.5)  # 11.67 Hz
    every = [r for r in reqs if r.speed is not None and r.speed.order == 1.5]
    assert [r.mode for r in every] == [1, 2, 3, 4, 5, 6] and every[0].max == pytest.approx(1000.5 / 60 * 1.5)
    # the margins by hand: 25 Hz sits in the idle band, 1.667 Hz from its lower edge; 20 Hz is outside
    f = np.array([[20.0, 25.0, 31.0, 10.0, 12.0, 40.0]])
    v = mode_values(idle, f, np.full((1, 6), 90.0))
    assert v[0] == 25.0
    (c,) = check([idle], CaseQuantities((), (), *(np.zeros((1, 0, 3)),) * 2, *(np.zeros((1, 0, 0, 3)),) * 2,
                                        np.ones((1, 0), bool)), f, np.full((1, 6), 90.0))
    assert c.margin[0, 0] == pytest.approx(700 / 30 - 25.0) and not c.satisfied.all()
    assert c.margin[0, 0] == pytest.approx(max(700 / 30 - 25.0, 25.0 - 30.0))


@pytest.mark.parametrize("spec, why", [
    ("{ mode = 1, order = 2 }", "frequency[0].rpm: required key is missing"),
    ("{ mode = 1, order = 2, rpm = 800 }", "frequency[0].keep: one engine speed (800 rpm) has no band"),
    ("{ mode = 1, order = 2, rpm = [900, 700] }", "frequency[0].rpm: min must be below max"),
    ("{ mode = 1, order = -2, rpm = [700, 900] }", "frequency[0].order: "),
    ("{ mode = 1, order = 2, rpm = [700, 900], min = 3.0 }", "frequency[0].min: give either min/max"),
    ("{ mode = 1, order = 2, rpm = [700, 900], keep = \"out\" }", "frequency[0].keep: must be one of"),
])
def test_a_bad_engine_speed_window_names_its_key(spec, why):
    with pytest.raises(ModelError, match=None) as exc:
        parse_model(four_mounts(f"[requirements]\nfrequency = [{spec}]\n"), "m.toml")
    assert f"m.toml: requirements.{why}" in str(exc.value)


def test_pms_solve_checks_an_rpm_window_against_the_bounce_mode(bounce, tmp_path, pms):
    """The vertical mode (10.07 Hz) lies in 2nd order at 280-320 rpm (9.33..10.67 Hz): margin
    max(9.333 - f, f - 10.667) < 0, exit 4; out of idle (700-900 rpm: 23.3..30 Hz) every mode passes."""
    system, j, f = bounce
    reqs = (f'[requirements]\nfrequency = [{{ mode = {j}, order = 2, rpm = [280, 320] }},'
            ' { order = 2, rpm = [700, 900] }]\n')
    path = tmp_path / "four.toml"
    path.write_text(four_mounts(reqs))
    rc, out, _ = pms("solve", path, "--format", "json")
    rows = json.loads(out)["requirements"]
    assert rc == 4
    low = rows[0]
    assert low["keep"] == "outside" and low["min"] == pytest.approx(280 / 30) and low["max"] == pytest.approx(320 / 30)
    assert low["value"] == pytest.approx(F_BOUNCE, rel=1e-9) and not low["satisfied"]
    assert low["margin"] == pytest.approx(max(280 / 30 - F_BOUNCE, F_BOUNCE - 320 / 30), rel=1e-9)
    idle = rows[1:]
    assert len(idle) == 6 and all(r["satisfied"] for r in idle)
    assert [r["margin"] for r in idle] == pytest.approx([700 / 30 - x for x in f], rel=1e-9)
    rc, out, _ = pms("solve", path)
    assert f"frequency mode {j} outside order 2 at 280-320 rpm  (modes)  10.07  outside [9.33333, 10.6667] Hz" in out
    assert "FAIL" in out


def test_a_sweep_chunk_and_the_optimiser_check_the_rpm_window(bounce):
    """The bounce mode below half of the firing frequency at 607 rpm (2nd order x 0.5: 10.117 Hz):
    the model as it is passes (10.066 Hz); with one mount 1.3 times as stiff vertically (10.18 Hz) it
    fails."""
    system, j, f = bounce
    window = f'{{ mode = {j}, order = 2, rpm = 607, keep = "below", factor = 0.5 }}'
    model = parse_model(four_mounts(f"[requirements]\nfrequency = [{window}]\n"), "m.toml")
    study = parse_study('[study]\nmethod = "grid"\nlevels = 2\n[[parameter]]\nname = "kw"\n'
                        'target = "m0.translational.w"\nscale = [1.0, 1.3]\n', model)
    values = np.array([[1.0], [1.3]])
    out = run_chunk(ChunkJob(0, model, Options(), study.parameters, values, 0, True, model.requirements))
    limit = 607 / 60 * 2 * 0.5
    assert out.satisfied[:, 0].tolist() == [True, False] and out.design_pass.tolist() == [True, False]
    assert out.required[0, 0] == pytest.approx(F_BOUNCE, rel=1e-9) and out.required[1, 0] > limit
    opt = parse_study('[study]\n[[parameter]]\nname = "kw"\ntarget = "m0.translational.w"\nscale = [1.0, 1.3]\n'
                      '[objective]\nminimize = "max_mount_travel_mm"\n'
                      f'[[constraint]]\nquantity = "frequency_Hz"\nmode = {j}\norder = 2\nrpm = 607\n'
                      'keep = "below"\nfactor = 0.5\n', model, sampled=False)
    (con,) = opt.constraints
    assert con.max == pytest.approx(limit) and con.min is None
    ev = evaluate_batch(Problem(model, Options(), opt), values)
    assert ev.margins[0, 0] == pytest.approx(limit - F_BOUNCE, rel=1e-9) and ev.margins[1, 0] < 0
    assert ev.score("minimize")[1] > 1e6 > ev.score("minimize")[0]  # the stiff design ranks behind
    rows = check_rows(check_solved(system, [con]), [c.name for c in system.cases])
    assert rows[0]["max"] == pytest.approx(limit) and rows[0]["satisfied"]
