"""The static (1 g) preload table and the tangent rates beside the ranges (``pms solve``
text, CSV, ``--preloads``), and the spreadsheet (``--format xlsx``), read back."""

from __future__ import annotations

import csv
import io
import json

import numpy as np
import pytest

from pms_analytic.model.model import connections
from pms_analytic.model.output import (
    ATTACHMENT_COLUMNS,
    CSV_COLUMNS,
    PRELOAD_COLUMNS,
    SOLVE_CSV_COLUMNS,
    TANGENT_COLUMNS,
)
from pms_analytic.model.units import MM, N_PER_MM
from pms_analytic.statics.analysis import analyse
from tests.conftest import PAPER_MODEL, ROOT, run_pms

MEASURED = ROOT / "models" / "transverse_3mount_measured.toml"


def pms(*args):
    """Run ``pms`` as a user would (in the test process: ``run_pms`` of tests/conftest.py);
    returns (exit status, stdout, stderr), never a traceback."""
    return run_pms(*args)


def test_text_starts_with_the_preload_table():
    code, out, err = pms("solve", PAPER_MODEL, "--case", "typical1")
    assert code == 0, err
    lines = out.splitlines()
    k = next(i for i, line in enumerate(lines) if line.startswith("Static preload at the dead weight (1 g)"))
    assert k < next(i for i, line in enumerate(lines) if line.startswith("Load case typical1"))
    rows = {line.split()[0]: line.split()[1:] for line in lines[k + 3:k + 7]}
    # the paper's static step lies in every curve's linear range (range 3): the spring force along w is the
    # curve's k3 times the deflection, the tangent k3 itself (Table 4: engine 60 N/mm, transmission 85 N/mm)
    for name, k3 in (("engine", 60.0), ("transmission", 85.0)):
        w, fw, kw, fz = float(rows[name][2]), float(rows[name][5]), float(rows[name][8]), float(rows[name][11])
        assert kw == k3 and fw == pytest.approx(k3 * w, abs=k3 * 5e-4 + 5e-3) and w < 0 < fz  # w printed to 3 decimals
    # the mounts and the strut carry the weight: the vertical reactions add up to m g (66.48 kg at 9.8 m/s^2)
    assert sum(float(rows[n][11]) for n in ("engine", "transmission", "torque_strut/mount1")) == \
        pytest.approx(66.48 * 9.8, abs=0.03)


def test_the_tangent_rate_sits_beside_each_range():
    code, out, _ = pms("solve", MEASURED, "--case", "drive")
    assert code == 0
    lines = out.splitlines()
    k = next(i for i, line in enumerate(lines) if line.startswith("Mount deflection in LCS"))
    assert lines[k + 1].split()[-4:] == ["w", "k", "u", "v", "w"][1:]
    engine = lines[k + 3].split()
    # a measured curve: its segment number, then the slope of the curve there, as the law computes it
    res = analyse(__import__("pms_analytic.model.reader", fromlist=["x"]).read_model(MEASURED), ["drive"])
    m = res.case("drive").mount("engine")
    law = next(c for c in connections(res.model) if c.name == "engine").mount.translational[2]
    assert engine[9].startswith("s")
    assert float(engine[-1]) == pytest.approx(law.tangent(m.deflection_mm[2] * MM) / N_PER_MM, abs=0.06)


def test_csv_keeps_its_columns_and_adds_the_tangents():
    code, out, _ = pms("solve", PAPER_MODEL, "--format", "csv")
    assert code == 0
    rows = list(csv.DictReader(io.StringIO(out)))
    assert list(rows[0]) == SOLVE_CSV_COLUMNS == CSV_COLUMNS + TANGENT_COLUMNS + ATTACHMENT_COLUMNS  # the old in place
    assert all(float(r[c]) == 0.0 for r in rows for c in ATTACHMENT_COLUMNS)  # rigid body sides
    for r in rows:
        assert float(r["k_u_N_per_mm"]) > 0 and float(r["k_w_N_per_mm"]) > 0


def test_preloads_alone_in_every_format():
    code, text, _ = pms("solve", PAPER_MODEL, "--preloads")
    assert code == 0 and text.startswith("Static preload at the dead weight") and "Load case" not in text
    code, out, _ = pms("solve", PAPER_MODEL, "--preloads", "--format", "csv")
    rows = list(csv.DictReader(io.StringIO(out)))
    assert code == 0 and list(rows[0]) == PRELOAD_COLUMNS and len(rows) == 4
    code, out, _ = pms("solve", PAPER_MODEL, "--preloads", "--format", "json")
    data = json.loads(out)
    assert code == 0 and data["static_converged"] and [p["mount"] for p in data["preloads"]] == \
        [r["mount"] for r in rows]
    engine = data["preloads"][0]
    assert engine["Fw_N"] == pytest.approx(engine["k_w_N_per_mm"] * engine["w_mm"], rel=1e-12)  # linear range


