"""The cross-check of the analytic exact kinematics against MuJoCo: the paper model in every
configuration the issue requires, set III marked ill-posed, and random models."""

import json

import pytest
from hypothesis import HealthCheck, given, settings

from pms_analytic import tolerances as tol
from pms.cli import main
from pms.crosscheck import DEVIATION_KEYS, crosscheck
from pms_analytic.model import ModelError
from pms_analytic.reader import parse_model

from .conftest import PAPER_MODEL
from .test_fuzz import FUZZ_COUNTS, models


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
        assert c.settle.wall_s < 1.0  # a bound against hangs, not the benchmark
        # the finding: paper kinematics differ from exact by hundredths to tenths of a mm
        assert 0.003 < c.paper_vs_exact.mount_deflection_mm < 1.5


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


@settings(max_examples=6, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(models())
def test_random_models_agree_with_mujoco(text):
    model = parse_model(text, "random.toml")
    try:
        cc = crosscheck(model)
    except ModelError:
        return  # refused clearly (tested in test_fuzz)
    for c in cc.cases:
        FUZZ_COUNTS["crosschecked against MuJoCo"] += 1
        if not c.exact_converged:
            continue
        assert c.agree, c
        FUZZ_COUNTS["agreed with MuJoCo"] += 1
