"""The ``pms`` command line.

    pms solve MODEL [--case NAME]... [--kinematics paper|exact] [--strut generic|simplified]
              [--rotational all|strut-mount1|none] [--method newton|range-iteration]
              [--format text|json|csv] [-o FILE]

    pms crosscheck MODEL [--case NAME]... [--strut ...] [--rotational ...] [--format text|json]
    pms mjcf MODEL [--strut ...] [--rotational ...] -o FILE.xml
    pms simulate MODEL --case NAME [--ramp SECONDS] [--duration SECONDS] [-o FILE.csv]
    pms validate [--out validation/] [--models models/]

Exit status of solve: 0 every case converged; 3 some case did not converge (still printed,
with converged false).  Of crosscheck: 0 all agree, 1 some case does not.  Always: 2 bad input
or usage (one line on stderr, no traceback).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Sequence

from .files import atomic_write
from .mujoco_commands import add_commands
from pms_analytic.model import ROTATIONAL_SETS, STRUT_MODELS, ModelError

EXIT_OK, EXIT_DISAGREE, EXIT_USAGE, EXIT_NOT_CONVERGED = 0, 1, 2, 3


class UsageError(Exception):
    """A mistake in the command line."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit 2 (argparse would print the usage too)
        raise UsageError(f"{self.prog}: {message}")


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("model", help="model file (TOML)")
    p.add_argument("--case", action="append", metavar="NAME", help="load case (repeatable; default: all)")
    p.add_argument("--strut", choices=STRUT_MODELS, default="generic", help="strut model (default generic)")
    p.add_argument("--rotational", choices=ROTATIONAL_SETS, default=None,
                   help="rotational-stiffness set for the generic model (default all)")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``pms``."""
    parser = _Parser(prog="pms", description="Quasi-static powertrain mounting system displacements "
                                             "(Shangguan & Chen 2012), cross-checked against MuJoCo.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    s = sub.add_parser("solve", help="solve the load cases of a model")
    _common(s)
    s.add_argument("--kinematics", choices=("paper", "exact"), default="paper",
                   help="paper: the paper's reading (reproduces its tables); exact: finite rotations")
    s.add_argument("--method", choices=("newton", "range-iteration"), default="newton")
    s.add_argument("--format", choices=("text", "json", "csv"), default="text")
    s.add_argument("-o", "--output", metavar="FILE", help="write to FILE instead of standard output")
    s.set_defaults(func=cmd_solve)
    c = sub.add_parser("crosscheck", help="check the exact-kinematics answers against MuJoCo")
    _common(c)
    c.add_argument("--strut-mass", type=float, metavar="KG", help="mass of MuJoCo's strut bodies")
    c.add_argument("--format", choices=("text", "json"), default="text")
    c.add_argument("-o", "--output", metavar="FILE", help="write to FILE instead of standard output")
    c.set_defaults(func=cmd_crosscheck)
    v = sub.add_parser("validate", help="regenerate the validation report and its figures")
    v.add_argument("--out", default="validation", metavar="DIR", help="output folder (default validation/)")
    v.add_argument("--models", default="models", metavar="DIR", help="folder of model files (default models/)")
    v.set_defaults(func=cmd_validate)
    add_commands(sub, _common)
    return parser


def _emit(text: str, output: str | None, inputs: Sequence[str] = ()) -> None:
    """Write ``text`` to ``-o output`` (standard output when not given, or ``-``); refuses
    an output that is one of ``inputs`` (the model files read)."""
    from .files import STDOUT, write_output

    write_output(STDOUT if output is None else output, text, inputs=inputs)


def cmd_solve(args) -> int:
    """``pms solve``: solve and print the load cases; returns the exit status."""
    from pms_analytic.analysis import analyse
    from pms_analytic.output import render
    from pms_analytic.reader import read_model

    model = read_model(args.model)
    res = analyse(model, args.case, kinematics=args.kinematics, strut=args.strut,
                  rotational=args.rotational, method=args.method)
    _emit(render(res, args.format, {c.name: c.description for c in model.load_cases}), args.output, [args.model])
    return EXIT_OK if res.all_converged else EXIT_NOT_CONVERGED


def cmd_crosscheck(args) -> int:
    """``pms crosscheck``: analytic exact vs MuJoCo settled vs MuJoCo Newton; exit 0 when
    every case that must agree does, 1 otherwise."""
    import json

    from .crosscheck import crosscheck, crosscheck_dict, crosscheck_text
    from pms_analytic.reader import read_model

    if args.strut_mass is not None and not args.strut_mass > 0:
        raise UsageError(f"pms crosscheck: --strut-mass must be positive, got {args.strut_mass}")
    cc = crosscheck(read_model(args.model), args.case, strut=args.strut, rotational=args.rotational,
                    strut_mass=args.strut_mass)
    text = json.dumps(crosscheck_dict(cc), indent=2) + "\n" if args.format == "json" else crosscheck_text(cc)
    _emit(text, args.output, [args.model])
    return EXIT_OK if cc.all_agree else EXIT_DISAGREE


def cmd_validate(args) -> int:
    """``pms validate``: write report.md and its figures; exit 0 when every cross-check that
    must agree does, 1 otherwise."""
    from .report import generate

    models = Path(args.models)
    if not models.is_dir() or not any(models.glob("*.toml")):
        raise UsageError(f"pms validate: --models {models}: no model files (*.toml) there")
    written = generate(models, Path(args.out))
    print(f"wrote {len(written)} files to {args.out}/")
    return EXIT_OK


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``pms``; returns the exit status."""
    try:
        args = build_parser().parse_args(argv)
        return args.func(args)
    except (UsageError, ModelError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except OSError as exc:
        print(f"error: {exc.filename or ''}: {exc.strerror or exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("error: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
