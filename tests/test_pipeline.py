"""One statics pipeline: ``analyse`` is the batch of ``batch.solve_designs`` for one design, the
model as it is, so the two give the same numbers bit for bit (not only to round-off); and a
row of a batch does not depend on the other rows it is solved with (a sweep's table does not
depend on its chunks, whatever the study varies)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pms_analytic.statics.analysis import analyse, case_kinematics
from pms_analytic.statics.assembly import assemble, geometry, static_steps
from pms_analytic.statics.batch import KINEMATICS, solve_designs, stiffness_at
from pms_analytic.model.design import effects
from pms_analytic.model.model import load_matrix
from pms_analytic.model.options import Options
from pms_analytic.model.reader import read_model
from pms_analytic.model.study import designs, parse_study

MODELS = sorted((Path(__file__).resolve().parents[1] / "models").glob("*.toml"))


@pytest.mark.parametrize("kinematics", ["paper", "exact"])
@pytest.mark.parametrize("path", MODELS, ids=lambda p: p.stem)
def test_analyse_is_the_batch_of_one_unedited_design(path, kinematics):
    model = read_model(path)
    options = Options(kinematics=kinematics)
    system = analyse(model, options=options)
    batch = solve_designs(model, options, [], np.zeros((1, 0)))
    for k, case in enumerate(system.cases):
        assert case.converged == bool(batch.converged[0, k]) and case.iterations == batch.iterations[0, k]
        assert case.max_residual == batch.max_residual[0, k]
        assert np.array_equal(case.cg_translation_mm, batch.cg_mm[0, k])
        assert np.array_equal(case.cg_rotation_deg, batch.cg_deg[0, k])
        for c, mount in enumerate(case.mounts):
            assert np.array_equal(mount.deflection_mm, batch.deflection_mm[0, k, c])
            assert np.array_equal(mount.rotation_deg, batch.rotation_deg[0, k, c])
            assert np.array_equal(mount.force_N, batch.force_N[0, k, c])
            assert np.array_equal(mount.moment_Nm, batch.moment_Nm[0, k, c])
        for flag in ("unstable", "extrapolated", "small_angle_exceeded", "ill_posed"):
            assert getattr(case, flag) == bool(getattr(batch, flag)[0, k]), flag


@pytest.mark.parametrize("kinematics", ["paper", "exact"])
@pytest.mark.parametrize("geometry_varies", [False, True])
def test_a_row_does_not_depend_on_the_rows_it_is_batched_with(paper_model, kinematics, geometry_varies):
    """The residual, its Jacobian and the tangent stiffness of every row, evaluated in a batch
    of 37 rows of 8 designs, equal those of the row evaluated alone, bit for bit."""
    text = ('[study]\nmethod = "lhs"\nsamples = 8\nseed = 5\n'
            '[[parameter]]\nname = "kw"\ntarget = "engine.translational.w"\nscale = [0.8, 1.2]\n')
    if geometry_varies:
        text += '[[parameter]]\nname = "z"\ntarget = "engine.position.z"\noffset = [-8.0, 8.0]\n'
    study = parse_study(text, paper_model)
    asm = assemble(paper_model)
    cases = list(paper_model.load_cases)
    eff = effects(study.parameters, designs(study), asm.conns, [s.name for s in paper_model.struts],
                  [c.name for c in cases])
    geo = geometry(asm, eff)
    static = static_steps(asm, geo, eff, paper_model.gravity)
    rng = np.random.default_rng(3)
    R = 37
    design = rng.integers(0, 8, R)
    loads = load_matrix(cases)[rng.integers(0, len(cases), R)]
    kin = KINEMATICS[kinematics](asm, geo, static, eff, loads, design)
    X = rng.normal(scale=2e-3, size=(R, asm.n))
    rows = np.arange(R)
    r, J = kin.residual(X, rows)
    K = stiffness_at(kin, X, rows)
    for i in (0, 5, 36):
        ri, Ji = kin.residual(X[i:i + 1], rows[i:i + 1])
        assert np.array_equal(ri[0], r[i]) and np.array_equal(Ji[0], J[i])
        assert np.array_equal(stiffness_at(kin, X[i:i + 1], rows[i:i + 1])[0], K[i])
    assert np.abs(r).max() > 1.0  # the rows are not at an equilibrium: the check compares real numbers


def test_the_dynamic_factors_scale_the_slopes_about_the_operating_point_only(paper_model):
    """At a loaded point in exact kinematics, a dynamic factor s on every spring gives
    K_T(s) = K_G + s K_E (the geometric stiffness of the forces there, K_G, unchanged): so
    K_T(s) is affine in s, K_T(2) - K_T(1) = K_T(3) - K_T(2) = K_T(1) - K_T(0), and K_T(0) is
    the geometric stiffness alone: the residual's Jacobian with the springs' slopes set to zero."""
    asm = assemble(paper_model)
    case = paper_model.case("typical1")
    kin = case_kinematics(asm, [case], "exact")
    x = analyse(paper_model, ["typical1"], kinematics="exact").solution("typical1")[None]
    nsp = 6 * len(asm.conns)
    loads = np.concatenate([case.force, case.moment])[None]

    def K(s: float) -> np.ndarray:
        one = KINEMATICS["exact"](asm, kin.geo, kin.static, kin.eff, loads, np.zeros(1, dtype=int),
                                  tangent=np.full(nsp, s), operating=x)
        return stiffness_at(one, x, np.array([0]))[0]

    K0, K1, K2, K3 = K(0.0), K(1.0), K(2.0), K(3.0)
    scale = np.abs(K1).max()
    assert np.abs(K1 - stiffness_at(kin, x, np.array([0]))[0]).max() <= 1e-12 * scale  # s = 1: the tangent itself
    assert np.abs((K2 - K1) - (K1 - K0)).max() <= 1e-9 * scale
    assert np.abs((K3 - K2) - (K1 - K0)).max() <= 1e-9 * scale
    assert np.abs(K1 - K0).max() > 0.5 * scale  # the elastic part is most of it
    assert 1e-6 * scale < np.abs(K0).max() < 0.5 * scale  # and the geometric part is there, smaller
