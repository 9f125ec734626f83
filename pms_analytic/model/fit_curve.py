"""A rig's CSV made ready for the five-range fit of ``pms fit-curve`` (``fit_points``: the
branch of a loop, the zero offset checked against the noise or removed, ``fit.zero_offset``)
and the fit as printed (``rounded``, ``toml_line``) with a warning per range the data do not
determine (``range_warnings``).  The file's units (mm and N, or deg and N m)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from pms_analytic.model.fit import FiveRangeFit, ZeroOffset
from pms_analytic.model.model import ModelError
from pms_analytic.model.tolerances import ORIGIN_TOL

RANGE_NAMES = ("range 1 (up to a)", "range 2 (a to b)", "range 3 (b to c)", "range 4 (c to d)", "range 5 (beyond d)")


@dataclass(frozen=True)
class FitData:
    """The points to fit and how they were made from the file.

    Attributes:
        points: (deflection, force) to fit, deflections increasing, the file's units.
        fit: the five-range fit of the points as read (``fit.FiveRangeFit``): the fit of
            ``points`` unless an offset was subtracted.
        offset: the data's F(0) (``fit.ZeroOffset``), before any subtraction.
        subtracted: True when ``offset.value`` was removed from every force.
        branches: for a loop, {'rising': points, 'falling': points} shifted as ``points``;
            empty otherwise.
    """

    points: list[tuple[float, float]]
    fit: FiveRangeFit
    offset: ZeroOffset
    subtracted: bool
    branches: dict[str, list[tuple[float, float]]]


def fit_points(text: str, name: str, zero: str, branch: str | None, force_unit: str = "N") -> FitData:
    """The points of the CSV ``text`` (named ``name`` in errors) to fit: the branch of a
    loop, the zero offset removed (``zero`` 'subtract') or checked against the noise
    ('strict'); the file's units.  ModelError (one line naming the file and the line) on bad
    data or an F(0) the noise cannot explain."""
    import numpy as np

    from pms_analytic.model.fit import FALSE_REFUSAL, fit_five_range, zero_offset
    from pms_analytic.model.measured import (
        CurveDataError,
        curve_points,
        parse_csv,
        split_loop,
    )
    from pms_analytic.model.reader import measured_range_problem

    rotational = force_unit != "N"
    try:
        rows = parse_csv(text)
        problem = measured_range_problem([(r.deflection, r.force) for r in rows], rotational)  # as read, first
        pts = curve_points(rows, branch)
    except CurveDataError as exc:
        hint = "; on the command line: --branch rising|falling|mean" if "`branch" in str(exc) else ""
        raise ModelError(f"{name}: {exc}{hint}") from None
    problem = problem or measured_range_problem(pts, rotational)
    if problem:
        raise ModelError(f"{name}: {problem}")
    x = np.array([p[0] for p in pts])
    f = np.array([p[1] for p in pts])
    if not x[0] <= 0.0 <= x[-1]:
        raise ModelError(f"{name}: the points must span the origin (deflection 0): from {x[0]:g} to {x[-1]:g}")
    first = fit_five_range(pts)  # the local fit of F(0) stays where this law has no kink but at 0
    a, b, c, d = first.tuning
    tiny = 1e-6 * (x[-1] - x[0])
    off = zero_offset(x, f, (b if b < -tiny else a, c if c > tiny else d))
    shift = off.value if zero == "subtract" else 0.0
    if zero == "strict" and not off.explained_by_noise(ORIGIN_TOL * (np.abs(f).max() or 1.0)):
        if np.isfinite(off.standard_error):
            why = (f"F(0) = {off.value:.4g} +- {off.standard_error:.2g} {force_unit} (a local fit of the "
                   f"{off.points} points nearest 0), more than {off.sigmas:.3g} standard errors from 0 (noise "
                   f"alone goes that far in {FALSE_REFUSAL:g} of files: Student's t, {off.dof} degrees of freedom): "
                   "an offset the noise cannot explain")
        else:
            why = (f"it gives {off.value:.4g} at 0 (too few points near 0, {off.points}, to tell an offset from "
                   "noise)")
        raise ModelError(f"{name}: the curve must pass through the origin; {why}; a rig's zero offset is removed "
                         "with --zero subtract")
    branches: dict[str, list[tuple[float, float]]] = {}
    rising, falling = split_loop(rows)
    if falling is not None:
        branches = {part: [(r.deflection, r.force - shift) for r in rs] for part, rs in
                    (("rising", rising), ("falling", falling))}
    return FitData([(float(xi), float(fi - shift)) for xi, fi in zip(x, f)], first, off, zero == "subtract", branches)


def rounded(stiffness: Sequence[float], tuning: Sequence[float]) -> tuple[list[float], list[float]]:
    """The numbers as printed: stiffnesses to 6 significant digits, tuning points to 1e-4 (mm
    or deg)."""
    return [float(f"{k:.6g}") for k in stiffness], [round(float(t), 4) + 0.0 for t in tuning]


def toml_line(stiffness: Sequence[float], tuning: Sequence[float]) -> str:
    """``{ stiffness = [...], tuning = [...] }`` of the ``rounded`` numbers."""
    k, t = rounded(stiffness, tuning)
    return "{ stiffness = [" + ", ".join(f"{v:g}" for v in k) + "], tuning = [" + ", ".join(f"{v:g}" for v in t) + "] }"


def range_warnings(x: np.ndarray, stiffness: Sequence[float], tuning: Sequence[float], x_unit: str, k_unit: str) -> list[str]:
    """A line per range of the fit that holds fewer than ``fit.MIN_RANGE_POINTS`` of the
    deflections ``x``: its stiffness is not determined by the data."""
    from pms_analytic.model.fit import MIN_RANGE_POINTS, range_points

    out = []
    for i, n in enumerate(range_points(x, tuning)):
        if n >= MIN_RANGE_POINTS:
            continue
        held = "holds no point" if n == 0 else f"holds {n} point{'s' if n > 1 else ''}"
        out.append(f"{RANGE_NAMES[i]} {held}: k{i + 1} = {stiffness[i]:.4g} {k_unit} is not determined by the data "
                   f"(a range needs at least {MIN_RANGE_POINTS} points; tuning points "
                   + ", ".join(f"{t:g}" for t in tuning) + f" {x_unit}); measure further or use fewer ranges")
    return out
