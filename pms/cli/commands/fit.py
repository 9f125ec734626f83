"""``pms fit-curve``: fit the paper's five-range curve to a rig's CSV.

    pms fit-curve FILE.csv [--direction translational|rotational] [--zero strict|subtract]
                  [--branch rising|falling|mean] [--plot FILE.png]

Reads the file as a model's ``file`` curve is read (comments, header, ``;`` or tab separated
with a decimal comma, a stroke in either direction, a loop's branch), fits k1..k5 and a, b,
c, d by least squares (``pms_analytic.model.fit``) to the data as measured (the law passes through
the origin, the noisy data need not) and prints the TOML to paste into a model file, in mm
and N/mm (rotational: deg and N m/deg), with the RMS and the largest force error of exactly
the numbers printed.  The data's F(0) comes from a local fit around zero
(``fit.zero_offset``): ``--zero strict`` refuses an F(0) further from zero than noise alone
puts it in a fraction ``fit.FALSE_REFUSAL`` of files (an offset the noise cannot explain),
``--zero subtract`` removes it.  A range of the fit that holds fewer than ``fit.MIN_RANGE_POINTS`` points is warned
about on stderr.  ``--plot`` writes a PNG of the data beside the fit (a loop: both branches
and their mean).  Bad input: one line, exit 2.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

from pms_analytic.model.fit import FiveRangeFit, ZeroOffset
from pms_analytic.model.model import ModelError

UNITS = {"translational": ("mm", "N", "N/mm"), "rotational": ("deg", "N m", "N m/deg")}
ORIGIN_TOL = 1e-9  #: |F(0)| up to this times the largest |force| passes through the origin (round-off)
RANGE_NAMES = ("range 1 (up to a)", "range 2 (a to b)", "range 3 (b to c)", "range 4 (c to d)", "range 5 (beyond d)")


def add_command(sub) -> None:
    """Register ``fit-curve`` on the ``pms`` subparsers ``sub``."""
    from pms_analytic.model.measured import BRANCHES

    p = sub.add_parser("fit-curve", help="fit a five-range curve (stiffness, tuning) to a rig's CSV")
    p.add_argument("csv", metavar="FILE.csv", help="deflection,force rows (mm and N, or deg and N m); ';' or tab "
                                                   "separated with a decimal comma also")
    p.add_argument("--direction", choices=tuple(UNITS), default="translational",
                   help="translational: mm and N; rotational: deg and N m (default: translational)")
    p.add_argument("--zero", choices=("strict", "subtract"), default="strict",
                   help="strict: refuse an F(0) that the noise cannot explain; subtract: remove F(0), estimated "
                        "from a local fit around zero (a rig's zero offset) (default: strict)")
    p.add_argument("--branch", choices=BRANCHES, default=None,
                   help="for a loop (the deflection changes direction): the rising-deflection branch, the "
                        "falling one, or the mean of both (loading and unloading: older names of rising and "
                        "falling)")
    p.add_argument("--plot", metavar="FILE.png", help="write a PNG of the data beside the fit")
    p.set_defaults(func=cmd_fit_curve)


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
    from pms_analytic.model.measured import CurveDataError, curve_points, parse_csv, split_loop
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


def rounded(stiffness, tuning) -> tuple[list[float], list[float]]:
    """The numbers as printed: stiffnesses to 6 significant digits, tuning points to 1e-4 (mm
    or deg)."""
    return [float(f"{k:.6g}") for k in stiffness], [round(float(t), 4) + 0.0 for t in tuning]


def toml_line(stiffness, tuning) -> str:
    """``{ stiffness = [...], tuning = [...] }`` of the ``rounded`` numbers."""
    k, t = rounded(stiffness, tuning)
    return "{ stiffness = [" + ", ".join(f"{v:g}" for v in k) + "], tuning = [" + ", ".join(f"{v:g}" for v in t) + "] }"


def range_warnings(x, stiffness, tuning, x_unit: str, k_unit: str) -> list[str]:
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


def cmd_fit_curve(args: argparse.Namespace) -> int:
    """``pms fit-curve``: print the fitted curve and its errors; returns the exit status."""
    import numpy as np

    from pms_analytic.model.fit import fit_five_range, summarise
    from pms_analytic.model.reader import read_text_file

    from pms.cli.files import STDOUT, write_output

    path = Path(args.csv)
    xu, fu, ku = UNITS[args.direction]
    text = read_text_file(path)  # a regular text file of bounded size, or one line saying why not
    data = fit_points(text, str(path), args.zero, args.branch, fu)
    pts = data.points
    fit = fit_five_range(pts) if data.subtracted else data.fit
    line = toml_line(fit.stiffness, fit.tuning)
    printed_k, printed_t = rounded(fit.stiffness, fit.tuning)  # the errors are those of what is printed
    x, f = np.array(pts).T
    shown = summarise(x, f, printed_k, printed_t)
    off = data.offset
    est = (f"{off.value:.4g} +- {off.standard_error:.2g} {fu}" if np.isfinite(off.standard_error)
           else f"{off.value:.4g} {fu}")
    est += f" (a local fit of the {off.points} points nearest 0, {off.window[0]:g} to {off.window[1]:g} {xu})"
    out = [f"# {path}: {shown.points} points from {x.min():g} to {x.max():g} {xu}, five-range least-squares fit "
           f"({args.direction}: stiffness in {ku}, tuning points in {xu})",
           f"# zero offset removed: F(0) = {est}" if data.subtracted else
           f"# F(0) of the data: {est}: noise, not an offset; fitted as measured",
           line,
           f"# RMS force error {shown.rms:.4g} {fu}; largest {shown.max_error:.4g} {fu} (at {shown.worst_at:g} {xu})"]
    for w in range_warnings(x, printed_k, printed_t, xu, ku):
        print(f"warning: {path}: {w}", file=sys.stderr)
    if args.plot:
        from pms import plots

        png = plots.curve_fit(x, f, shown.curve, f"{path.name}: five-range fit (RMS {shown.rms:.3g} {fu}, largest "
                                                 f"{shown.max_error:.3g} {fu})", xu, fu,
                              branches={f"{k} deflection": np.array(v) for k, v in data.branches.items()},
                              label=f"the {'mean of the branches' if args.branch in ('mean', None) else 'branch fitted'}"
                              if data.branches else "measured points")
        write_output(args.plot, png, inputs=[str(path)])
        out.append(f"# plot: {args.plot}")
    write_output(STDOUT, "\n".join(out) + "\n")
    return 0
