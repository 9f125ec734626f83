"""``pms frf``: the powertrain's response and every mount's transmitted force over frequency.

    pms frf MODEL [--case NAME] [--kinematics paper|exact] [--strut ...] [--rotational ...]
            (--force FX FY FZ | --moment MX MY MZ | --inline4 M_REC_KG CRANK_MM ROD_MM
             [--cylinder-axis X Y Z] | --torque-pulse MEAN_NM RATIO
             | --base-displacement [MOUNT:]X,Y,Z[@PHASE] ... | --base-acceleration ...)
            (--frequencies LIST|START:STOP:STEP | --rpm LIST|START:STOP:STEP [--order K])
            [--no-dynamic] [--constant-factor] [--format text|json|csv|xlsx] [-o FILE] [--plot FILE.png]
            [--crosscheck] [--strut-mass KG]

The answer is ``pms_analytic.linear.frf`` (docs/vibration.md); the excitations are
``pms_analytic.linear.excitation``; ``--crosscheck`` runs MuJoCo in the time domain
(``pms_mujoco.harmonic``) at three frequencies and compares.  Exit statuses: ``EPILOG``.
"""

from __future__ import annotations

import argparse
import functools
import json
import sys
from collections.abc import Callable
from typing import NoReturn

from pms.cli.arguments import XLSX_NEEDS_FILE, add_model, add_option, number, options_from, positive, xlsx_to_terminal
from pms.cli.excitation import base_motion, excitation_from, value_list
from pms_analytic.linear.frf_run import need_inertia, not_finite, run_frf
from pms_analytic.model.reader import read_model
from pms_analytic.statics.analysis import analyse

EXIT_OK, EXIT_DISAGREE, EXIT_USAGE, EXIT_NOT_CONVERGED = 0, 1, 2, 3

EPILOG = """\
Excitation (one of): --force / --moment, a harmonic force (N) or moment (N m) at the CG in PCS
axes, the same amplitude at every frequency; --inline4 M_REC_KG CRANK_MM ROD_MM, an inline
four's second-order unbalanced force 4 m r w^2 (r/l) along --cylinder-axis (PCS, default
0 0 1), order 2; --torque-pulse MEAN_NM RATIO, an order's torque RATIO x MEAN_NM about the
model's powertrain.crank_axis (its reaction on the block). The engine excitations grow or not
with speed as their formulas say (docs/vibration.md). Base excitation: --base-displacement
0,0,0.1 (mm) or --base-acceleration 0,0,1 (m/s^2) moves the body at every mount attachment
in phase; engine:0,0,0.1@90 moves one attachment with its phase (repeat, they add).

Frequencies: --frequencies 5,10,20 or 1:200:0.5 (Hz, the stop included); or --rpm
800:6000:50 with --order K (f = K rpm / 60; --inline4 is order 2).

Operating point: the dead-weight equilibrium, or --case NAME's. Damping per mount: its
loss_factor (structural, k (1 + i eta)) where the model gives one, else its viscous damping,
given or the default the MJCF uses; the output says which. Stiffness: the tangent at the
operating point times each mount's dynamic_factor (--no-dynamic: without); a mount direction
with a dynamic stiffness table, a hydraulic element or a Maxwell series has its K*(w) instead
(its damping included; a frequency outside a table is flagged extrapolated), unless
--constant-factor (or --no-dynamic).

--crosscheck: MuJoCo forced harmonically, run to steady state, at the band's lowest, largest-
response and highest frequency, against this response in exact kinematics with MuJoCo's
strut mass, within 0.5 % (docs/vibration.md); the output says how far the printed response
is from the checked one. Progress on stderr.

Exit status: 0; 1 the cross-check disagrees; 2 bad input; 3 the operating point did not
converge."""


