"""The cross-check of the analytic exact kinematics against MuJoCo: the paper model in every
configuration the issue requires, set III marked ill-posed, and random models."""

import json
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings

from pms_analytic.model import tolerances as tol
from pms.cli.main import main
from pms.checks.statics import DEVIATION_KEYS, crosscheck, crosscheck_text, verdict_line
from pms_analytic.model.model import ModelError
from pms_analytic.model.reader import parse_model, read_model

from .conftest import FUZZ_COUNTS, PAPER_MODEL, models

DATA = Path(__file__).parent / "data"


@pytest.mark.parametrize("strut, rotational", [("generic", "all"), ("generic", "strut-mount1"), ("simplified", None)])
def test_paper_model_agrees_with_mujoco(paper_model, strut, rotational):
    cc = crosscheck(paper_model, strut=strut, rotational=rotational)
    assert len(cc.cases) == 6
    for c in cc.cases:
        assert not c.ill_posed and c.agree, c
        for d in (c.settle_vs_exact, c.newton_vs_exact):
            assert max(d.cg_translation_mm, d.mount_deflection_mm) <= tol.CROSSCHECK_MM
            assert max(d.cg_rotation_deg, d.mount_rotation_deg) <= tol.CROSSCHECK_DEG
            assert d.force_N <= tol.CROSSCHECK_N
        assert c.inverse_residual_at_exact <= tol.INVERSE_RESIDUAL
        # a bound against hangs, not the benchmark: five times the slowest settle measured
        # (200 ms, README), so that a slow machine does not fail it and a hang does
        assert c.settle.wall_s < 1.0
        # the finding: paper kinematics differ from exact by hundredths to tenths of a mm,
        # at least three times the cross-check's agreement (CROSSCHECK_MM), and below a gross
        # error (1.5 mm: a fraction of a tuning range, some 5 mm)
        assert 3 * tol.CROSSCHECK_MM < c.paper_vs_exact.mount_deflection_mm < 1.5


