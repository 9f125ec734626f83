"""``pms solve``: solve and print the load cases of a model.

    pms solve MODEL [--case NAME]... [--kinematics paper|exact] [--strut generic|simplified]
              [--rotational all|strut-mount1|none] [--method newton|range-iteration]
              [--format text|json|csv] [-o FILE]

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
import sys
from typing import Any

from pms.cli.arguments import add_model, add_option, options_from
from pms.cli.files import emit, model_inputs

EXIT_OK, EXIT_NOT_CONVERGED, EXIT_REQUIREMENT = 0, 3, 4
EXIT_SMALL_ANGLE = 6  #: a paper-kinematics answer far beyond the small-angle range


def add_command(sub: argparse._SubParsersAction) -> None:
    """Register ``pms solve`` on the ``pms`` parser's subparsers ``sub``."""
    s = sub.add_parser("solve", help="solve the load cases of a model")
    add_model(s)
    add_option(s, "kinematics")
    add_option(s, "method")
    s.add_argument("--format", choices=("text", "json", "csv"), default="text",
                   help="text: the paper's tables; json: every number at full precision; csv: one row "
                        "per case and mount (default: text)")
    s.add_argument("-o", "--output", metavar="FILE", help="write to FILE instead of standard output")
    s.set_defaults(func=cmd_solve)


def cmd_solve(args: argparse.Namespace) -> int:
    """``pms solve``: solve and print the load cases; returns the exit status."""
    from pms.checks.kinematics import (
        SMALL_ANGLE_BROKEN,
        far_beyond_small_angles,
        paper_vs_exact,
    )
    from pms_analytic.model.output import render
    from pms_analytic.model.reader import read_model
    from pms_analytic.statics.analysis import analyse

    model = read_model(args.model)
    options = options_from(args)
    res = analyse(model, args.case, options=options)
    text = render(res, args.format, {c.name: c.description for c in model.load_cases})
    failed = False
    extra: dict[str, Any] = {}
    notes: list[str] = []
    if options.kinematics == "paper" and args.format != "csv":  # the kinematics MuJoCo checks, beside
        extra["kinematics_check"], lines = paper_vs_exact(model, res, args.case, options)
        notes += lines
    if model.requirements:  # pass or fail per case, with the margin (text and json; csv keeps its layout)
        from pms.report.requirements import solve_requirements

        more, lines, failed = solve_requirements(model, res, options, args.format == "text")
        extra.update(more)
        notes += lines
    if args.format == "json":
        import json

        text = json.dumps({**json.loads(text), **extra}, indent=2) + "\n"
    elif notes:
        text += "\n".join(notes) + "\n"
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