def add_command(sub) -> None:
    """Register ``pms frf`` on the ``pms`` parser's subparsers ``sub``."""
    p = sub.add_parser("frf", help="frequency response: CG motion and transmitted mount forces under a harmonic "
                                   "load", epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_model(p, cases=False)
    p.add_argument("--case", metavar="NAME", help="the load case whose equilibrium is the operating point "
                                                  "(default: the dead-weight equilibrium)")
    add_option(p, "kinematics")
    add_option(p, "strut_mass")
    load = p.add_mutually_exclusive_group(required=True)
    load.add_argument("--force", nargs=3, type=functools.partial(number, quantity="force"), metavar=("FX", "FY", "FZ"),
                      help="harmonic force amplitude at the CG, N, PCS axes")
    load.add_argument("--moment", nargs=3, type=functools.partial(number, quantity="moment"),
                      metavar=("MX", "MY", "MZ"), help="harmonic moment amplitude at the CG, N m, PCS axes")
    load.add_argument("--inline4", nargs=3, type=number, metavar=("M_REC_KG", "CRANK_MM", "ROD_MM"),
                      help="an inline four's second-order force: reciprocating mass per cylinder (kg), crank "
                           "radius (mm), connecting-rod length (mm)")
    load.add_argument("--torque-pulse", nargs=2, type=functools.partial(number, quantity="moment"),
                      metavar=("MEAN_NM", "RATIO"),
                      help="engine torque pulses: mean torque (N m) and the order's amplitude ratio")
    for kind, unit in (("displacement", "mm"), ("acceleration", "m/s^2")):
        load.add_argument(f"--base-{kind}", action="append", type=base_motion, metavar="[MOUNT:]X,Y,Z[@PHASE]",
                          help=f"the body's harmonic {kind} ({unit}, PCS) at the mount attachments: every one in "
                               "phase (a body shake), or MOUNT's with its phase in deg (repeat; they add)")
    p.add_argument("--cylinder-axis", nargs=3, type=number, metavar=("X", "Y", "Z"),
                   help="with --inline4: the cylinders' axis, PCS (default 0 0 1)")
    freq = p.add_mutually_exclusive_group(required=True)
    freq.add_argument("--frequencies", type=functools.partial(value_list, what="frequency"), metavar="LIST",
                      help="Hz: a comma-separated list or START:STOP:STEP")
    freq.add_argument("--rpm", type=functools.partial(value_list, what="rpm"), metavar="LIST",
                      help="engine speeds, rev/min: a list or START:STOP:STEP (with --order)")
    p.add_argument("--order", type=positive, metavar="K", help="the excitation order with --rpm: f = K rpm / 60")
    p.add_argument("--no-dynamic", action="store_true", help="ignore the mounts' dynamic_factor (and their "
                                                             "frequency-dependent stiffness): the static tangent")
    p.add_argument("--constant-factor", action="store_true",
                   help="ignore the mounts' dynamic_stiffness tables, hydraulic and maxwell elements: tangent x "
                        "dynamic_factor and loss_factor in every direction")
    p.add_argument("--format", choices=("text", "json", "csv", "xlsx"), default="text",
                   help="text: tables; json: every number; csv: one row per frequency; xlsx: the CSV's table as a "
                        "spreadsheet (needs -o FILE.xlsx) (default: text)")
    p.add_argument("-o", "--output", metavar="FILE", help="write to FILE instead of standard output")
    p.add_argument("--plot", metavar="FILE.png", help="also write the transmissibility plot (log-log)")
    p.add_argument("--crosscheck", action="store_true",
                   help="check against MuJoCo in the time domain at three frequencies of the band (seconds; progress on stderr)")
    p.set_defaults(func=functools.partial(cmd_frf, fail=p.error))


def cmd_frf(args: argparse.Namespace, fail: Callable[[str], NoReturn]) -> int:
    """``pms frf``; returns the exit status."""
    from pms.files import STDOUT, model_inputs, write_output
    from pms.cli.formats.frf import frf_csv, frf_dict, frf_text, plot_png
    if xlsx_to_terminal(args):
        fail(XLSX_NEEDS_FILE)
    model = read_model(args.model)
    need_inertia(model)
    exc = excitation_from(args, model, fail)
    system = analyse(model, [args.case] if args.case else [], options=options_from(args))
    if args.case and not system.case(args.case).converged:
        print(f"error: {args.model}: load case '{args.case}': the equilibrium did not converge, so there is no "
              "operating point (pms solve gives the details)", file=sys.stderr)
        return EXIT_NOT_CONVERGED
    run = run_frf(system, args.case, exc, dynamic=not args.no_dynamic, frequency_dependent=not args.constant_factor)
    bad = not_finite(run)
    if bad:
        print(f"error: {args.model}: {bad}; nothing written", file=sys.stderr)
        return EXIT_USAGE
    check = None
    if args.crosscheck:
        from pms.checks.frf import band_frequencies, crosscheck_lines, frf_crosscheck

        check = frf_crosscheck(model, options_from(args), exc.direction, args.case, band_frequencies(run),
                               dynamic=not args.no_dynamic, printed=run,
                               progress=lambda line: print(line, file=sys.stderr, flush=True))
    text: str | bytes
    if args.format == "json":
        text = json.dumps(frf_dict(run, check), indent=2) + "\n"
    elif args.format == "xlsx":
        from pms.report.spreadsheet import csv_sheet, workbook

        text = workbook([csv_sheet("frf", frf_csv(run))])
    else:
        text = frf_csv(run) if args.format == "csv" else frf_text(run, check)
    write_output(STDOUT if args.output is None else args.output, text, inputs=model_inputs(args.model))
    if args.plot:
        write_output(args.plot, plot_png(run), inputs=model_inputs(args.model))
    if check is not None and args.format in ("csv", "xlsx"):
        print("\n".join(crosscheck_lines(check)), file=sys.stderr)
    return EXIT_OK if check is None or check.all_agree else EXIT_DISAGREE
