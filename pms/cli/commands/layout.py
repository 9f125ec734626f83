"""``pms layout``: the system drawn in a top, a side, a front and an isometric view.

    pms layout MODEL [--case NAME] [--kinematics paper|exact] [--strut ...] [--rotational ...]
               -o FILE.png|FILE.svg

PCS axes at the CG, a schematic powertrain box, every mount named with its local frame
u v w, the struts and their bodies, the torque roll axis and the elastic axis at the dead
weight (when the model gives powertrain.inertia and crank_axis), and a table of the mount
points in mm (``pms.report.layout``, ``pms.plots.layout_views``).  ``--case NAME``: that load
case's displaced powertrain and struts drawn over the layout at rest, the displacements
enlarged so that the largest is drawn as 10 % of the layout's size; the scale is printed
on stderr and in the figure.  The format follows the file's suffix.

Exit status: 0; 2 bad input (one line on stderr); 3 the case's solve did not converge (the
figure is not written).
"""

from __future__ import annotations

import functools
import sys
from pathlib import Path

from pms.cli.arguments import add_model, add_option, options_from
from pms.files import model_inputs, write_output

FORMATS = {".png": "png", ".svg": "svg"}  #: the output suffixes and their image formats


def add_command(sub) -> None:
    """Register ``pms layout`` on the ``pms`` parser's subparsers ``sub``."""
    p = sub.add_parser("layout", help="the layout in three views and an isometric one (PNG or SVG)")
    add_model(p, cases=False)
    p.add_argument("--case", metavar="NAME", help="draw this load case's displaced powertrain over the layout")
    add_option(p, "kinematics")
    p.add_argument("-o", "--output", required=True, metavar="FILE.png|FILE.svg", help="the figure to write")
    p.set_defaults(func=functools.partial(cmd_layout, fail=p.error))


def cmd_layout(args, fail) -> int:
    """``pms layout``; returns the exit status."""
    from pms.report.layout import layout_figure
    from pms_analytic.model.reader import read_model
    from pms_analytic.statics.analysis import analyse

    fmt = FORMATS.get(Path(args.output).suffix.lower())
    if fmt is None:
        fail(f"argument -o/--output: {args.output}: the file name must end in .png or .svg")
        return 2  # fail raises; this is for the type checker
    model = read_model(args.model)
    system = analyse(model, [args.case] if args.case else [], options=options_from(args))
    if args.case and not system.case(args.case).converged:
        print(f"error: {args.model}: load case '{args.case}': the equilibrium did not converge (pms solve gives the "
              "details); no figure written", file=sys.stderr)
        return 3
    fig = layout_figure(model, case=args.case, fmt=fmt, system=system)
    write_output(args.output, fig.data, inputs=model_inputs(args.model))
    said = f"; load case {args.case} drawn {fig.scale:.3g} times enlarged (largest displacement {fig.largest_mm:.3g} " \
           "mm)" if args.case else ""
    note = f"; {fig.axes_note}" if fig.axes_note else ""
    print(f"pms layout: {args.output} written{said}{note}", file=sys.stderr)
    return 0
