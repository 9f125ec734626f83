"""Exact kinematics: the reference pose is the dead-weight equilibrium, every answer balances
in its current configuration (re-checked here with scipy's rotations), and at small loads it
agrees with the paper kinematics to first order."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pms_analytic.model import tolerances as tol
from pms_analytic.statics.analysis import analyse
from pms_analytic.model.model import LoadCase
from pms_analytic.model.reader import read_model
from pms_analytic.model.rotations import expmap, principal_rotation_vector
from pms_analytic.model.units import DEG

from .equilibrium import CHECK_TOL, assert_verified


@pytest.fixture(scope="module")
def exact(paper_model):
    return analyse(paper_model, kinematics="exact")


def _points(model):
    pts = {m.name: m.position for m in model.mounts}
    for s in model.struts:
        pts[f"{s.name}/mount1"] = s.mount1.position
        pts[f"{s.name}/mount2"] = s.mount2.position
    return pts


def test_reference_pose_is_the_dead_weight_equilibrium(paper_model):
    still = replace(paper_model, load_cases=(LoadCase("none", np.zeros(3), np.zeros(3)),))
    c = analyse(still, kinematics="exact").cases[0]
    assert c.converged and c.iterations == 0
    assert np.abs(c.cg_translation_mm).max() == 0.0


def test_exact_answers_balance_in_the_current_configuration(exact, paper_model):
    cg = paper_model.powertrain.cg
    weight = np.array([0, 0, -paper_model.powertrain.mass * paper_model.gravity])
    pts = _points(paper_model)
    for case in paper_model.load_cases:
        c = exact.case(case.name)
        assert c.converged, c.message
        R = Rotation.from_rotvec(np.array(c.cg_rotation_deg) * DEG).as_matrix()
        force = case.force + weight
        moment = np.array(case.moment, dtype=float)
        for m in c.mounts:
            if m.name.endswith("/mount2"):
                continue
            arm = R @ (pts[m.name] - cg)  # the mount point on the powertrain, about the current CG
            force = force + m.force_N
            moment = moment + np.cross(arm, m.force_N) + m.moment_Nm
        assert np.abs(force).max() < CHECK_TOL
        assert np.abs(moment).max() < CHECK_TOL
        m1, m2 = c.mount("torque_strut/mount1"), c.mount("torque_strut/mount2")
        # the strut is massless: the force on it from mount 1 (= -reaction on the powertrain)
        # and from mount 2 (its reaction on the strut) cancel
        assert np.abs(np.subtract(m1.force_N, m2.force_N)).max() < CHECK_TOL


def _relative_difference(model, scale):
    small = replace(model, load_cases=tuple(replace(c, force=c.force * scale, moment=c.moment * scale)
                                            for c in model.load_cases))
    p, e = analyse(small), analyse(small, kinematics="exact")
    return np.array([np.abs(np.subtract(cp.cg_translation_mm, ce.cg_translation_mm)).max()
                     / np.abs(cp.cg_translation_mm).max() for cp, ce in zip(p.cases, e.cases)])


def test_without_preload_the_kinematics_agree_to_first_order(paper_model):
    """No dead weight: the paper and exact answers differ at second order in the load."""
    weightless = replace(paper_model, gravity=1e-9)
    r2, r3 = _relative_difference(weightless, 1e-2), _relative_difference(weightless, 1e-3)
    # ten times less load, ten times less relative difference (a second-order difference):
    # a ratio of 0.1, with room for the third-order terms; first order would give 1
    assert np.all(r3 < 0.15 * r2)


def test_with_the_dead_weight_they_differ_at_first_order(paper_model):
    """A finding: the paper's static reaction keeps its Table 2 arm (R x F0), so its
    kinematics miss the geometric stiffness of the dead-weight preload; the relative
    difference tends to a constant as the load vanishes, not to zero."""
    r3, r4 = _relative_difference(paper_model, 1e-3), _relative_difference(paper_model, 1e-4)
    # a first-order difference does not vanish with the load: at 1e-4 of it the relative
    # difference is that at 1e-3 up to the second-order terms (measured: 3.5e-4 to 0.044 at
    # both, 8 % apart at most), and above what the residual tolerance leaves in the answers
    # (1e-6 N on some 1e5 N/m: 1e-11 m, against displacements of 1e-7 to 4e-6 m)
    assert np.all(r4 > 1e-4)
    assert np.allclose(r3, r4, rtol=0.15)


def test_paper_and_exact_differ_by_tenths_of_a_millimetre_at_full_load(exact, paper_model):
    paper = analyse(paper_model)
    diffs = [max(abs(a - b) for ma, mb in zip(cp.mounts, ce.mounts) for a, b in zip(ma.deflection_mm, mb.deflection_mm))
             for cp, ce in zip(paper.cases, exact.cases)]
    # the finding (docs/method.md): hundredths to tenths of a mm, not round-off (the methods
    # agree to METHODS_AGREE_MM) and not a gross error (a mm is a tenth of a tuning range)
    assert 0.02 < max(diffs) < 1.0


def test_exact_without_strut_rotational_stiffness_is_flagged_ill_posed(paper_model):
    res = analyse(paper_model, kinematics="exact", rotational="none", cases=["typical1"])
    assert all(any(w.startswith("ILL-POSED") for w in c.warnings) for c in res.cases)


@pytest.mark.parametrize("strut, rotational", [("generic", "all"), ("generic", "strut-mount1"), ("simplified", None)])
def test_exact_answers_pass_the_independent_checks(paper_model, strut, rotational):
    """Balance, curves and compatibility with finite rotations (tests/equilibrium.py), in
    every well-posed configuration."""
    res = analyse(paper_model, kinematics="exact", strut=strut, rotational=rotational)
    for c in res.cases:
        assert c.converged, c.message
        assert_verified(paper_model, res, c)


def test_principal_rotation_vector_is_the_same_rotation_within_half_a_turn():
    rng = np.random.default_rng(3)
    axes = rng.normal(size=(200, 3))
    axes /= np.linalg.norm(axes, axis=1)[:, None]
    theta = axes * rng.uniform(0.0, 10 * np.pi, size=(200, 1))
    p = principal_rotation_vector(theta)
    assert np.all(np.linalg.norm(p, axis=1) <= np.pi + 1e-12)
    assert np.abs(expmap(p) - expmap(theta)).max() < 1e-12
    inside = np.linalg.norm(theta, axis=1) <= np.pi
    assert inside.any() and np.array_equal(p[inside], theta[inside])


def test_a_rotation_reached_past_whole_turns_is_reported_at_its_principal_value():
    """tests/data/whole_turn_rotation.toml: Newton reaches the pose as a rotation vector of
    831 deg; the result reports the same pose as 111.1 deg (what MuJoCo reports)."""
    system = analyse(read_model(Path(__file__).parent / "data" / "whole_turn_rotation.toml"), kinematics="exact")
    c = system.cases[0]
    assert c.converged and c.max_residual < tol.RESIDUAL_TOL
    assert 111.0 < np.linalg.norm(c.cg_rotation_deg) < 111.2
    assert np.linalg.norm(system.solution(c.name)[3:6]) <= np.pi
