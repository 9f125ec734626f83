"""``pms validate``'s exit status: 1 when a comparison the report makes fails, 0 when all
agree, computed from the results the report prints (``pms.report.validation.failures``)."""

from __future__ import annotations

import dataclasses
import types
from pathlib import Path

import pytest

from pms.cli.main import main
from pms.report import modes as report_modes
from pms.report import validation
from pms.report import vibration as report_vibration

ROOT = Path(__file__).resolve().parents[1]


def _models(tmp_path: Path, cases: int = 1) -> Path:
    """A folder with the four-mount model of models/, its first ``cases`` load cases only."""
    text = (ROOT / "models" / "longitudinal_4mount.toml").read_text(encoding="utf-8")
    head, *blocks = text.split("[[load_case]]")
    folder = tmp_path / "models"
    folder.mkdir()
    (folder / "four.toml").write_text(head + "".join("[[load_case]]" + b for b in blocks[:cases]), encoding="utf-8")
    return folder


@pytest.mark.parametrize("failed, status", [(["four: a comparison disagrees"], 1), ([], 0)])
def test_validate_exits_1_when_a_comparison_fails(tmp_path, monkeypatch, capsys, failed, status):
    """The command with the report stubbed: the status is that of the failures the report
    gives, each named on stderr; the report is still written."""
    written = []
    monkeypatch.setattr(validation, "run_models", lambda folder: ["run"])
    monkeypatch.setattr(validation, "write_report", lambda runs, out, label: written.append(runs) or [out / "report.md"])
    monkeypatch.setattr(validation, "failures", lambda runs: failed if runs == ["run"] else ["wrong runs"])
    code = main(["validate", "--models", str(_models(tmp_path)), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == status and written == [["run"]]
    assert ("FAILED: four: a comparison disagrees" in err) == bool(failed)


def _no_mujoco_sections(monkeypatch) -> None:
    """The modes and vibration sections without MuJoCo (their results 'missing')."""
    monkeypatch.setattr(report_modes, "modes_run", lambda run: types.SimpleNamespace(missing="not run here"))
    monkeypatch.setattr(report_vibration, "vibration_run",
                        lambda run: report_vibration.VibrationRun(None, None, None, "not run here"))


def test_failures_are_the_disagreements_the_report_prints(tmp_path, monkeypatch):
    """The real report of a small model (statics cross-checked against MuJoCo): every case
    agrees, so nothing fails and the report prints no DISAGREE; one case's verdict turned to a
    disagreement is printed DISAGREE in the report's cross-check table and is the one failure."""
    _no_mujoco_sections(monkeypatch)
    runs = validation.run_models(_models(tmp_path))
    assert validation.failures(runs) == []
    assert "**DISAGREE**" not in validation.render(runs, "-")
    run = runs[0]
    cfg, cc = next(iter(run.checks.items()))
    bad = dataclasses.replace(cc, cases=(dataclasses.replace(cc.cases[0], agree=False),) + cc.cases[1:])
    broken = [dataclasses.replace(run, checks={**run.checks, cfg: bad})]
    failed = validation.failures(broken)
    assert len(failed) == 1 and f"load case '{cc.cases[0].name}'" in failed[0]
    assert validation.render(broken, "-").count("**DISAGREE**") == 1


def test_section_failures_follow_their_verdicts(monkeypatch):
    """The modes section's failures are its points and ringdowns that disagree, the vibration
    section's its check's frequencies that disagree."""
    def point(agree, name):
        return types.SimpleNamespace(agree=agree, name=name)

    def ring(err):
        return types.SimpleNamespace(relative_error=err)

    mr = types.SimpleNamespace(missing="", check=types.SimpleNamespace(points=[point(True, "static"), point(False, "c1"),
                                                                               point(None, "c2")]),
                               strut_check=None, ringdowns=[ring(0.0), ring(1.0)])
    monkeypatch.setattr(report_modes, "modes_run", lambda run: mr)
    run = types.SimpleNamespace(stem="m")
    got = report_modes.failures(run)
    assert len(got) == 2 and "c1" in got[0] and "mode 2" in got[1]
    rows = (types.SimpleNamespace(agree=True, frequency_Hz=1.0), types.SimpleNamespace(agree=False, frequency_Hz=20.0))
    monkeypatch.setattr(report_vibration, "vibration_run",
                        lambda run: report_vibration.VibrationRun(None, None, types.SimpleNamespace(rows=rows)))
    got = report_vibration.failures(run)
    assert len(got) == 1 and "20 Hz" in got[0]