def test_set_iii_is_reported_ill_posed_not_required(capsys):
    assert main(["crosscheck", str(PAPER_MODEL), "--rotational", "none", "--case", "typical1",
                 "--case", "vertical", "--format", "json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert all(c["ill_posed"] and c["agree"] is None for c in out["cases"])


def test_json_schema(capsys):
    assert main(["crosscheck", str(PAPER_MODEL), "--case", "typical1", "--format", "json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) >= {"model", "mujoco_version", "options", "cases"}
    c = out["cases"][0]
    assert set(c["settle"]) >= {"converged", "steps", "wall_s"}
    assert isinstance(c["inverse_residual_at_exact"], float)
    for key in ("settle_vs_exact", "newton_vs_exact", "paper_vs_exact"):
        assert set(c["diff"][key]) == set(DEVIATION_KEYS)


def test_disagreement_exits_1(monkeypatch, capsys):
    """A tolerance nobody can meet must turn the verdict and the exit status."""
    monkeypatch.setattr(tol, "CROSSCHECK_MM", 0.0)
    assert main(["crosscheck", str(PAPER_MODEL), "--case", "typical1"]) == 1
    assert "DISAGREE" in capsys.readouterr().out


RANDOM_EXAMPLES = 6  #: random models cross-checked (each one MuJoCo settle and Newton per case)


def _newton_agrees(c) -> bool:
    d = c.newton_vs_exact
    return (max(d.cg_translation_mm, d.mount_deflection_mm) <= tol.CROSSCHECK_MM
            and max(d.cg_rotation_deg, d.mount_rotation_deg) <= tol.CROSSCHECK_DEG and d.force_N <= tol.CROSSCHECK_N)


def _assert_several_equilibria(c) -> None:
    """The verdict 'several equilibria' with its evidence: the analytic answer is an
    equilibrium of MuJoCo's equations, and every MuJoCo answer that differs from it beyond the
    cross-check's tolerances converged and is an equilibrium of the analytic equations (the
    tolerances themselves untouched)."""
    assert c.several_equilibria and c.agree is None and not c.ill_posed, c
    assert c.inverse_residual_at_exact <= tol.INVERSE_RESIDUAL, c
    assert c.newton.converged and (c.settle.converged or c.unstable), c
    differs = [(c.settle_vs_exact, c.exact_residual_at_settle), (c.newton_vs_exact, c.exact_residual_at_newton)]
    differs = [(d, r) for d, r in differs if not d.within_tolerance()]
    assert differs and all(r <= tol.INVERSE_RESIDUAL and d.distinct() for d, r in differs), c


def test_random_models_agree_with_mujoco():
    """Every case of a random model that the analytic exact solver converges on agrees with
    MuJoCo; where the analytic answer is an unstable equilibrium (flagged so), MuJoCo's
    settle (dynamics) leaves it and only MuJoCo's Newton, on the same equations, must find
    it (see test_an_unstable_equilibrium_is_not_a_disagreement).  Where MuJoCo's answer lies
    elsewhere and each answer is an equilibrium of both sides' equations, the verdict must be
    'several equilibria' with that evidence (test_several_equilibria_are_reported_as_such).
    And the run must have
    cross-checked something: at least two thirds of the drawn cases (3 per model) compared
    and agreeing (measured: 18 of 18 and 15 of 15), so that refusing every model or failing
    every solve cannot pass."""
    counts: Counter = Counter()

    @settings(max_examples=RANDOM_EXAMPLES, deadline=None, derandomize=True,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
    @given(models())
    def check(text):
        counts["models drawn"] += 1
        model = parse_model(text, "random.toml")
        try:
            cc = crosscheck(model)
        except ModelError:
            counts["refused"] += 1
            return  # refused clearly (tested in test_fuzz)
        for c in cc.cases:
            counts["crosschecked against MuJoCo"] += 1
            if not c.exact_converged:
                continue
            if c.several_equilibria:
                _assert_several_equilibria(c)
                counts["several equilibria, each residual-clean in both sides' equations"] += 1
                continue
            if cc.exact.case(c.name).unstable:
                assert _newton_agrees(c), c
                counts["unstable: MuJoCo Newton agreed"] += 1
                continue
            assert c.agree, c
            counts["agreed with MuJoCo"] += 1

    try:
        check()
    finally:
        FUZZ_COUNTS.update({f"mujoco: {k}": v for k, v in counts.items()})
    assert counts["models drawn"] >= RANDOM_EXAMPLES
    agreed = counts["agreed with MuJoCo"] + counts["unstable: MuJoCo Newton agreed"]
    assert agreed >= 2 / 3 * 3 * counts["models drawn"], counts


def test_an_unstable_equilibrium_is_not_a_disagreement():
    """tests/data/unstable_equilibrium.toml: the analytic exact answer of 'lift' is an
    equilibrium, flagged unstable; MuJoCo's Newton finds it, MuJoCo's settle comes to rest
    106 mm away.  That is not a disagreement of the solvers: the verdict should not be
    False (not required, as for an ill-posed case, or agreeing on Newton)."""
    model = read_model(DATA / "unstable_equilibrium.toml")
    cc = crosscheck(model)
    c = cc.cases[0]
    assert cc.exact.case("lift").converged and cc.exact.case("lift").unstable
    assert _newton_agrees(c) and c.settle.converged
    assert c.settle_vs_exact.cg_translation_mm > 50.0  # the settle left it
    assert c.agree is True and c.unstable


def test_a_rotation_reached_past_whole_turns_agrees_with_mujoco():
    """tests/data/whole_turn_rotation.toml (drawn by the random cross-check): the analytic
    Newton reached the pose as a rotation vector of 831 deg, MuJoCo reports it as 111 deg;
    the same pose (CG and mounts agreed to 1e-8 mm) that 'differed' by 624 deg.  Reported at
    its principal value, the CG rotation agrees within the cross-check's tolerance."""
    cc = crosscheck(read_model(DATA / "whole_turn_rotation.toml"))
    c = cc.cases[0]
    assert c.agree is True and not c.unstable and c.extrapolated
    assert max(c.settle_vs_exact.cg_rotation_deg, c.newton_vs_exact.cg_rotation_deg) <= tol.CROSSCHECK_DEG
    assert 111.0 < float(np.linalg.norm(c.newton_cg[1])) < 111.2


def test_a_settle_that_rests_far_from_the_reference_is_not_diverged():
    """tests/data/far_turn.toml (drawn by the random cross-check): the powertrain turns 78 deg
    about mounts up to 0.5 m away and its CG rests 574 mm from the reference.  A settle taken
    for diverged at a fixed 0.5 m stopped on the way; it now settles onto the analytic answer."""
    from pms_mujoco.statics import DIVERGED_TRANSLATION, diverged_distance
    from pms_mujoco.system import build_system

    model = read_model(DATA / "far_turn.toml")
    cc = crosscheck(model)
    c = cc.cases[0]
    assert c.settle.converged, c.settle.message
    assert c.agree is True and not c.unstable
    assert float(np.linalg.norm(cc.exact.case(c.name).cg_translation_mm)) > 1e3 * DIVERGED_TRANSLATION
    with pytest.warns(UserWarning, match="inertia not given"):
        assert diverged_distance(build_system(model)) > 1.0


def test_several_equilibria_are_reported_as_such(monkeypatch):
    """tests/data/unstable_equilibrium.toml: the analytic answer of 'lift' is an unstable
    equilibrium; MuJoCo's settle rests at another, stable one (tens of mm away).  Started
    there (as a Newton with another globalization may end), MuJoCo's Newton stays there: it
    differs from the analytic answer, both answers are residual-clean in both sides'
    equations.  The verdict is 'several equilibria' (not 'agree', not 'DISAGREE')."""
    from pms_mujoco import statics

    real = statics.newton_static

    def from_the_settle(system, load):
        rest = statics.settle(system, load)
        return real(system, load, qpos0=system.qpos_from_poses(rest.poses))

    monkeypatch.setattr(statics, "newton_static", from_the_settle)
    cc = crosscheck(read_model(DATA / "unstable_equilibrium.toml"))
    c = cc.cases[0]
    assert c.unstable and c.newton_vs_exact.cg_translation_mm > 10.0
    _assert_several_equilibria(c)
    assert c.exact_residual_at_newton < 1e-6  # MuJoCo's answer balances the analytic equations
    text = crosscheck_text(cc)
    assert "several equilibria" in text and "DISAGREE" not in text
    assert cc.all_agree and "1 with several equilibria" in verdict_line(cc)


def test_a_drawn_model_with_several_equilibria_says_so():
    """tests/data/several_equilibria.toml (drawn by the random cross-check, the kind of model
    the clean CI run failed on): the analytic answer of c0 is unstable (flagged); MuJoCo's
    Newton ends at a stable equilibrium 33 deg away, its settle at a third one.  Each answer
    balances both sides' equations: the verdict is 'several equilibria', not 'agree'."""
    cc = crosscheck(read_model(DATA / "several_equilibria.toml"))
    c = cc.cases[0]
    assert c.unstable and c.settle.converged
    assert c.newton_vs_exact.cg_rotation_deg > 30.0 and c.settle_vs_exact.cg_translation_mm > 100.0
    _assert_several_equilibria(c)
    assert max(c.exact_residual_at_settle, c.exact_residual_at_newton) < 1e-5
    assert "several equilibria" in crosscheck_text(cc)
