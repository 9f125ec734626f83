"""``pms modes``: the six rigid-body modes at the dead-weight point and at load cases.

    pms modes MODEL [--case NAME]... [--static] [--kinematics paper|exact]
              [--strut generic|simplified] [--rotational ...] [--no-dynamic] [--constant-factor]
              [--format text|json|csv|xlsx] [-o FILE]
              [--strut-mass KG] [--crosscheck] [--plot FILE.png]

``--strut-mass KG``: every strut a rod of that mass (``model.strut_inertia``, the inertia
MuJoCo gives it): the six powertrain modes from the full eigenproblem, the struts' own modes
listed separately (default: massless struts, condensed statically).  ``--crosscheck``: the
frequencies at every operating point against MuJoCo's linearisation of its own forces at its
own static answer (``pms.checks.modes``: exact kinematics, static tangent stiffness, the same
strut mass or massless), required to agree to ``tolerances.MODES_REL``.  ``--plot FILE.png``:
the mode shapes of every operating point drawn into FILE.png (``plots.mode_shapes``).

Exit status: 0 (an unstable operating point is reported, stable false, with status 0); 1 when
``--crosscheck`` finds a frequency that does not agree; 2 for bad input (a model without
powertrain.inertia among it); 3 when an operating point's solve did not converge (its modes
are not computed).
"""

from __future__ import annotations

import argparse
import functools
import json
import sys
from collections.abc import Callable, Sequence
from typing import NoReturn

from pms.cli.arguments import XLSX_NEEDS_FILE, add_model, add_option, options_from, strut_mass, xlsx_to_terminal
from pms.files import emit, model_inputs, write_output
from pms.cli.formats.body_modes import body_modes_dict, body_modes_lines
from pms.cli.formats.modes import extras_dict, modes_csv, modes_dict, modes_text, plot_shapes
from pms_analytic.linear.modal_energy import mode_extras
from pms_analytic.linear.modes import (massless_strut_difference, operating_body_modes, operating_modes,
                                       operating_modes_with_struts)
from pms_analytic.model.model import ModelError
from pms_analytic.model.options import Options
from pms_analytic.model.reader import read_model
from pms_analytic.statics.analysis import SolvedSystem, analyse

STATIC = "static"
#: --strut-mass below this fraction of the powertrain's mass is refused: the struts' own modes
#: would lie so far above the powertrain's that the full eigenproblem loses the powertrain
#: modes' digits (measured on the paper's model: 5e-8 relative at 1e-7 of the mass, 7e-7 at
#: 1.5e-11, 4 % at 1.5e-14)
STRUT_MASS_MIN_FRACTION = 1e-7


def add_command(sub: argparse._SubParsersAction) -> None:
    """Register ``pms modes`` on the ``pms`` parser's subparsers ``sub``."""
    p = sub.add_parser("modes", help="the six rigid-body modes at the dead weight and at load cases")
    add_model(p)
    p.add_argument("--static", action="store_true",
                   help="the dead-weight point (always reported, first; the flag only says so)")
    add_option(p, "kinematics")
    p.add_argument("--no-dynamic", action="store_true",
                   help="ignore the mounts' dynamic_factor (use the static tangent stiffness)")
    p.add_argument("--constant-factor", action="store_true",
                   help="leave out the modes at the stiffness of their own frequency (the mounts' dynamic_stiffness "
                        "tables, hydraulic and maxwell laws): the constant-factor modes only")
    p.add_argument("--format", choices=("text", "json", "csv", "xlsx"), default="text",
                   help="text: the tables of a report; json: every number; csv: one row per operating point "
                        "and mode; xlsx: a spreadsheet (needs -o FILE.xlsx): the modes with their kinetic energy "
                        "distribution, and with --crosscheck the CSV's rows (default: text)")
    p.add_argument("-o", "--output", metavar="FILE", help="write to FILE instead of standard output")
    p.add_argument("--strut-mass", type=strut_mass, metavar="KG", default=None,
                   help="give every strut this mass, kg (a rod, the inertia MuJoCo gives it): the six powertrain "
                        "modes from the full eigenproblem and the struts' own modes listed (default: massless "
                        "struts, condensed statically)")
    p.add_argument("--crosscheck", action="store_true",
                   help="check the frequencies at every operating point against MuJoCo's linearisation of its own "
                        "forces (exact kinematics, static tangent stiffness); exit status 1 when one disagrees")
    p.add_argument("--plot", metavar="FILE.png", help="draw the mode shapes of every operating point into FILE.png")
    p.set_defaults(func=functools.partial(cmd_modes, fail=p.error))


