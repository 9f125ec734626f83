"""The ``pms`` command line: solve, crosscheck and validate here; every other command is a
module of its own in ``pms.cli.commands`` with ``add_command(sub)``, listed in ``COMMANDS`` (a new command is a new
module and one entry there).

    pms solve MODEL [--case NAME]... [--kinematics paper|exact] [--strut generic|simplified]
              [--rotational all|strut-mount1|none] [--method newton|range-iteration]
              [--format text|json|csv] [-o FILE]
    pms crosscheck MODEL [--case NAME]... [--strut ...] [--rotational ...] [--strut-mass KG]
              [--format text|json] [-o FILE]
    pms validate [--out validation/] [--models models/]
    pms mjcf | simulate | modes | sweep | optimize | fit-curve | fit-dynamic | frf | animate ...  (pms CMD --help)

Exit status of solve: 0 every case converged (and met the model's [requirements]); 3 some
case did not converge (still printed, with converged false); 4 every case converged but a
requirement fails (printed with its margin); 6 every case converged but some answer of the
paper kinematics turns a body more than 10x its small-angle range (printed and said on
stderr: the answer is not meaningful there).  Of sweep: the same 0, 3 and 4 over every
design.  Of crosscheck: 0 all agree, 1 some case does not.  Always: 2 bad input or usage (one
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
from pathlib import Path
from typing import Sequence


def _starting(signum, frame) -> None:
    """Ctrl-C while ``pms`` is still importing: exit 130 with one line, no traceback."""
    print("error: interrupted", file=sys.stderr)
    raise SystemExit(130)


if os.path.basename(sys.argv[0] if sys.argv else "") in ("pms", "__main__.py"):  # run as the program
    signal.signal(signal.SIGINT, _starting)  # main() puts back Python's KeyboardInterrupt

from pms_analytic.model.model import ModelError

from pms import __version__
from pms.cli.arguments import add_model, add_option, options_from
from pms.cli.files import emit, model_inputs
from pms.studies.parallel import WorkerFault

#: the command modules (of this package), each with ``add_command(sub)``, and the commands
#: each registers (mujoco: mjcf and simulate).  A command line imports only the
#: module of its command, so that ``pms solve`` never pays for the others' imports.
COMMANDS: dict[str, tuple[str, ...]] = {
    "mujoco": ("mjcf", "simulate"), "modes": ("modes",), "sweep": ("sweep",),
    "optimize": ("optimize",), "fit": ("fit-curve",), "frf": ("frf",), "animate": ("animate",),
    "dynamic": ("fit-dynamic",)}

EXIT_OK, EXIT_DISAGREE, EXIT_USAGE, EXIT_NOT_CONVERGED, EXIT_REQUIREMENT, EXIT_UNFINISHED = 0, 1, 2, 3, 4, 5
EXIT_SMALL_ANGLE = 6  #: solve: a paper-kinematics answer far beyond the small-angle range
SMALL_ANGLE_BROKEN = 10.0  #: a paper-kinematics answer that turns a body this many times its small-angle range


class UsageError(Exception):
    """A mistake in the command line."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit 2 (argparse would print the usage too)
        raise UsageError(f"{self.prog}: {message}")


def _common(p: argparse.ArgumentParser) -> None:
    add_model(p)


