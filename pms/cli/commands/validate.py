"""``pms validate``: regenerate the validation report and its figures.

    pms validate [--out validation/] [--models models/]

The report is ``pms.report.validation``: every model of --models solved in every
configuration, cross-checked against MuJoCo (statics, modes, frequency response) and, for the
paper's model, held to its published tables.  Exit status: 0 every comparison the report makes
agrees; 1 some comparison fails (the report is still written, and each failure is named on
stderr); 2 bad input (no model files).
"""

from __future__ import annotations

import argparse
import functools
import sys
from collections.abc import Callable
from pathlib import Path
from typing import NoReturn

EXIT_OK, EXIT_DISAGREE = 0, 1


def add_command(sub: argparse._SubParsersAction) -> None:
    """Register ``pms validate`` on the ``pms`` parser's subparsers ``sub``."""
    v = sub.add_parser("validate", help="regenerate the validation report and its figures")
    v.add_argument("--out", default="validation", metavar="DIR", help="output folder (default validation/)")
    v.add_argument("--models", default="models", metavar="DIR", help="folder of model files (default models/)")
    v.set_defaults(func=functools.partial(cmd_validate, fail=v.error))


def cmd_validate(args: argparse.Namespace, fail: Callable[[str], NoReturn]) -> int:
    """``pms validate``: write report.md and its figures; exit 0 when every comparison the
    report makes agrees, 1 otherwise (each failing one named on stderr)."""
    from pms.report import validation

    models = Path(args.models)
    if not models.is_dir() or not any(models.glob("*.toml")):
        fail(f"--models {models}: no model files (*.toml) there")
    runs = validation.run_models(models)
    written = validation.write_report(runs, Path(args.out), args.models)
    print(f"wrote {len(written)} files to {args.out}/")
    failed = validation.failures(runs)
    for line in failed:
        print(f"pms validate: FAILED: {line}", file=sys.stderr)
    if failed:
        print(f"pms validate: {len(failed)} comparison{'s' if len(failed) > 1 else ''} of the report failed "
              f"(see {args.out}/report.md)", file=sys.stderr)
    return EXIT_DISAGREE if failed else EXIT_OK