def solve_points(model_path: str, cases: Sequence[str] | None, options: Options) -> tuple[SolvedSystem, list[str]]:
    """The solved system and its operating points: 'static' first, then the named cases."""
    model = read_model(model_path)
    if model.powertrain.inertia is None:
        raise ModelError(f"{model.source}: powertrain.inertia: not given; modes need the powertrain's inertia "
                         "([Ixx, Iyy, Izz, Ixy, Ixz, Iyz], kg m^2)")
    names = list(dict.fromkeys(cases or []))
    system = analyse(model, names, options=options)
    return system, [STATIC] + names


def cmd_modes(args: argparse.Namespace, fail: Callable[[str], NoReturn]) -> int:
    """``pms modes``; returns the exit status (``fail``: a usage error, exit 2)."""
    if xlsx_to_terminal(args):
        fail(XLSX_NEEDS_FILE)
    system, names = solve_points(args.model, args.case, options_from(args))
    pt_mass = system.model.powertrain.mass
    if args.strut_mass is not None and args.strut_mass < STRUT_MASS_MIN_FRACTION * pt_mass:
        raise ModelError(f"pms modes: argument --strut-mass: {args.strut_mass:g} kg is below {STRUT_MASS_MIN_FRACTION:g} "
                         f"of the powertrain's mass ({pt_mass:g} kg in {args.model}): the eigenproblem would lose the "
                         "powertrain modes' digits; leave --strut-mass out for massless struts")
    bad = [c.name for c in system.cases if not c.converged]
    if bad:
        print(f"error: {args.model}: load case {', '.join(bad)}: the equilibrium did not converge, so it has no "
              "modes (pms solve gives the details)", file=sys.stderr)
        return 3
    dynamic = not args.no_dynamic
    struts = None
    if args.strut_mass is not None:
        points, struts = operating_modes_with_struts(system, names, args.strut_mass, dynamic=dynamic)
    else:
        points = operating_modes(system, names, dynamic=dynamic)
    check = None
    if args.crosscheck:
        from pms.checks.modes import check_printed

        check = check_printed(system, args.strut_mass, dynamic, points, struts)
    extra = mode_extras(system, names, points, dynamic, args.strut_mass is None, not args.constant_factor)
    text: str | bytes
    model = system.model
    several = bool(model.bodies) or any(s.mass is not None for s in model.struts) or args.strut_mass is not None
    every = operating_body_modes(system, names, dynamic=dynamic, strut_mass=args.strut_mass) if several else []
    notes = massless_strut_difference(system, names, dynamic=dynamic)
    if args.format == "json":
        text = json.dumps({**modes_dict(system, points, dynamic, struts, check), **extras_dict(extra),
                           **(body_modes_dict(every, notes) if several else {})}, indent=2) + "\n"
    elif args.format == "csv":
        text = modes_csv(points, check)
    elif args.format == "xlsx":
        from pms.report.spreadsheet import csv_sheet, modes_sheet, workbook

        text = workbook([modes_sheet(points)] + ([csv_sheet("crosscheck", modes_csv(points, check))] if check else []))
    else:
        text = modes_text(system, points, dynamic, struts, check, extra) + "\n".join(
            [""] + body_modes_lines(every, notes) if several else [])
    if args.plot:
        write_output(args.plot, plot_shapes(system, points), inputs=model_inputs(args.model) + ([args.output] if args.output else []))
        print(f"pms modes: mode shapes of {', '.join(m.name for m in points)} written to {args.plot}", file=sys.stderr)
    emit(text, args.output, model_inputs(args.model))
    return 1 if check is not None and not check.all_agree else 0
