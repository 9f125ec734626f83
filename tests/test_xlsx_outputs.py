"""Spreadsheets beside the text and CSV (issue 22 item 7): ``pms modes --format xlsx``, ``pms frf
--format xlsx`` and ``pms sweep --summary FILE.xlsx``, each read back with openpyxl: one sheet
per table, units in the header row, numbers stored as numbers and equal to the CSV's in the
16 digits a workbook keeps (or to the text summary's printed digits).  ``pms solve --format
xlsx`` is tested in tests/test_preloads.py."""

from __future__ import annotations

import csv
import io

import pytest
from openpyxl import load_workbook

from tests.conftest import PAPER_MODEL

FRF = ("frf", PAPER_MODEL, "--torque-pulse", "100", "3.5", "--rpm", "800:4000:400", "--order", "2")


def _csv(text: str) -> list[list[str]]:
    return [r for r in csv.reader(io.StringIO(text)) if r and not r[0].startswith("#")]


def _stored(x: float) -> float:
    """``x`` as a workbook keeps it: openpyxl writes a float with 16 significant digits ('%.16g';
    Excel itself keeps 15), where repr may need 17."""
    return float(f"{x:.16g}")


def _same(cell, text: str) -> bool:
    """A workbook cell against the CSV's text: the same number (as a number), boolean or text."""
    if text == "":
        return cell is None
    if text in ("true", "false"):
        return cell is (text == "true")
    try:
        want = float(text)
    except ValueError:
        return cell == text
    return isinstance(cell, (int, float)) and not isinstance(cell, bool) and cell == _stored(want)  # 800.0 reads as 800


def test_modes_xlsx_has_the_modes_with_their_energy(pms, tmp_path):
    out = tmp_path / "modes.xlsx"
    code, stdout, err = pms("modes", PAPER_MODEL, "--case", "typical1", "--format", "xlsx", "-o", out)
    assert code == 0 and stdout == "", err
    wb = load_workbook(out)
    assert wb.sheetnames == ["modes"]
    rows = list(wb["modes"].values)
    assert rows[0][:5] == ("operating point", "mode", "frequency (Hz)", "dominant", "decoupling (%)")
    assert len(rows) == 1 + 2 * 6 and {r[0] for r in rows[1:]} == {"static", "typical1"}
    static = [r for r in rows[1:] if r[0] == "static"]
    assert [round(r[2], 3) for r in static] == [5.262, 7.5, 8.862, 11.085, 13.853, 14.313]  # docs/method.md 7.2
    for r in rows[1:]:
        assert isinstance(r[2], float) and sum(r[5:11]) == pytest.approx(100.0, abs=1e-9)
    code, text, _ = pms("modes", PAPER_MODEL, "--case", "typical1", "--format", "csv")
    table = _csv(text)
    freq = table[0].index("frequency_Hz")
    assert [r[2] for r in rows[1:]] == [_stored(float(r[freq])) for r in table[1:]]


def test_frf_xlsx_is_the_csv_table_with_units(pms, tmp_path):
    out = tmp_path / "frf.xlsx"
    code, stdout, err = pms(*FRF, "--format", "xlsx", "-o", out)
    assert code == 0 and stdout == "", err
    wb = load_workbook(out)
    assert wb.sheetnames == ["frf"]
    rows = list(wb["frf"].values)
    code, text, _ = pms(*FRF, "--format", "csv")
    table = _csv(text)
    assert code == 0 and len(rows) == len(table) == 1 + 9
    assert rows[0][:3] == ("frequency (Hz)", "rpm", "excitation (N m)")
    assert "cg_x (mm)" in rows[0] and "cg_rx (deg)" in rows[0] and "engine:Fz (N)" in rows[0]
    assert "engine:Fz_phase (deg)" in rows[0] and len(rows[0]) == len(table[0])
    assert [r[1] for r in rows[1:]] == [800.0 + 400.0 * i for i in range(9)]
    for got, want in zip(rows[1:], table[1:]):
        assert all(_same(g, w) for g, w in zip(got, want))


@pytest.mark.parametrize("args, said", [
    (["modes", PAPER_MODEL, "--format", "xlsx"], "needs -o FILE.xlsx"),
    (["modes", PAPER_MODEL, "--format", "xlsx", "-o", "-"], "needs -o FILE.xlsx"),
    ([*FRF, "--format", "xlsx"], "needs -o FILE.xlsx"),
    (["sweep", PAPER_MODEL, "study.toml", "--summary", "s.csv"], "ends in .xlsx"),
])
def test_xlsx_usage_is_one_line(pms, tmp_path, args, said):
    code, out, err = pms(*args, cwd=tmp_path)
    assert code == 2 and out == "" and said in err and len(err.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []


SUFFIX = {"mm": "mm", "deg": "deg", "N": "N", "Hz": "Hz", "%": "percent"}  #: the text's name_unit column names
STUDY = """[study]
method = "grid"
levels = 5

[[parameter]]
name = "engine_kw"
target = "engine.translational.w"
scale = [0.7, 1.3]

[outputs]
modes = true
"""


def test_sweep_summary_xlsx_is_the_printed_summary(pms, tmp_path):
    model = tmp_path / "m.toml"
    model.write_text(PAPER_MODEL.read_text() + '\n[requirements]\ncg = [{ component = "translation", max = 5.0 }]\n')
    study = tmp_path / "study.toml"
    study.write_text(STUDY)
    out = tmp_path / "summary.xlsx"
    code, text, err = pms("sweep", model, study, "--workers", "1", "--summary", out)
    assert code in (0, 4), err
    wb = load_workbook(out)
    assert wb.sheetnames == ["sweep", "parameters", "requirements", "outputs"]
    run = dict(list(wb["sweep"].values)[1:])
    assert run["designs"] == 5 and run["method"] == "grid" and run["cases solved"] == 5 * run["load cases"]
    assert f"{run['cases converged']} of {run['cases solved']} cases" in text
    passed = run["designs meeting every requirement"]
    assert f"Requirements: {passed} of 5 designs meet every one" in text and (code == 4) == (passed < 5)
    assert list(wb["parameters"].values)[1] == ("engine_kw", "engine.translational.w", "scale", 0.7, 1.3)
    req = list(wb["requirements"].values)
    assert req[0] == ("requirement", "designs meeting it", "designs", "share (%)") and len(req) > 1
    for label, n, designs, share in req[1:]:
        assert f"  {label}: {n} of {designs} ({share:.1f} %)" in text
    outputs = list(wb["outputs"].values)
    assert outputs[0] == ("output", "unit", "min", "p5", "p50", "p95", "max")
    table = text.split("Outputs over the designs")[1].splitlines()[3:]
    printed = {line.rsplit(None, 5)[0]: line.split()[-5:] for line in table if line and not line.startswith("Note")}
    units = {r[0]: r[1] for r in outputs[1:]}
    assert units["max_cg_translation"] == "mm" and units["max_mount_force"] == "N" and units["cg translation"] == "mm"
    assert units["frequency_mode1"] == "Hz" and units["min_decoupling"] == "%"
    assert len(outputs) - 1 == len(printed)
    for name, unit, *values in outputs[1:]:
        assert all(isinstance(v, (int, float)) for v in values) and values == sorted(values)  # min <= p5 <= ... <= max
        column = [c for c in printed if c in (f"{name}_{SUFFIX[unit]}", f"{name} ({unit})")]
        assert len(column) == 1 and [f"{v:.4g}" for v in values] == printed[column[0]]  # the numbers printed
