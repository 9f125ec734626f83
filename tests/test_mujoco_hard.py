"""MuJoCo statics on models that defeat plain Newton.

tests/data/hard_random.toml (found by the hypothesis cross-check): its reference pose is an
UNSTABLE equilibrium (the strut, preloaded by the weight, buckles: the stiffness has a
negative eigenvalue).  Under case c1 Newton from the reference is drawn to the unstable
branch, which ends at a limit point at a few per cent of the load; ``settle`` and the
analytic exact solver find the stable equilibrium 63 mm / 35 deg (strut) away.
``newton_static`` must find that one too, from the reference (not from the settled pose).
"""

import warnings
from pathlib import Path

import numpy as np
import pytest

from pms_analytic.model import tolerances as tol
from pms.checks.statics import crosscheck, deviation
from pms_analytic.model.reader import read_model
from pms_mujoco.statics import NEWTON_RESIDUAL_TOL, SETTLE_RESIDUAL_TOL, inverse_residual, newton_static, settle
from pms_mujoco.system import build_system

DATA = Path(__file__).parent / "data"
HARD = DATA / "hard_random.toml"


@pytest.fixture(scope="module")
def hard():
    model = read_model(HARD)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # no powertrain inertia given: statics do not need it
        system = build_system(model, strut="generic", rotational="all")
    return model, system


@pytest.mark.parametrize("case", ["c0", "c1", "c2"])
def test_newton_agrees_with_settle_from_the_reference(hard, case):
    model, system = hard
    n = newton_static(system, case)
    s = settle(system, case)
    assert n.converged, n.message
    assert s.converged, s.message
    assert n.max_residual < NEWTON_RESIDUAL_TOL
    assert inverse_residual(system, s.poses, case) < SETTLE_RESIDUAL_TOL
    assert inverse_residual(system, n.poses, case) < NEWTON_RESIDUAL_TOL
    dev = deviation(n, s)
    assert dev.cg_translation_mm <= tol.CROSSCHECK_MM and dev.mount_deflection_mm <= tol.CROSSCHECK_MM
    assert dev.cg_rotation_deg <= tol.CROSSCHECK_DEG and dev.mount_rotation_deg <= tol.CROSSCHECK_DEG
    assert dev.force_N <= tol.CROSSCHECK_N
    if case == "c1":
        assert n.cg_translation_mm[1] > 60.0  # the large, buckled answer, not the unstable branch
        assert n.stable is True
        assert "pseudo-transient continuation" in n.message
    else:
        assert n.iterations == 0  # the reference is in equilibrium (an unstable one)
        assert n.stable is False and "UNSTABLE" in n.message


def test_hard_model_crosscheck_agrees(hard):
    model, _ = hard
    cc = crosscheck(model)
    assert [c.name for c in cc.cases] == ["c0", "c1", "c2"]
    for c in cc.cases:
        assert c.agree is True, c
        assert c.newton.converged and c.newton.max_residual < NEWTON_RESIDUAL_TOL
        assert c.inverse_residual_at_exact <= tol.INVERSE_RESIDUAL


def test_newton_is_still_plain_newton_on_the_paper_model(paper_model):
    system = build_system(paper_model, strut="generic", rotational="all")
    for case in system.load_cases:
        n = newton_static(system, case.name)
        assert n.converged and n.stable is True, n.message
        assert n.iterations <= 10 and "continuation" not in n.message
        assert np.all(np.isfinite(n.poses))
