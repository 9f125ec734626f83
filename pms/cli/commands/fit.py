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
from pathlib import Path

UNITS = {"translational": ("mm", "N", "N/mm"), "rotational": ("deg", "N m", "N m/deg")}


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


def cmd_fit_curve(args: argparse.Namespace) -> int:
    """``pms fit-curve``: print the fitted curve and its errors; returns the exit status."""
    import numpy as np

    from pms.files import STDOUT, write_output
    from pms_analytic.model.fit import fit_five_range, summarise
    from pms_analytic.model.fit_curve import (
        fit_points,
        range_warnings,
        rounded,
        toml_line,
    )
    from pms_analytic.model.reader import read_text_file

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
