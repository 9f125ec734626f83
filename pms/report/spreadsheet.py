"""Spreadsheets (``--format xlsx`` of ``pms solve``, ``modes`` and ``frf``; ``pms sweep
--summary``): one sheet per table, the units in the header row, numbers written as numbers
(openpyxl, imported only here, when a workbook is written).

``Sheet`` is a table; ``workbook`` writes sheets into the bytes of an .xlsx file;
``solve_sheets`` gives the sheets of a solved model: its load-case matrix, the static
preloads, the results of every case and mount, the modes with their kinetic energy
distribution (when the model gives an inertia) and the requirements (when it has any);
``csv_sheet`` turns one of pms's CSV tables (``modes``, ``frf``) into a sheet;
``sweep_sheets`` gives a sweep's summary.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from pms.studies.summary import PERCENTILES, Summary, output_rows
from pms_analytic.linear.modes import COORDINATES, Modes
from pms_analytic.model.options import Options
from pms_analytic.model.study import Study
from pms_analytic.model.output import (
    PRELOAD_COLUMNS,
    SOLVE_CSV_COLUMNS,
    csv_rows,
    preload_rows,
)
from pms_analytic.statics.analysis import SolvedSystem

#: the unit of a column named by the CSV convention (name_unit), for the header row
_UNITS = {"_mm": "mm", "_deg": "deg", "_N": "N", "_Nm": "N m", "_N_per_mm": "N/mm", "_Nm_per_deg": "N m/deg",
          "_Hz": "Hz", "_percent": "%"}
SHEET_NAME_MAX = 31  #: Excel's longest sheet name


@dataclass(frozen=True)
class Sheet:
    """One table of a workbook.

    Attributes:
        name: the sheet's name (at most 31 characters).
        header: the column names, each with its unit, e.g. 'Fx (N)'.
        rows: the rows: numbers (int, float), text, booleans or None (an empty cell).
    """

    name: str
    header: tuple[str, ...]
    rows: tuple[tuple[Any, ...], ...]


def split_unit(name: str) -> tuple[str, str]:
    """A name of the CSV convention (``Fx_N``, ``k_u_N_per_mm``) or of a requirement's value
    (``cg translation (mm)``) as (name, unit): (``Fx``, ``N``), (``k_u``, ``N/mm``), (``cg
    translation``, ``mm``); a name without a unit: (name, '')."""
    if name == "max_residual":
        return name, "N or N m"
    if name.endswith(")") and " (" in name:  # a requirement's value: 'cg translation (mm)'
        base, unit = name[:-1].rsplit(" (", 1)
        return base, unit
    for suffix in sorted(_UNITS, key=len, reverse=True):
        if name.endswith(suffix):
            return name[:-len(suffix)], _UNITS[suffix]
    return name, ""


def header_with_units(columns: Sequence[str]) -> tuple[str, ...]:
    """CSV column names (``Fx_N``, ``k_u_N_per_mm``) as header cells with their units
    (``Fx (N)``, ``k_u (N/mm)``); a name without a unit suffix is kept."""
    return tuple(f"{n} ({u})" if u else n for n, u in map(split_unit, columns))


def _csv_cell(text: str) -> Any:
    """A CSV cell as a spreadsheet value: '' empty, 'true'/'false' booleans, numbers as
    numbers, anything else text."""
    if text == "":
        return None
    if text in ("true", "false"):
        return text == "true"
    try:
        return float(text)
    except ValueError:
        return text


def csv_sheet(name: str, text: str) -> Sheet:
    """The sheet of a CSV table written by pms (its header row of the name_unit convention,
    ``#`` comment lines left out): units in the header, numbers as numbers."""
    rows = [r for r in csv.reader(io.StringIO(text)) if r and not r[0].startswith("#")]
    return Sheet(name, header_with_units(rows[0]), tuple(tuple(map(_csv_cell, r)) for r in rows[1:]))


def workbook(sheets: Sequence[Sheet]) -> bytes:
    """The .xlsx file of ``sheets``: a bold, frozen header row; NaN written as an empty cell."""
    from openpyxl import Workbook
    from openpyxl.styles import Font

    wb = Workbook()
    wb.remove(wb.active)
    for s in sheets:
        ws = wb.create_sheet(s.name[:SHEET_NAME_MAX])
        ws.append(list(s.header))
        for cell in ws[1]:
            cell.font = Font(bold=True)
        for row in s.rows:
            ws.append([None if isinstance(v, float) and not math.isfinite(v) else v for v in row])
        ws.freeze_panes = "A2"
        for k, h in enumerate(s.header):
            ws.column_dimensions[ws.cell(1, k + 1).column_letter].width = max(10, min(40, len(h) + 2))
    buf = io.BytesIO()
    wb.save(buf)
    return buf.getvalue()


def load_case_sheet(system: SolvedSystem) -> Sheet:
    """The model's load-case matrix: per case the force and moment at the CG (PCS)."""
    rows = tuple((c.name, c.description, *(float(v) for v in c.force), *(float(v) for v in c.moment))
                 for c in system.model.load_cases)
    return Sheet("load cases", ("case", "description", "Fx (N)", "Fy (N)", "Fz (N)", "Mx (N m)", "My (N m)",
                                "Mz (N m)"), rows)


def modes_sheet(points: Sequence[Modes]) -> Sheet:
    """The modes at each operating point: frequency, dominant coordinate, decoupling and
    the kinetic energy distribution of each mode."""
    rows = tuple((m.name, j + 1, float(m.frequencies_Hz[j]), m.dominant[j], float(m.decoupling_percent[j]),
                  *(float(m.ked_percent[i, j]) for i in range(6)), m.stable)
                 for m in points for j in range(6))
    return Sheet("modes", ("operating point", "mode", "frequency (Hz)", "dominant", "decoupling (%)",
                           *(f"KED {c} (%)" for c in COORDINATES), "stable"), rows)


def requirements_sheet(rows: Sequence[dict[str, Any]]) -> Sheet:
    """The requirements checked (``pms.report.requirements.check_rows``): value, limits,
    margin and pass or fail."""
    return Sheet("requirements", ("requirement", "case", "value", "min", "max", "unit", "margin", "result"),
                 tuple((r["requirement"], r["case"] or "(modes)", r["value"], r["min"], r["max"], r["unit"],
                        r["margin"], "pass" if r["satisfied"] else "FAIL") for r in rows))


def solve_sheets(system: SolvedSystem, modes: Sequence[Modes] | None = None,
                 requirements: Sequence[dict[str, Any]] | None = None) -> list[Sheet]:
    """The sheets of ``pms solve --format xlsx``: load cases, preloads, results (the CSV's
    rows), then modes and requirements when given."""
    sheets = [load_case_sheet(system),
              Sheet("preloads", header_with_units(PRELOAD_COLUMNS), tuple(map(tuple, preload_rows(system)))),
              Sheet("results", header_with_units(SOLVE_CSV_COLUMNS), tuple(map(tuple, csv_rows(system))))]
    if modes:
        sheets.append(modes_sheet(modes))
    if requirements:
        sheets.append(requirements_sheet(requirements))
    return sheets



def sweep_sheets(s: Summary, study: Study, options: Options, designs: int, cases: int) -> list[Sheet]:
    """The sheets of ``pms sweep --summary FILE.xlsx``: the run (designs, method,
    convergence, pass rate), the parameters, the pass count per requirement (when there is
    one) and per output its min, ``PERCENTILES`` and max over the designs (``output_rows``,
    the table the text summary prints)."""
    K = cases
    run = [("designs", designs), ("load cases", K), ("method", study.method),
           ("seed", study.seed if study.method in ("lhs", "random") else None),
           ("kinematics", options.kinematics), ("strut", options.strut), ("rotational", options.rotational),
           ("designs solved", s.designs), ("cases converged", s.designs * K - s.rows_not_converged),
           ("cases solved", s.designs * K), ("designs with every case converged", s.converged)]
    if s.requirement_labels:
        run.append(("designs meeting every requirement", s.passed))
    sheets = [Sheet("sweep", ("quantity", "value"), tuple(run)),
              Sheet("parameters", ("parameter", "target", "kind", "low", "high"),
                    tuple((p.name, p.target, p.kind, float(p.low), float(p.high)) for p in study.parameters))]
    if s.requirement_labels:
        sat = s.satisfied if s.satisfied is not None else np.zeros(len(s.requirement_labels))
        sheets.append(Sheet("requirements", ("requirement", "designs meeting it", "designs", "share (%)"),
                            tuple((label, int(n), s.designs, 100.0 * float(n) / max(s.designs, 1))
                                  for label, n in zip(s.requirement_labels, sat))))
    rows = tuple((*split_unit(name), *values) for name, *values in output_rows(s))
    sheets.append(Sheet("outputs", ("output", "unit", "min", *(f"p{p}" for p in PERCENTILES), "max"), rows))
    return sheets
