"""``pms solve``: solve and print the load cases of a model.

    pms solve MODEL [--case NAME]... [--kinematics paper|exact] [--strut generic|simplified]
              [--rotational all|strut-mount1|none] [--method newton|range-iteration]
              [--format text|json|csv|xlsx] [--preloads] [-o FILE]

The answer is ``pms_analytic.statics.analysis.analyse``, printed by
``pms_analytic.model.output``; in paper kinematics the exact kinematics are solved beside it
(``pms.checks.kinematics``), and the model's [requirements] are checked on it
(``pms.report.requirements``).  Exit status: 0 every case converged (and met the model's
[requirements]); 3 some case did not converge (still printed, with converged false); 4 every
case converged but a requirement fails (printed with its margin); 6 every case converged but
some answer of the paper kinematics turns a body more than 10x its small-angle range (printed
and said on stderr: the answer is not meaningful there); 2 bad input.
"""

from __future__ import annotations

import argparse
import functools
import sys
from typing import Any, NoReturn
from collections.abc import Callable

from pms.cli.arguments import XLSX_NEEDS_FILE, add_model, add_option, options_from, xlsx_to_terminal
from pms.files import emit, model_inputs

EXIT_OK, EXIT_NOT_CONVERGED, EXIT_REQUIREMENT = 0, 3, 4
EXIT_SMALL_ANGLE = 6  #: a paper-kinematics answer far beyond the small-angle range


def add_command(sub: argparse._SubParsersAction) -> None:
    """Register ``pms solve`` on the ``pms`` parser's subparsers ``sub``."""
    s = sub.add_parser("solve", help="solve the load cases of a model")
    add_model(s)
    add_option(s, "kinematics")
    add_option(s, "method")
    s.add_argument("--format", choices=("text", "json", "csv", "xlsx"), default="text",
                   help="text: the static preload table, then the paper's tables; json: every number at full "
                        "precision; csv: one row per case and mount; xlsx: a spreadsheet (needs -o FILE.xlsx) with "
                        "the load cases, the preloads, the results, the modes and the requirements (default: text)")
    s.add_argument("--preloads", action="store_true",
                   help="only the static (1 g) preload table: per mount the deflection, the spring force along its "
                        "axes, the tangent rate there and the reaction (text, csv or json)")
    s.add_argument("-o", "--output", metavar="FILE", help="write to FILE instead of standard output")
    s.set_defaults(func=functools.partial(cmd_solve, fail=s.error))


def cmd_solve(args: argparse.Namespace, fail: Callable[[str], NoReturn]) -> int:
    """``pms solve``: solve and print the load cases; returns the exit status (``fail``: a
    usage error, exit 2)."""
    from pms.checks.kinematics import (
        SMALL_ANGLE_BROKEN,
        far_beyond_small_angles,
        paper_vs_exact,
    )
    from pms_analytic.model.output import json_text, render
    from pms_analytic.model.reader import read_model
    from pms_analytic.statics.analysis import analyse

    if args.format == "xlsx" and args.preloads:
        fail("argument --format: xlsx does not go with --preloads (the workbook has a preloads sheet)")
    if xlsx_to_terminal(args):
        fail(XLSX_NEEDS_FILE)
    model = read_model(args.model)
    options = options_from(args)
    if args.preloads:
        return _preloads(args, analyse(model, [], options=options))
    res = analyse(model, args.case, options=options)
    text = "" if args.format == "xlsx" else render(res, args.format, {c.name: c.description for c in model.load_cases})
    failed = False
    extra: dict[str, Any] = {}
    notes: list[str] = []
    if options.kinematics == "paper" and args.format not in ("csv", "xlsx"):  # the kinematics MuJoCo checks, beside
        extra["kinematics_check"], lines = paper_vs_exact(model, res, args.case, options)
        notes += lines
    if model.requirements:  # pass or fail per case, with the margin (text and json; csv keeps its layout)
        from pms.report.requirements import solve_requirements

        more, lines, failed = solve_requirements(model, res, options, args.format == "text")
        extra.update(more)
        notes += lines
    if args.format == "json" and extra:
        import json

        text = json_text({**json.loads(text), **extra}) + "\n"
    elif notes:
        text += "\n".join(notes) + "\n"
    if args.format == "xlsx":
        emit(_workbook(res, extra.get("requirements")), args.output, model_inputs(args.model))
    else:
        emit(text, args.output, model_inputs(args.model))
    if not res.all_converged:
        return EXIT_NOT_CONVERGED
    broken = far_beyond_small_angles(res.cases)
    for name, turn in broken:
        print(f"warning: {args.model}: load case '{name}': a body turns {turn:.1f} deg, more than {SMALL_ANGLE_BROKEN:g} "
              f"times the small-angle range of the paper kinematics: the answer is not meaningful; use --kinematics "
              f"exact (exit status {EXIT_SMALL_ANGLE})", file=sys.stderr)
    if broken:
        return EXIT_SMALL_ANGLE
    return EXIT_REQUIREMENT if failed else EXIT_OK


def _preloads(args: argparse.Namespace, res: Any) -> int:
    """``pms solve --preloads``: the static preload table alone; exit 3 when the static
    equilibrium did not converge."""
    from pms_analytic.model.output import preloads_csv, preloads_json, preload_text

    if args.format == "csv":
        text = preloads_csv(res)
    elif args.format == "json":
        text = preloads_json(res)
    else:
        text = "\n".join(preload_text(res)) + "\n"
    emit(text, args.output, model_inputs(args.model))
    return EXIT_OK if res.static.converged else EXIT_NOT_CONVERGED


def _workbook(res: Any, requirements: Any) -> bytes:
    """The spreadsheet of ``pms solve --format xlsx`` (``pms.report.spreadsheet``): the modes
    at the dead weight and at every converged case when the model gives an inertia."""
    from pms.report.spreadsheet import solve_sheets, workbook

    modes = None
    if res.model.powertrain.inertia is not None:
        from pms_analytic.linear.modes import operating_modes

        modes = operating_modes(res, ["static", *(c.name for c in res.cases if c.converged)])
    return workbook(solve_sheets(res, modes, requirements))