def command_of(argv: Sequence[str]) -> str | None:
    """The command a command line names (its first word that is a command), or None."""
    known = {"solve", "crosscheck", "validate"}.union(*COMMANDS.values())
    return next((a for a in argv if a in known), None)


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The argument parser of ``pms``: every command, or (``command`` given) the built-in
    ones and the module of ``command`` only (the other modules are not imported)."""
    parser = _Parser(prog="pms", description="Quasi-static powertrain mounting system displacements "
                                             "(Shangguan & Chen 2012), cross-checked against MuJoCo.")
    parser.add_argument("--version", action="version", version=f"pms {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    s = sub.add_parser("solve", help="solve the load cases of a model")
    _common(s)
    add_option(s, "kinematics")
    add_option(s, "method")
    s.add_argument("--format", choices=("text", "json", "csv"), default="text",
                   help="text: the paper's tables; json: every number at full precision; csv: one row "
                        "per case and mount (default: text)")
    s.add_argument("-o", "--output", metavar="FILE", help="write to FILE instead of standard output")
    s.set_defaults(func=cmd_solve)
    c = sub.add_parser("crosscheck", help="check the exact-kinematics answers against MuJoCo")
    _common(c)
    add_option(c, "strut_mass")
    c.add_argument("--format", choices=("text", "json"), default="text", help="output format (default: text)")
    c.add_argument("-o", "--output", metavar="FILE", help="write to FILE instead of standard output")
    c.set_defaults(func=cmd_crosscheck)
    v = sub.add_parser("validate", help="regenerate the validation report and its figures")
    v.add_argument("--out", default="validation", metavar="DIR", help="output folder (default validation/)")
    v.add_argument("--models", default="models", metavar="DIR", help="folder of model files (default models/)")
    v.set_defaults(func=cmd_validate)
    for name, commands in COMMANDS.items():
        if command is None or command in commands:
            importlib.import_module(f"pms.cli.commands.{name}").add_command(sub)
    return parser


def cmd_solve(args) -> int:
    """``pms solve``: solve and print the load cases; returns the exit status."""
    from pms_analytic.statics.analysis import analyse
    from pms_analytic.model.output import render
    from pms_analytic.model.reader import read_model

    model = read_model(args.model)
    options = options_from(args)
    res = analyse(model, args.case, options=options)
    text = render(res, args.format, {c.name: c.description for c in model.load_cases})
    failed = False
    extra: dict = {}
    notes: list[str] = []
    if options.kinematics == "paper" and args.format != "csv":  # the kinematics MuJoCo checks, beside
        extra["kinematics_check"], lines = _exact_check(model, res, args.case, options)
        notes += lines
    if model.requirements:  # pass or fail per case, with the margin (text and json; csv keeps its layout)
        from pms_analytic.model.requirements import on_mounts

        from pms.report.requirements import check_rows, check_solved, requirements_text

        names = {m.name for m in res.cases[0].mounts} if res.cases else set(res.assembly.names)
        reqs, absent = on_mounts(model.requirements, names)
        rows = check_rows(check_solved(res, reqs), [c.name for c in res.cases])
        failed = not all(r["satisfied"] for r in rows)
        extra["requirements"] = rows
        if absent:
            extra["requirements_not_applicable"] = [r.label for r in absent]
        if args.format == "text":
            notes += ["", requirements_text(rows).rstrip("\n")] if rows else []
            if absent:
                notes.append(f"Not checked under --strut {options.strut} (the {options.strut} strut model has no such "
                             "mount; the exit status is as if they were absent): "
                             + "; ".join(r.label for r in absent))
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


def far_beyond_small_angles(cases) -> list[tuple[str, float]]:
    """(name, largest turn deg) of every case (``CaseResult``) flagged ``small_angle_exceeded``
    whose bodies turn more than SMALL_ANGLE_BROKEN x tolerances.SMALL_ANGLE_LIMIT_DEG."""
    import math

    from pms_analytic.model.tolerances import SMALL_ANGLE_LIMIT_DEG

    out = []
    for c in cases:
        turn = max((math.hypot(*b.rotation_deg) for b in c.bodies), default=math.hypot(*c.cg_rotation_deg))
        if c.small_angle_exceeded and turn > SMALL_ANGLE_BROKEN * SMALL_ANGLE_LIMIT_DEG:
            out.append((c.name, turn))
    return out


def _exact_check(model, res, cases, options) -> tuple[dict, list[str]]:
    """The paper-kinematics answers ``res`` beside the exact kinematics' (solved here, in
    milliseconds): the JSON entry and the text lines naming each case that differs by more
    than ``tolerances.PAPER_EXACT_MM`` / ``PAPER_EXACT_DEG``."""
    from pms_analytic.model import tolerances as tol
    from pms_analytic.statics.analysis import analyse

    from pms.checks.statics import largest

    exact = analyse(model, cases, options=options.with_(kinematics="exact"))
    rows, beyond, unsolved, ill = [], [], [], []
    for cp, ce in zip(res.cases, exact.cases):
        if not (cp.converged and ce.converged) or ce.ill_posed:
            (ill if ce.ill_posed else unsolved).append(cp.name)
            rows.append({"case": cp.name, "compared": False})
            continue
        d = largest(cp, ce)
        over = d.exceeds(tol.PAPER_EXACT_MM, tol.PAPER_EXACT_DEG)
        rows.append({"case": cp.name, "compared": True, "max_mm": d.mm, "max_mm_in": d.mm_where, "max_deg": d.deg,
                     "max_deg_in": d.deg_where, "exceeds": over})
        if over:
            beyond.append(f"{cp.name} ({d.mm:.3g} mm in {d.mm_where}, {d.deg:.3g} deg in {d.deg_where})")
    limits = f"{tol.PAPER_EXACT_MM:g} mm / {tol.PAPER_EXACT_DEG:g} deg"
    lines = [""]
    if beyond:
        lines.append(f"Kinematics: the exact kinematics (finite rotations, what MuJoCo checks) differ from these paper-"
                     f"kinematics answers by more than {limits} in: " + "; ".join(beyond)
                     + ". Solve with --kinematics exact for those cases.")
    elif len(unsolved) + len(ill) < len(res.cases):
        lines.append(f"Kinematics: the exact kinematics (what MuJoCo checks) agree with these paper-kinematics answers "
                     f"within {limits} in every compared case.")
    if unsolved:
        lines.append("Kinematics: not compared (a kinematics did not converge): " + ", ".join(unsolved))
    if ill:
        lines.append("Kinematics: not compared (ill-posed in exact kinematics: a strut's roll is not determined): "
                     + ", ".join(ill))
    return {"tolerance_mm": tol.PAPER_EXACT_MM, "tolerance_deg": tol.PAPER_EXACT_DEG, "cases": rows}, lines


def cmd_crosscheck(args) -> int:
    """``pms crosscheck``: analytic exact vs MuJoCo settled vs MuJoCo Newton; exit 0 when
    every case that must agree does, 1 otherwise."""
    import json

    from pms.checks.statics import crosscheck, crosscheck_dict, crosscheck_text
    from pms_analytic.model.reader import read_model

    cc = crosscheck(read_model(args.model), args.case, options=options_from(args))
    text = json.dumps(crosscheck_dict(cc), indent=2) + "\n" if args.format == "json" else crosscheck_text(cc)
    emit(text, args.output, model_inputs(args.model))
    return EXIT_OK if cc.all_agree else EXIT_DISAGREE


def cmd_validate(args) -> int:
    """``pms validate``: write report.md and its figures; exit 0 when every cross-check that
    must agree does, 1 otherwise."""
    from pms.report.validation import generate

    models = Path(args.models)
    if not models.is_dir() or not any(models.glob("*.toml")):
        raise UsageError(f"pms validate: --models {models}: no model files (*.toml) there")
    written = generate(models, Path(args.out), args.models)
    print(f"wrote {len(written)} files to {args.out}/")
    return EXIT_OK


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


if __name__ == "__main__":
    sys.exit(main())
