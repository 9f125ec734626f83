"""``pms fit-curve``: fit the paper's five-range curve to a rig's CSV.

    pms fit-curve FILE.csv [--direction translational|rotational] [--zero strict|subtract]
                  [--branch loading|unloading|mean] [--plot FILE.png]

Reads the file as a model's ``file`` curve is read (comments, header, a loop's branch, the
zero offset), fits k1..k5 and a, b, c, d by least squares (``pms_analytic.fit``) and prints
the TOML to paste into a model file, in mm and N/mm (rotational: deg and N m/deg), with the
RMS and the largest force error of exactly the numbers printed.  ``--plot`` writes a PNG of
the data beside the fit.  Bad input: one line, exit 2.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from pms_analytic.model import ModelError

UNITS = {"translational": ("mm", "N", "N/mm"), "rotational": ("deg", "N m", "N m/deg")}
ORIGIN_TOL = 1e-9  #: |F(0)| up to this times the largest |force| passes through the origin


def add_command(sub) -> None:
    """Register ``fit-curve`` on the ``pms`` subparsers ``sub``."""
    p = sub.add_parser("fit-curve", help="fit a five-range curve (stiffness, tuning) to a rig's CSV")
    p.add_argument("csv", metavar="FILE.csv", help="deflection,force rows (mm and N, or deg and N m)")
    p.add_argument("--direction", choices=tuple(UNITS), default="translational",
                   help="translational: mm and N; rotational: deg and N m (default: translational)")
    p.add_argument("--zero", choices=("strict", "subtract"), default="strict",
                   help="strict: the data must pass through the origin; subtract: use F(x) - F(0) "
                        "(a rig's zero offset) (default: strict)")
    p.add_argument("--branch", choices=("loading", "unloading", "mean"), default=None,
                   help="for a loading/unloading loop: the branch to fit, or the mean of both")
    p.add_argument("--plot", metavar="FILE.png", help="write a PNG of the data beside the fit")
    p.set_defaults(func=cmd_fit_curve)


def fit_points(text: str, name: str, zero: str, branch: str | None) -> list[tuple[float, float]]:
    """The points of the CSV ``text`` (named ``name`` in errors) to fit: the branch of a
    loop, the zero offset removed (``zero`` 'subtract') or checked ('strict'); the file's
    units.  ModelError (one line naming the file and the line) on bad data."""
    import numpy as np

    from pms_analytic.measured import CurveDataError, curve_points, parse_csv

    try:
        pts = curve_points(parse_csv(text), branch)
    except CurveDataError as exc:
        hint = "; on the command line: --branch loading|unloading|mean" if "`branch" in str(exc) else ""
        raise ModelError(f"{name}: {exc}{hint}") from None
    x = np.array([p[0] for p in pts])
    f = np.array([p[1] for p in pts])
    if not x[0] <= 0.0 <= x[-1]:
        raise ModelError(f"{name}: the points must span the origin (deflection 0): from {x[0]:g} to {x[-1]:g}")
    offset = float(np.interp(0.0, x, f))  # straight lines between the points, as the model reads them
    if zero == "subtract":
        f = f - offset
    elif abs(offset) > ORIGIN_TOL * (np.abs(f).max() or 1.0):
        raise ModelError(f"{name}: the curve must pass through the origin; it gives {offset:g} at 0; a rig's "
                         "zero offset is removed with --zero subtract")
    return list(zip(x.tolist(), f.tolist()))


def rounded(stiffness, tuning) -> tuple[list[float], list[float]]:
    """The numbers as printed: stiffnesses to 6 significant digits, tuning points to 1e-4 (mm
    or deg)."""
    return [float(f"{k:.6g}") for k in stiffness], [round(float(t), 4) + 0.0 for t in tuning]


def toml_line(stiffness, tuning) -> str:
    """``{ stiffness = [...], tuning = [...] }`` of the ``rounded`` numbers."""
    k, t = rounded(stiffness, tuning)
    return "{ stiffness = [" + ", ".join(f"{v:g}" for v in k) + "], tuning = [" + ", ".join(f"{v:g}" for v in t) + "] }"


def cmd_fit_curve(args: argparse.Namespace) -> int:
    """``pms fit-curve``: print the fitted curve and its errors; returns the exit status."""
    import numpy as np

    from pms_analytic.fit import fit_five_range, summarise

    from .files import STDOUT, write_output

    path = Path(args.csv)
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise ModelError(f"{path}: not a text file (UTF-8)") from None
    except OSError as exc:
        raise ModelError(f"{path}: cannot read the file: {exc.strerror or exc}") from None
    pts = fit_points(text, str(path), args.zero, args.branch)
    fit = fit_five_range(pts)
    line = toml_line(fit.stiffness, fit.tuning)
    printed_k, printed_t = rounded(fit.stiffness, fit.tuning)  # the errors are those of what is printed
    x, f = np.array(pts).T
    shown = summarise(x, f, printed_k, printed_t)
    xu, fu, ku = UNITS[args.direction]
    out = [f"# {path}: {shown.points} points from {x.min():g} to {x.max():g} {xu}, five-range least-squares fit "
           f"({args.direction}: stiffness in {ku}, tuning points in {xu})",
           line,
           f"# RMS force error {shown.rms:.4g} {fu}; largest {shown.max_error:.4g} {fu} (at {shown.worst_at:g} {xu})"]
    if args.plot:
        from . import plots

        png = plots.curve_fit(x, f, shown.curve, f"{path.name}: five-range fit (RMS {shown.rms:.3g} {fu}, largest "
                                                 f"{shown.max_error:.3g} {fu})", xu, fu)
        write_output(args.plot, png, inputs=[str(path)])
        out.append(f"# plot: {args.plot}")
    write_output(STDOUT, "\n".join(out) + "\n")
    return 0
