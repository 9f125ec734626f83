"""Markdown pieces of the validation report: number formats and tables (one place for every
section of the report)."""

from __future__ import annotations

from collections.abc import Sequence

from pms_analytic.model.output import num


def f3(v: float) -> str:
    """Fixed, 3 decimals (mm, deg, N in tables); no '-0.000'."""
    return num(float(v), 3)


def f2(v: float) -> str:
    """Fixed, 2 decimals; no '-0.00'."""
    return num(float(v), 2)


def f1(v: float) -> str:
    """Fixed, 1 decimal (percentages); no '-0.0'."""
    return num(float(v), 1)


def sci(v: float) -> str:
    """Scientific, 2 digits (deviations, residuals)."""
    return f"{v:.1e}"


def table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    """A Markdown table, followed by an empty line."""
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return out + [""]
