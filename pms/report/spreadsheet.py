"""Spreadsheets (``pms solve --format xlsx``): one sheet per table, the units in the header
row, numbers written as numbers (openpyxl, imported only here, when a workbook is written).

``Sheet`` is a table; ``workbook`` writes sheets into the bytes of an .xlsx file;
``solve_sheets`` gives the sheets of a solved model: its load-case matrix, the static
preloads, the results of every case and mount, the modes with their kinetic energy
distribution (when the model gives an inertia) and the requirements (when it has any).
"""

from __future__ import annotations

import io
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from pms_analytic.linear.modes import COORDINATES, Modes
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


def header_with_units(columns: Sequence[str]) -> tuple[str, ...]:
    """CSV column names (``Fx_N``, ``k_u_N_per_mm``) as header cells with their units
    (``Fx (N)``, ``k_u (N/mm)``); a name without a unit suffix is kept."""
    out = []
    for c in columns:
        if c == "max_residual":
            out.append("max_residual (N or N m)")
            continue
        for suffix in sorted(_UNITS, key=len, reverse=True):
            if c.endswith(suffix):
                out.append(f"{c[:-len(suffix)]} ({_UNITS[suffix]})")
                break
        else:
            out.append(c)
    return tuple(out)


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

