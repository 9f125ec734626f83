"""The ``pms`` command line: the dispatch.  Every command is a module of its own in
``pms.cli.commands`` with ``add_command(sub)``, listed in ``COMMANDS`` (a new command is a new
module and one entry there).

    pms solve MODEL [--case NAME]... [--kinematics paper|exact] [--strut generic|simplified]
              [--rotational all|strut-mount1|none] [--method newton|range-iteration]
              [--format text|json|csv|xlsx] [--preloads] [-o FILE]
    pms crosscheck MODEL [--case NAME]... [--strut ...] [--rotational ...] [--strut-mass KG]
              [--format text|json] [-o FILE]
    pms validate [--out validation/] [--models models/]
    pms mjcf | simulate | modes | sweep | optimize | fit-curve | fit-dynamic | frf | animate | layout | view ...  (pms CMD --help)

Exit status of solve: 0 every case converged (and met the model's [requirements]); 3 some
case did not converge (still printed, with converged false); 4 every case converged but a
requirement fails (printed with its margin); 6 every case converged but some answer of the
paper kinematics turns a body more than 10x its small-angle range (printed and said on
stderr: the answer is not meaningful there).  Of sweep: the same 0, 3 and 4 over every
design.  Of crosscheck: 0 all agree, 1 some case does not; of validate: 0 every comparison of
the report agrees, 1 some does not.  Always: 2 bad input or usage (one
line on stderr, no traceback); 5 a sweep that stopped before its table was written (``--limit``,
or its workers failed: the finished chunks are kept and ``--resume`` goes on); 130 interrupted
(Ctrl-C, SIGTERM or SIGHUP).
"""

from __future__ import annotations

import argparse
import importlib
import os
import signal
import sys
from collections.abc import Sequence
from typing import NoReturn


def _starting(signum, frame) -> None:
    """Ctrl-C while ``pms`` is still importing: exit 130 with one line, no traceback."""
    print("error: interrupted", file=sys.stderr)
    raise SystemExit(130)


if __name__ == "__main__" or os.path.basename(sys.argv[0] if sys.argv else "") in ("pms", "__main__.py"):
    signal.signal(signal.SIGINT, _starting)  # run as the program; main() puts back Python's KeyboardInterrupt

from pms_analytic.model.model import ModelError

from pms import __version__
from pms.studies.parallel import WorkerFault

#: the command modules (of this package), each with ``add_command(sub)``, and the commands
#: each registers (mujoco: mjcf and simulate), in the order ``pms --help`` lists them.  A
#: command line imports only the module of its command, so that ``pms solve`` never pays for
#: the others' imports.
COMMANDS: dict[str, tuple[str, ...]] = {
    "solve": ("solve",), "crosscheck": ("crosscheck",), "validate": ("validate",), "mujoco": ("mjcf", "simulate"),
    "modes": ("modes",), "sweep": ("sweep",), "optimize": ("optimize",), "fit": ("fit-curve",), "frf": ("frf",),
    "animate": ("animate",), "layout": ("layout",), "view": ("view",),
    "dynamic": ("fit-dynamic",)}

EXIT_USAGE, EXIT_UNFINISHED = 2, 5


class UsageError(Exception):
    """A mistake in the command line."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit 2 (argparse would print the usage too)
        raise UsageError(f"{self.prog}: {message}")


def command_of(argv: Sequence[str]) -> str | None:
    """The command a command line names (its first word that is a command), or None."""
    known = set().union(*COMMANDS.values())
    return next((a for a in argv if a in known), None)


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The argument parser of ``pms``: every command, or (``command`` given) the module of
    ``command`` only (the other modules are not imported)."""
    parser = _Parser(prog="pms", description="Quasi-static powertrain mounting system displacements "
                                             "(Shangguan & Chen 2012), cross-checked against MuJoCo.")
    parser.add_argument("--version", action="version", version=f"pms {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name, commands in COMMANDS.items():
        if command is None or command in commands:
            importlib.import_module(f"pms.cli.commands.{name}").add_command(sub)
    return parser


def _interrupt(signum, frame) -> None:
    """SIGTERM and SIGHUP end a command as Ctrl-C does (what it finished is kept)."""
    raise KeyboardInterrupt


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``pms``; returns the exit status."""
    if signal.getsignal(signal.SIGINT) is _starting:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    for sig in (getattr(signal, "SIGTERM", None), getattr(signal, "SIGHUP", None)):
        if sig is not None:
            try:
                signal.signal(sig, _interrupt)
            except (ValueError, OSError):  # not the main thread: leave the signal alone
                pass
    try:
        argv = sys.argv[1:] if argv is None else list(argv)
        args = build_parser(command_of(argv)).parse_args(argv)
        return args.func(args)
    except (UsageError, ModelError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except OSError as exc:
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"error: {where}{exc.strerror or exc}", file=sys.stderr)
        return EXIT_USAGE
    except WorkerFault as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_UNFINISHED
    except KeyboardInterrupt:
        try:
            print("error: interrupted", file=sys.stderr)
        except OSError:  # SIGHUP: the terminal may be gone
            pass
        return 130
    finally:
        _forget_uncaught_interrupt()


def _forget_uncaught_interrupt() -> None:
    """Keep the exit status that ``main`` returns under ``python -m``.

    CPython (3.11, 3.12) marks a KeyboardInterrupt as uncaught when it ends a string
    ``exec`` (as dataclasses and numba run their generated code), even one that is caught
    and handled later; under ``python -m`` the interpreter then ends itself by SIGINT (status
    -2) instead of the status ``main`` returned.  Every string ``exec`` clears that mark first,
    so one more, finishing normally, clears it."""
    exec("None")


def run() -> NoReturn:
    """The ``pms`` program: ``main`` on the command line, then exit with its status.  A Ctrl-C
    that lands after ``main`` returned is ignored: the work and its message are done, and a
    KeyboardInterrupt now would only replace the status by a traceback."""
    status = main()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    sys.exit(status)


if __name__ == "__main__":
    run()
