"""``pms`` subcommands that run MuJoCo: mjcf and simulate (crosscheck is registered by the CLI).

    pms mjcf MODEL [--strut S] [--rotational R] [--strut-mass KG] -o FILE.xml
    pms simulate MODEL --case NAME [--strut S] [--rotational R] [--strut-mass KG]
                 [--ramp SECONDS] [--duration SECONDS] [--dt SECONDS] [--max-steps N]
                 [-o FILE.csv]   (also writes FILE.png)

MuJoCo is imported inside the handlers, so other subcommands do not pay for it.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
import warnings
from pathlib import Path
from typing import TextIO
from collections.abc import Iterator

from pms_analytic.model.model import ModelError

from pms.cli.arguments import add_model, add_option, count, nonnegative, options_from, positive

EXIT_OK, EXIT_USAGE, EXIT_FAILED = 0, 2, 3  #: as in pms.cli.main: 2 bad input, 3 did not compute

SIMULATE_EPILOG = """\
The load rises linearly from 0 to the case's value over --ramp and is then held; the run
starts from the dead-weight equilibrium at rest. Mount damping: the model's, or by default
5 %% of critical for the lightest body a mount joins alone on that spring, which gives modal
damping ratios of 5.7-14 %% on the paper's model (models/shangguan2011.toml).

Default --duration: the ramp plus the time in which the slowest-decaying mode of the
linearisation at the reference pose (origin slopes, mount damping) falls to 1e-4 of its
amplitude (about 5.1 s for the paper's model). Default --dt: half the largest stable step of
MuJoCo's semi-implicit Euler with the explicit mount forces and damping, linearised at the
largest slope of every curve (the <option timestep> pms mjcf writes); a larger --dt is run
but warned about.

At the end the final state is compared with MuJoCo's own static answer (Newton on the
inverse-dynamics residual) for the case: the largest difference of the CG and of the mount
deflections (mm, deg) and whether it is within the cross-check tolerances (1e-3 mm,
1e-4 deg) are printed on stderr and appended to the CSV as comment lines '# key,value'
(settled, final_vs_static_mm, final_vs_static_deg, tolerance_mm, tolerance_deg,
static_converged, static_residual; booleans true/false).

