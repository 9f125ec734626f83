"""``pms crosscheck``: the exact-kinematics answers against MuJoCo's, settled and Newton.

    pms crosscheck MODEL [--case NAME]... [--strut ...] [--rotational ...] [--strut-mass KG]
              [--format text|json] [-o FILE]

The check is ``pms.checks.statics.crosscheck``.  Exit status: 0 all agree, 1 some case does
not; 2 bad input.
"""

from __future__ import annotations

import argparse

from pms.cli.arguments import add_model, add_option, options_from
from pms.files import emit, model_inputs

EXIT_OK, EXIT_DISAGREE = 0, 1


def add_command(sub: argparse._SubParsersAction) -> None:
    """Register ``pms crosscheck`` on the ``pms`` parser's subparsers ``sub``."""
    c = sub.add_parser("crosscheck", help="check the exact-kinematics answers against MuJoCo")
    add_model(c)
    add_option(c, "strut_mass")
    c.add_argument("--format", choices=("text", "json"), default="text", help="output format (default: text)")
    c.add_argument("-o", "--output", metavar="FILE", help="write to FILE instead of standard output")
    c.set_defaults(func=cmd_crosscheck)


def cmd_crosscheck(args: argparse.Namespace) -> int:
    """``pms crosscheck``: analytic exact vs MuJoCo settled vs MuJoCo Newton; exit 0 when
    every case that must agree does, 1 otherwise."""
    import json

    from pms.checks.statics import crosscheck, crosscheck_dict, crosscheck_text
    from pms_analytic.model.reader import read_model

    cc = crosscheck(read_model(args.model), args.case, options=options_from(args))
    text = json.dumps(crosscheck_dict(cc), indent=2) + "\n" if args.format == "json" else crosscheck_text(cc)
    emit(text, args.output, model_inputs(args.model))
    return EXIT_OK if cc.all_agree else EXIT_DISAGREE
