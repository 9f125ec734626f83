"""The modes checked against MuJoCo as an independent engine (pms_mujoco/modal.py,
pms/checks/modes.py): the linearisation of MuJoCo's own forces at its own static answer gives
the analytic exact-kinematics frequencies; a ringdown started in a mode shape rings at its
frequency; the strut's mass, given to both sides, moves the powertrain modes by a small,
measured amount and MuJoCo agrees with it; ``pms modes --crosscheck``, ``--strut-mass`` and
``--plot`` as a user runs them.

Tolerances (pms_analytic/model/tolerances.py): MODES_REL = 1e-6 relative for the frequencies
(MuJoCo's side is a central difference of step 1e-6, the analytic side its analytic Jacobian;
measured here: at most 2.3e-10); RINGDOWN_REL = 1e-3 for the ringdown (its time step keeps
semi-implicit Euler's own shift, (2/h) asin(w h / 2) against w, below 1e-5; measured: a few
1e-6, the shift itself).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from pms.checks.modes import check_solved, modes_crosscheck, mujoco_point, mujoco_system, ringdowns
from pms_analytic.model import tolerances as tol
from pms_analytic.statics.analysis import analyse
from pms_analytic.model.model import strut_inertia
from pms_analytic.linear.modes import operating_modes, operating_modes_with_struts
from pms_analytic.model.options import Options
from pms_analytic.model.reader import read_model
from pms_mujoco import modal
from pms_mujoco import tolerances as mj_tol
from tests.conftest import PAPER_MODEL, ROOT, run_pms

#: the three example models and, per model, one loaded case (the largest drive torque and a
#: combined case: a loaded point turns the powertrain, so the body-frame mass matrix matters)
EXAMPLES = {"shangguan2011": "large_torque", "longitudinal_4mount": "drive_max",
            "transverse_3mount_inclined": "drive_lateral"}
#: the strut-mass effect measured on the example models with the default 1e-3 x mass struts
#: (largest relative change of a powertrain frequency over every operating point): 0.147 %
#: (shangguan2011, lateral), 0.054 % (transverse_3mount_inclined, drive_max); bound stated in
#: the README
STRUT_MASS_BOUND = 2e-3


def _models():
    return {stem: read_model(ROOT / "models" / f"{stem}.toml") for stem in EXAMPLES}


@pytest.fixture(scope="module")
def checks():
    """Per example model: the massless and the strut-mass modes cross-checks, at the dead
    weight and the chosen loaded case."""
    out = {}
    for stem, model in _models().items():
        exact = analyse(model, [EXAMPLES[stem]], options=Options(kinematics="exact"))
        mj = mujoco_system(model, exact.options)
        out[stem] = (exact, mj, check_solved(exact, mj), check_solved(exact, mj, mj.strut_mass))
    return out


@pytest.mark.parametrize("stem", list(EXAMPLES))
def test_mujoco_frequencies_agree_with_exact_kinematics(checks, stem):
    _, _, massless, with_mass = checks[stem]
    for check in (massless, with_mass):
        assert [p.name for p in check.points] == ["static", EXAMPLES[stem]]
        for p in check.points:
            assert p.mujoco_converged and p.mujoco_residual < 1e-8
            assert p.agree is True and p.max_relative <= tol.MODES_REL, (stem, p.name, p.relative)
            assert np.all(np.diff(p.mujoco_hz) >= 0) and min(p.mujoco_hz) > 0
            # the kinetic energy distribution in PCS axes agrees too (percentage points)
            assert p.ked_difference < 1e-4, (stem, p.name, p.ked_difference)


@pytest.mark.parametrize("stem", list(EXAMPLES))
def test_loaded_point_mass_matrix_body_frame_against_world(checks, stem):
    """At a loaded point MuJoCo's rotational qvel is in the body frame (M = blkdiag(m I,
    I_body), constant) while the analytic M is R I R^T in PCS axes with K in world virtual
    rotations: turned by T = blkdiag(I, R), MuJoCo's M is the analytic one, and its
    frequencies in its own coordinates are those in world axes (a congruence)."""
    exact, mj, _, _ = checks[stem]
    case = EXAMPLES[stem]
    static, lin = mujoco_point(mj, case)
    R = lin.rotations[0]
    turn = float(np.degrees(np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1))))
    assert turn > 0.3, "the loaded case must turn the powertrain for this test to mean anything"
    assert np.allclose(R, exact.operating_pose(case), atol=1e-8)
    Mb = lin.mass[:6, :6]
    np.testing.assert_allclose(Mb[3:, 3:], mj.inertia, rtol=1e-12, atol=1e-12)  # the body-frame inertia
    T = lin.to_world()[:6, :6]
    M_an = exact.mass_matrix(case)[:6, :6]
    rot = np.s_[3:, 3:]
    scale = np.abs(M_an[rot]).max()
    assert np.abs((T @ Mb @ T.T)[rot] - M_an[rot]).max() <= 1e-12 * scale
    assert np.abs((T @ Mb @ T.T)[:3, :] - M_an[:3, :]).max() <= 1e-12 * np.abs(M_an).max()
    assert np.abs(Mb[rot] - M_an[rot]).max() > 1e-4 * scale  # not the same matrix untransformed
    own = modal.frequencies_hz(modal.eigen(modal.condense(lin.stiffness, np.arange(6)), Mb)[0])
    world = modal.modes_of(lin, massless=True).frequencies_hz
    np.testing.assert_allclose(own, world, rtol=1e-12)
    ref = operating_modes(exact, [case], dynamic=False)[0].frequencies_Hz
    np.testing.assert_allclose(own, ref, rtol=tol.MODES_REL)


def test_the_geometric_stiffness_is_what_mujoco_sees(checks):
    """The paper kinematics (no geometric stiffness of the preload at the dead weight) differ
    from MuJoCo by far more than the tolerance: the check can fail."""
    exact, mj, massless, _ = checks["shangguan2011"]
    paper = analyse(exact.model, [], options=Options(kinematics="paper"))
    f_paper = np.array(operating_modes(paper, ["static"], dynamic=False)[0].frequencies_Hz)
    f_mj = np.array(massless.points[0].mujoco_hz)
    assert np.abs(f_paper / f_mj - 1).max() > 1e3 * tol.MODES_REL
    np.testing.assert_allclose(f_mj, [5.273, 7.504, 8.863, 11.140, 13.890, 14.358], atol=5e-4)


def test_ringdown_rings_at_the_linear_frequency_paper_model(checks):
    _, mj, _, _ = checks["shangguan2011"]
    rings = ringdowns(mj)
    assert len(rings) == 6
    for r in rings:
        assert r.crossings >= 6 and abs(r.decay - 1.0) < 1e-3
        assert r.shift < mj_tol.TIMESTEP_SHIFT  # the step keeps Euler's own shift below 1e-5
        assert abs(r.relative_error) <= tol.RINGDOWN_REL, r
        # what is left is the integrator's predicted shift, not a modelling difference
        assert abs(r.relative_error - r.shift) < 1e-5, r


def test_the_ringdown_sees_a_wrong_frequency(checks):
    """The measurement is not tautological: a step 60 times too coarse shifts the frequency
    by its predicted (2/h) asin(w h / 2) / w - 1, which the ringdown measures (the model
    without a strut, whose stiff strut modes would not be stable at that step)."""
    _, mj, _, _ = checks["longitudinal_4mount"]
    _, lin = mujoco_point(mj, "static")
    mm = modal.modes_of(lin, massless=False)
    j = int(mm.powertrain_modes()[-1])
    r = modal.ringdown(mj, lin, mm, j, dt=6e-3, periods=6)
    assert r.shift > 10 * tol.RINGDOWN_REL
    assert abs(r.relative_error - r.shift) < 0.1 * r.shift


def test_zero_crossing_frequency_of_a_sampled_cosine():
    t = np.arange(0, 1.0, 1e-4)
    f, n = modal.zero_crossing_frequency(t, np.cos(2 * math.pi * 7.3 * t + 0.4))
    assert n >= 14 and abs(f / 7.3 - 1) < 1e-7
    assert math.isnan(modal.zero_crossing_frequency(t[:10], np.ones(10))[0])


def test_semi_implicit_shift_and_accurate_step():
    w = 2 * math.pi * 40.0
    h = modal.accurate_timestep(w)
    assert modal.semi_implicit_shift(w, h) < mj_tol.TIMESTEP_SHIFT and h <= mj_tol.MAX_RINGDOWN_STEP
    # (2/h) asin(w h / 2) / w - 1 = (w h)^2 / 24 + 3 (w h)^4 / 640 + ...
    assert abs(modal.semi_implicit_shift(w, 1e-4) - (w * 1e-4) ** 2 / 24) < 1e-3 * (w * 1e-4) ** 2 / 24


def test_strut_mass_changes_the_powertrain_modes_by_a_small_measured_amount():
    """Analytic, every operating point of every example model with struts, both kinematics,
    the default strut (1e-3 of the powertrain mass): the powertrain's frequencies move by less
    than STRUT_MASS_BOUND, but measurably (more than 1e-4: the mass is in the eigenproblem),
    and only down; the strut modes lie well above (more than 4 times the highest powertrain
    mode; measured: 4.9 at the paper model's vertical case)."""
    worst = {}
    for stem, model in _models().items():
        if not model.struts:
            continue
        mass = 1e-3 * model.powertrain.mass
        for kin in ("paper", "exact"):
            system = analyse(model, options=Options(kinematics=kin))
            points = ["static"] + [c.name for c in system.cases]
            massless = operating_modes(system, points, dynamic=False)
            heavy, struts = operating_modes_with_struts(system, points, mass, dynamic=False)
            for a, b, s in zip(massless, heavy, struts):
                rel = np.abs(np.array(b.frequencies_Hz) / np.array(a.frequencies_Hz) - 1)
                worst[(stem, kin, a.name)] = float(rel.max())
                assert len(s.frequencies_Hz) == 6 * len(model.struts)
                assert min(s.frequencies_Hz) > 4 * max(b.frequencies_Hz)
                assert np.all(np.array(b.frequencies_Hz) <= np.array(a.frequencies_Hz) * (1 + 1e-9))
    assert max(worst.values()) < STRUT_MASS_BOUND, max(worst.items(), key=lambda kv: kv[1])
    assert max(worst.values()) > 1e-4


def test_strut_mass_matrix_uses_the_rod_inertia():
    model = read_model(PAPER_MODEL)
    system = analyse(model, [], options=Options(kinematics="exact"))
    from pms_analytic.linear.modes import strut_mass_matrix

    M = strut_mass_matrix(system, "static", 0.066)
    s = model.struts[0]
    np.testing.assert_array_equal(M[6:9, 6:9], 0.066 * np.eye(3))
    np.testing.assert_allclose(M[9:12, 9:12], strut_inertia(0.066, s.mount1.position, s.mount2.position), rtol=1e-14)
    np.testing.assert_array_equal(M[:6, :6], system.mass_matrix("static")[:6, :6])


def test_modes_crosscheck_with_a_strut_mass_compares_the_strut_modes_too():
    model = read_model(PAPER_MODEL)
    check = modes_crosscheck(model, [], strut_mass=0.2)
    p = check.points[0]
    assert check.strut_mass_kg == 0.2 and len(p.mujoco_strut_hz) == 6 and len(p.strut_relative) == 6
    assert p.agree and max(p.strut_relative) <= tol.MODES_REL


def pms(*args, cwd=None):
    """Run ``pms`` as a user would (in the test process: ``run_pms`` of tests/conftest.py);
    returns (exit status, stdout, stderr), never a traceback."""
    return run_pms(*args, cwd=cwd)


def test_cli_crosscheck_text_and_json(tmp_path):
    rc, out, err = pms("modes", PAPER_MODEL, "--case", "large_torque", "--crosscheck")
    assert rc == 0, err
    assert "MuJoCo check" in out and "agree" in out and "DISAGREE" not in out
    rc, out, err = pms("modes", PAPER_MODEL, "--case", "large_torque", "--crosscheck", "--format", "json",
                       "-o", tmp_path / "m.json")
    assert rc == 0 and out == "", err
    data = json.loads((tmp_path / "m.json").read_text())
    mj = data["mujoco_check"]
    assert mj["all_agree"] is True and [p["name"] for p in mj["operating_points"]] == ["static", "large_torque"]
    for p in mj["operating_points"]:
        assert max(p["relative_difference"]) <= tol.MODES_REL
        assert len(p["mujoco_frequencies_Hz"]) == 6
    rc, out, err = pms("modes", PAPER_MODEL, "--crosscheck", "--format", "csv")
    assert rc == 0, err
    rows = [line.split(",") for line in out.splitlines()]
    assert rows[0][-4:] == ["exact_frequency_Hz", "mujoco_frequency_Hz", "mujoco_relative_difference", "mujoco_agree"]
    assert len(rows) == 7 and all(r[-1] == "true" and float(r[-2]) <= tol.MODES_REL for r in rows[1:])


def test_cli_strut_mass_lists_the_strut_modes(tmp_path):
    rc, out, err = pms("modes", PAPER_MODEL, "--kinematics", "exact", "--strut-mass", "0.066", "--format", "json")
    assert rc == 0, err
    point = json.loads(out)["operating_points"][0]
    assert len(point["strut_modes_Hz"]) == 6 and min(point["strut_modes_Hz"]) > 100
    rc, out, err = pms("modes", PAPER_MODEL, "--kinematics", "exact", "--strut-mass", "0.066")
    assert rc == 0, err
    assert "Strut modes (Hz)" in out and "struts 0.066 kg each" in out
    rc, _, err = pms("modes", PAPER_MODEL, "--strut-mass", "-1")
    assert rc == 2 and err.startswith("error:") and len(err.strip().splitlines()) == 1


def test_cli_plot_writes_a_png(tmp_path):
    png = tmp_path / "shapes.png"
    rc, out, err = pms("modes", PAPER_MODEL, "--plot", png)
    assert rc == 0, err
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "mode shapes" in err.lower() and str(png) in err
    rc, _, err = pms("modes", PAPER_MODEL, "--plot", PAPER_MODEL)
    assert rc == 2 and "error:" in err


USER_MODEL = ROOT / "tests" / "data" / "transverse_i4_user.toml"


def test_cli_crosscheck_checks_the_printed_frequencies_in_exact_kinematics(tmp_path):
    """A model with dynamic factors and a strut mass: in exact kinematics the check's exact
    column is the printed table itself (dynamic factor and strut mass on both sides, MuJoCo
    scaling its own slopes), and the line beside the main table says so."""
    rc, out, err = pms("modes", USER_MODEL, "--kinematics", "exact", "--strut-mass", "0.16", "--case", "drive_max",
                       "--crosscheck", "--format", "json")
    assert rc == 0, err
    data = json.loads(out)
    mj = data["mujoco_check"]
    assert data["dynamic_factor_applied"] is True and mj["dynamic_factor_applied"] is True
    assert mj["checks_printed_frequencies"] is True and mj["strut_mass_kg"] == 0.16 and mj["all_agree"] is True
    for printed, checked in zip(data["operating_points"], mj["operating_points"]):
        assert printed["frequencies_Hz"] == checked["exact_frequencies_Hz"]
        assert printed["strut_modes_Hz"] == checked["exact_strut_modes_Hz"]
        assert max(checked["relative_difference"]) <= tol.MODES_REL
    rc, out, err = pms("modes", USER_MODEL, "--kinematics", "exact", "--strut-mass", "0.16", "--crosscheck")
    assert rc == 0, err
    assert out.splitlines()[2].startswith("MuJoCo check (at the end): these frequencies themselves (exact kinematics, "
                                          "with the mounts' dynamic_factor on both sides, struts 0.16 kg on both sides)")


def test_cli_crosscheck_of_a_paper_table_says_what_it_checked_and_how_far_the_printed_ones_are():
    """Paper kinematics printed: the check compares the exact-kinematics frequencies (same
    dynamic factor and strut mass) and prints them beside the printed ones with their
    difference, in words above the main table too; the dynamic factor moves the modes by far
    more than the tolerance, so a check without it on one side would fail."""
    rc, out, err = pms("modes", USER_MODEL, "--strut-mass", "0.16", "--crosscheck", "--format", "json")
    assert rc == 0, err
    data = json.loads(out)
    mj = data["mujoco_check"]
    assert mj["checks_printed_frequencies"] is False and mj["printed_kinematics"] == "paper"
    point, checked = data["operating_points"][0], mj["operating_points"][0]
    assert checked["printed_frequencies_Hz"] == point["frequencies_Hz"]
    rel = [abs(a / b - 1) for a, b in zip(point["frequencies_Hz"], checked["exact_frequencies_Hz"])]
    assert mj["printed_vs_exact_largest_relative"]["relative"] == pytest.approx(max(rel), rel=1e-12)
    assert max(rel) < 0.01 and max(checked["relative_difference"]) <= tol.MODES_REL
    exact = analyse(read_model(USER_MODEL), [], options=Options(kinematics="exact"))
    static_only = operating_modes_with_struts(exact, ["static"], 0.16, dynamic=False)[0][0].frequencies_Hz
    assert max(abs(a / b - 1) for a, b in zip(static_only, checked["exact_frequencies_Hz"])) > 100 * tol.MODES_REL
    rc, out, err = pms("modes", USER_MODEL, "--strut-mass", "0.16", "--crosscheck")
    assert rc == 0, err
    said = out.splitlines()[2]
    assert said.startswith("MuJoCo check (at the end): not these paper-kinematics frequencies but the exact-kinematics "
                           "ones (with the mounts' dynamic_factor on both sides, struts 0.16 kg on both sides)")
    assert "printed (Hz)" in out and "are not checked by MuJoCo" in out


def test_cli_crosscheck_no_dynamic_checks_the_static_tangents():
    rc, out, err = pms("modes", USER_MODEL, "--kinematics", "exact", "--no-dynamic", "--crosscheck", "--format", "json")
    assert rc == 0, err
    data = json.loads(out)
    mj = data["mujoco_check"]
    assert mj["dynamic_factor_applied"] is False and mj["stiffness"] == "static tangent"
    assert data["operating_points"][0]["frequencies_Hz"] == mj["operating_points"][0]["exact_frequencies_Hz"]