CSV columns: t_s, load_scale, cg_x/y/z_mm, cg_rx/ry/rz_deg, then per mount NAME:Fx/Fy/Fz_N,
NAME:Mx/My/Mz_Nm (reaction on side A, PCS axes), NAME:u/v/w_mm, NAME:ru/rv/rw_deg
(deflection in the mount's LCS, static preload included).

Exit status: 0 the run finished (settled or not: see the summary); 2 bad input or usage,
including a --ramp longer than --duration (refused: the load would never be reached) and a
run of more than --max-steps steps (refused before it starts); 3 the simulation went
unstable (no answer: use a smaller --dt). Errors are one line on stderr."""


class _Once(argparse.Action):
    """Store an option's value, refusing a second use (argparse would keep the last)."""

    def __call__(self, parser, namespace, values, option_string=None):
        if getattr(namespace, self.dest, None) is not None:
            parser.error(f"{option_string} is given twice: it takes exactly one {self.metavar}")
        setattr(namespace, self.dest, values)


def _model_options(p: argparse.ArgumentParser) -> None:
    """MODEL, --strut, --rotational and --strut-mass (no --case: each command has its own)."""
    add_model(p, cases=False)
    add_option(p, "strut_mass")


def add_command(sub) -> None:
    """Register the MuJoCo subcommands on the ``pms`` parser's subparsers ``sub`` (mjcf takes
    no --case and simulate exactly one, so they add MODEL and the options themselves)."""
    from pms_mujoco.dynamics import MAX_STEPS

    p = sub.add_parser("mjcf", help="write the MuJoCo model (MJCF) of a model file",
                       description="Write the MuJoCo model (MJCF) of a model file, every load case included. "
                                   "Its <option timestep> is half the largest stable step with the mount "
                                   "forces and damping, so a plain mj_step loop is stable.")
    _model_options(p)
    p.add_argument("-o", "--output", metavar="FILE.xml", required=True, help="MJCF file to write")
    p.set_defaults(func=cmd_mjcf)

    p = sub.add_parser("simulate", help="dynamic response to a ramped load case (MuJoCo)",
                       description="Simulate the dynamic response of the powertrain to one load case\n"
                                   "(MuJoCo); write it as CSV and PNG.",
                       epilog=SIMULATE_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    _model_options(p)
    p.add_argument("--case", required=True, action=_Once, metavar="NAME", help="the load case to simulate (exactly one; required)")
    p.add_argument("--ramp", type=nonnegative, default=0.2, metavar="SECONDS",
                   help="load ramp time, s (default 0.2); must not exceed --duration")
    p.add_argument("--duration", type=positive, metavar="SECONDS",
                   help="simulated time, s (default: the ramp plus the slowest mode's decay to 1e-4)")
    p.add_argument("--dt", type=positive, metavar="SECONDS",
                   help="time step, s (default: the stable step; a larger one is warned about)")
    p.add_argument("--max-steps", type=count, default=MAX_STEPS, metavar="N",
                   help=f"refuse a run of more time steps than this (default {MAX_STEPS})")
    p.add_argument("-o", "--output", metavar="FILE.csv", help="CSV to write (default CASE.csv); "
                   "the plot goes next to it as .png")
    p.set_defaults(func=cmd_simulate)


@contextlib.contextmanager
def _warnings_to(stream: TextIO) -> Iterator[None]:
    """Print every warning raised in the block at once as one line 'warning: ...'."""
    with warnings.catch_warnings():
        warnings.simplefilter("always")
        warnings.showwarning = lambda message, *_a, **_k: print(f"warning: {message}", file=stream)
        yield


class _Progress:
    """A one-line progress display on a terminal stream (\\r updates, a newline at the end)."""

    def __init__(self, stream: TextIO, dt: float):
        self.stream, self.dt, self.shown = stream, dt, False

    def __call__(self, done: int, total: int) -> None:
        """Show ``done`` of ``total`` steps."""
        self.stream.write(f"\rsimulate: {100 * done / total:5.1f} %  t = {done * self.dt:.3f} of "
                          f"{total * self.dt:.3f} s")
        self.stream.flush()
        self.shown = True

    def close(self) -> None:
        """End the progress line."""
        if self.shown:
            self.stream.write("\n")
            self.stream.flush()
            self.shown = False


def cmd_mjcf(args) -> int:
    """Write the MJCF of ``args.model``; 0 on success."""
    from pms_analytic.model.reader import read_model
    from pms_mujoco.mjcf import generate

    from pms.cli.files import model_inputs, write_output

    model = read_model(args.model)
    with _warnings_to(sys.stderr):
        out = generate(model, options_from(args))
    write_output(args.output, out.xml, inputs=model_inputs(args.model))
    print(f"{args.output}: timestep {out.timestep:.3g} s (half the largest stable step "
          f"{out.largest_stable_step:.3g} s with the mount damping on)", file=sys.stderr)
    return EXIT_OK


def cmd_simulate(args) -> int:
    """Simulate one load case, write the CSV and the PNG; 0 on success, 3 when the run went
    unstable (bad input raises ModelError: 2)."""
    from pms_analytic.model.reader import read_model
    from pms_mujoco import dynamics
    from pms_mujoco.system import build_system

    from pms.cli.files import STDOUT, model_inputs, write_output
    from pms.plots import history_png

    if args.output == STDOUT:
        raise ModelError("pms simulate: -o -: the CSV and its PNG go to files; name the CSV (the PNG goes beside it)")
    model = read_model(args.model)
    case = model.case(args.case)
    err = sys.stderr
    with _warnings_to(err):
        system = build_system(model, options_from(args))
        dt = args.dt if args.dt is not None else dynamics.stable_timestep(system)
        if args.duration is not None and args.ramp > args.duration:
            raise ModelError(f"pms simulate: --ramp {args.ramp:g} s is longer than --duration {args.duration:g} s: "
                             f"the run would end at {100 * args.duration / args.ramp:.3g} % of the load; "
                             "give --duration of at least the ramp")
        duration = args.duration if args.duration is not None else dynamics.default_duration(system, args.ramp)
        steps = dynamics.step_count(duration, dt)
        if steps > args.max_steps:
            raise ModelError(f"pms simulate: {steps} steps ({duration:g} s at dt = {dt:.3g} s) exceed the limit of "
                             f"{args.max_steps}; raise it with --max-steps {steps} (or shorten --duration, "
                             "or give a larger --dt)")
        progress = _Progress(err, dt) if err.isatty() else None
        try:
            hist = dynamics.simulate(system, case, args.ramp, duration, args.dt, max_steps=args.max_steps,
                                     progress=progress)
        except dynamics.SimulationUnstable as exc:
            if progress:
                progress.close()
            print(f"error: {exc}", file=err)
            return EXIT_FAILED
        if progress:
            progress.close()
    check = dynamics.settle_check(system, hist)
    csv_path = Path(args.output or f"{case.name}.csv")
    write_output(str(csv_path), dynamics.history_csv(hist, check), inputs=model_inputs(args.model))
    write_output(str(csv_path.with_suffix(".png")),
                 history_png(hist, f"{model.name}: {case.name} ({args.strut}, {options_from(args).rotational})"),
                 inputs=model_inputs(args.model))
    print(f"{csv_path}: {len(hist.t)} samples, {hist.steps} steps of {hist.dt:.3g} s ({hist.duration_s:.3g} s, "
          f"ramp {hist.ramp_s:g} s) in {hist.wall_s:.2f} s wall; "
          f"final CG {', '.join(f'{x:.4f}' for x in hist.cg_mm[-1])} mm, "
          f"{', '.join(f'{x:.4f}' for x in hist.cg_deg[-1])} deg", file=err)
    print(_settle_line(check), file=err)
    return EXIT_OK


def _settle_line(check) -> str:
    """One stderr line: settled true/false and the distance from MuJoCo's static answer."""
    if not check.static_converged:
        return f"settled: false (MuJoCo's static solve did not converge: {check.message})"
    return (f"settled: {'true' if check.settled else 'false'}: final state {check.distance_mm:.3g} mm, "
            f"{check.distance_deg:.3g} deg from MuJoCo's static answer (newton_static; tolerance "
            f"{check.tolerance_mm:g} mm, {check.tolerance_deg:g} deg)")