def test_xlsx_reads_back_with_numbers_and_units(tmp_path):
    from openpyxl import load_workbook

    out = tmp_path / "paper.xlsx"
    code, stdout, err = pms("solve", PAPER_MODEL, "--format", "xlsx", "-o", out)
    assert code == 0 and stdout == "", err
    wb = load_workbook(out)
    assert wb.sheetnames == ["load cases", "preloads", "results", "modes"]
    cases = list(wb["load cases"].values)
    assert cases[0][:5] == ("case", "description", "Fx (N)", "Fy (N)", "Fz (N)")
    from pms_analytic.model.reader import read_model

    model = read_model(PAPER_MODEL)
    assert [r[0] for r in cases[1:]] == [c.name for c in model.load_cases]
    assert cases[1][3] == pytest.approx(1954.5)  # typical1: 3 g lateral on 66.48 kg, as the file gives it
    for r, c in zip(cases[1:], model.load_cases):
        assert list(r[2:]) == pytest.approx([*c.force, *c.moment], rel=1e-15)
    pre = list(wb["preloads"].values)
    assert pre[0][:3] == ("mount", "u (mm)", "v (mm)") and "k_w (N/mm)" in pre[0]
    code, text, _ = pms("solve", PAPER_MODEL, "--preloads", "--format", "csv")
    want = list(csv.reader(io.StringIO(text)))[1:]
    for got, row in zip(pre[1:], want):  # the same numbers as the CSV, stored as numbers
        assert got[0] == row[0] and all(isinstance(v, (int, float)) for v in got[1:])
        assert np.allclose([float(v) for v in got[1:]], [float(v) for v in row[1:]], rtol=1e-15, atol=0)
    results = list(wb["results"].values)
    assert len(results) == 1 + len(model.load_cases) * 4 and results[0][3] == "max_residual (N or N m)"
    modes = list(wb["modes"].values)
    assert modes[0][:3] == ("operating point", "mode", "frequency (Hz)") and len(modes) == 1 + (1 + len(model.load_cases)) * 6
    static = [r for r in modes[1:] if r[0] == "static"]
    assert [round(r[2], 3) for r in static] == [5.262, 7.5, 8.862, 11.085, 13.853, 14.313]  # docs/method.md 7.2
    for r in modes[1:]:
        assert sum(r[5:11]) == pytest.approx(100.0, abs=1e-9)  # each mode's KED sums to 100 %


def test_xlsx_with_requirements_has_their_sheet(tmp_path):
    from openpyxl import load_workbook

    text = PAPER_MODEL.read_text() + '\n[requirements]\ncg = [{ component = "translation", max = 5.0 }]\n'
    model = tmp_path / "m.toml"
    model.write_text(text)
    out = tmp_path / "m.xlsx"
    code, _, err = pms("solve", model, "--format", "xlsx", "-o", out)
    assert code in (0, 4), err
    rows = list(load_workbook(out)["requirements"].values)
    assert rows[0] == ("requirement", "case", "value", "min", "max", "unit", "margin", "result")
    assert len(rows) == 1 + len(PAPER_MODEL.read_text().split('[[load_case]]')) - 1 and {r[7] for r in rows[1:]} <= {"pass", "FAIL"}
    assert (code == 4) == any(r[7] == "FAIL" for r in rows[1:])
    for r in rows[1:]:
        assert r[7] == ("pass" if r[2] <= 5.0 else "FAIL") and r[6] == pytest.approx(5.0 - r[2])


@pytest.mark.parametrize("args, said", [
    (["--format", "xlsx"], "needs -o FILE.xlsx"),
    (["--format", "xlsx", "-o", "-"], "needs -o FILE.xlsx"),
    (["--format", "xlsx", "--preloads", "-o", "x.xlsx"], "does not go with --preloads"),
])
def test_xlsx_usage_is_one_line(tmp_path, args, said):
    code, out, err = pms("solve", PAPER_MODEL, *args)
    assert code == 2 and out == "" and said in err and len(err.strip().splitlines()) == 1
