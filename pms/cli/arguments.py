"""Command-line arguments shared by every ``pms`` command: the analysis options (their
choices, help and defaults come from ``pms_analytic.model.options``) and checked number types."""

from __future__ import annotations

import argparse
import math

from pms_analytic.model.model import LIMITS
from pms_analytic.model.options import CHOICES, DEFAULTS, HELP, Options


def number(text: str, *, positive: bool = False, nonneg: bool = False, quantity: str | None = None) -> float:
    """``text`` as a finite float (argparse.ArgumentTypeError otherwise), > 0 or >= 0 when
    asked, and inside the physical range ``pms_analytic.model.model.LIMITS[quantity]`` when a
    quantity is named."""
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: '{text}'") from None
    if not math.isfinite(x) or (positive and not x > 0) or (nonneg and not x >= 0):
        what = "a positive" if positive else "a non-negative" if nonneg else "a finite"
        raise argparse.ArgumentTypeError(f"must be {what} finite number, got '{text}'")
    if quantity is not None:
        problem = LIMITS[quantity].problem(x, zero_allowed=not positive)
        if problem:
            raise argparse.ArgumentTypeError(f"{problem} (the physical range of a {quantity})")
    return x


def strut_mass(text: str) -> float:
    """argparse type: a strut's mass, kg: positive, inside ``LIMITS['strut mass']``."""
    return number(text, positive=True, quantity="strut mass")


def positive(text: str) -> float:
    """argparse type: a positive finite number."""
    return number(text, positive=True)


def nonnegative(text: str) -> float:
    """argparse type: a non-negative finite number."""
    return number(text, nonneg=True)


def count(text: str) -> int:
    """argparse type: a whole number >= 1."""
    try:
        x = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a whole number: '{text}'") from None
    if x < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1: '{text}'")
    return x


def add_option(p: argparse.ArgumentParser, name: str) -> None:
    """Add ``--NAME`` for the analysis option ``name`` with its choices, help and default
    from ``pms_analytic.model.options``."""
    flag = "--" + name.replace("_", "-")
    if name == "strut_mass":
        p.add_argument(flag, type=strut_mass, metavar="KG", default=None,
                       help=HELP[name] + " (default: 1e-3 x the powertrain mass)")
        return
    default = getattr(DEFAULTS, name) if name != "rotational" else None
    shown = default if name != "rotational" else "set I, 'all', for generic; 'none' for simplified"
    p.add_argument(flag, choices=CHOICES[name], default=default, help=f"{HELP[name]} (default: {shown})")


def add_engine(p: argparse.ArgumentParser) -> None:
    """``--engine`` for a command that solves many designs (``pms sweep``, ``pms optimize``),
    where the compiled kernel is the default: its one-time compilation and the 0.5-1.5 s of
    loading numba pay off over thousands of design-cases, not over one model's few cases
    (``pms solve``, ``modes``, ``frf`` keep the numpy engine and never import numba)."""
    p.add_argument("--engine", choices=CHOICES["engine"], default="compiled",
                   help=f"{HELP['engine']} (default: compiled)")


def options_from(args: argparse.Namespace) -> Options:
    """The ``Options`` named on the command line (the defaults for options not offered)."""
    given = {k: getattr(args, k) for k in ("kinematics", "strut", "rotational", "method", "strut_mass", "engine")
             if getattr(args, k, None) is not None}
    return Options(**given)


def add_model(p: argparse.ArgumentParser, *, cases: bool = True) -> None:
    """MODEL, --strut and --rotational (and a repeatable --case, all cases by default)."""
    p.add_argument("model", help="model file (TOML)")
    if cases:
        p.add_argument("--case", action="append", metavar="NAME", help="load case (repeatable; default: all)")
    add_option(p, "strut")
    add_option(p, "rotational")


class Once(argparse.Action):
    """Store an option's value, refusing a second use (argparse would keep the last)."""

    def __call__(self, parser, namespace, values, option_string=None):
        if getattr(namespace, self.dest, None) is not None:
            parser.error(f"{option_string} is given twice: it takes exactly one {self.metavar}")
        setattr(namespace, self.dest, values)


#: the usage error of ``--format xlsx`` without a file to write the workbook to
XLSX_NEEDS_FILE = "argument --format: xlsx needs -o FILE.xlsx (a workbook is not text for a terminal)"


def xlsx_to_terminal(args: argparse.Namespace) -> bool:
    """``--format xlsx`` asked for with no ``-o FILE`` (or ``-o -``): refused (``XLSX_NEEDS_FILE``)."""
    return args.format == "xlsx" and (not args.output or args.output == "-")
