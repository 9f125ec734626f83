"""``pms`` subcommands that run MuJoCo: mjcf and simulate (crosscheck is registered by the CLI).

    pms mjcf MODEL [--strut S] [--rotational R] [--strut-mass KG] -o FILE.xml
    pms simulate MODEL --case NAME [--strut S] [--rotational R] [--ramp SECONDS]
                 [--duration SECONDS] [--dt SECONDS] [-o FILE.csv]   (also writes FILE.png)

MuJoCo is imported inside the handlers, so other subcommands do not pay for it.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

from pms_analytic.model import ModelError


def _positive(text: str) -> float:
    import argparse

    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: '{text}'") from None
    if not (x > 0 and math.isfinite(x)):
        raise argparse.ArgumentTypeError(f"must be a positive number: '{text}'")
    return x


def _nonneg(text: str) -> float:
    import argparse

    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: '{text}'") from None
    if not (x >= 0 and math.isfinite(x)):
        raise argparse.ArgumentTypeError(f"must be a non-negative number: '{text}'")
    return x


def add_commands(sub, common) -> None:
    """Register the MuJoCo subcommands on the ``pms`` parser's subparsers ``sub``;
    ``common(p)`` adds MODEL, --case, --strut and --rotational to a subparser."""
    p = sub.add_parser("mjcf", help="write the MuJoCo model (MJCF) of a model file")
    common(p)
    p.add_argument("--strut-mass", type=_positive, metavar="KG",
                   help="mass of each strut body, kg (default 1e-3 x the powertrain mass)")
    p.add_argument("-o", "--output", metavar="FILE.xml", required=True, help="MJCF file to write")
    p.set_defaults(func=cmd_mjcf)

    p = sub.add_parser("simulate", help="dynamic response to a ramped load case (MuJoCo)")
    common(p)
    p.add_argument("--ramp", type=_nonneg, default=0.2, metavar="SECONDS", help="load ramp time (default 0.2)")
    p.add_argument("--duration", type=_positive, default=1.0, metavar="SECONDS",
                   help="simulated time (default 1.0)")
    p.add_argument("--dt", type=_positive, metavar="SECONDS", help="time step (default: from stability)")
    p.add_argument("--strut-mass", type=_positive, metavar="KG", help="mass of each strut body, kg")
    p.add_argument("-o", "--output", metavar="FILE.csv", help="CSV to write (default CASE.csv); "
                   "the plot goes next to it as .png")
    p.set_defaults(func=cmd_simulate)


def _rotational(args) -> str:
    return args.rotational or ("none" if args.strut == "simplified" else "all")


def with_dynamics_timestep(xml: str) -> tuple[str, float]:
    """The MJCF with its <option timestep> set to ``dynamics.stable_timestep`` of the model
    (the explicit mount forces and damping need it: the struts' modes are stiff), and that
    step in s, so that a plain mj_step loop in a user's script is stable."""
    import re

    from pms_mujoco.dynamics import stable_timestep
    from pms_mujoco.mjcf import fmt
    from pms_mujoco.system import load_system

    dt = stable_timestep(load_system(xml))
    new, count = re.subn(r'(<option timestep=")[^"]*(")', lambda m: m.group(1) + fmt(dt) + m.group(2), xml, count=1)
    if count != 1:
        raise RuntimeError("generated MJCF has no <option timestep>")
    return new, dt


def cmd_mjcf(args) -> int:
    """Write the MJCF of ``args.model``; 0 on success."""
    import warnings

    from .files import atomic_write
    from pms_analytic.reader import read_model

    from pms_mujoco.mjcf import generate_mjcf

    if args.case:
        raise ModelError("pms mjcf: --case does not apply (every load case is written into the MJCF)")
    model = read_model(args.model)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        xml = generate_mjcf(model, args.strut, _rotational(args), args.strut_mass)
    for w in caught:
        print(f"warning: {w.message}", file=sys.stderr)
    xml, dt = with_dynamics_timestep(xml)
    atomic_write(args.output, xml)
    print(f"{args.output}: timestep {dt:.3g} s (stable with the mount damping on)", file=sys.stderr)
    return 0


def cmd_simulate(args) -> int:
    """Simulate one load case, write the CSV and the PNG; 0 on success."""
    import warnings

    from pms_analytic.reader import read_model

    from pms_mujoco.dynamics import history_csv, simulate
    from pms_mujoco.system import build_system

    from .files import atomic_write
    from .plots import history_png

    if not args.case or len(args.case) != 1:
        raise ModelError("pms simulate: give exactly one --case NAME")
    model = read_model(args.model)
    case = model.case(args.case[0])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        system = build_system(model, args.strut, _rotational(args), args.strut_mass)
    for w in caught:
        print(f"warning: {w.message}", file=sys.stderr)
    csv_path = Path(args.output or f"{case.name}.csv")
    try:
        hist = simulate(system, case, args.ramp, args.duration, args.dt)
    except RuntimeError as exc:
        raise ModelError(str(exc)) from None
    atomic_write(csv_path, history_csv(hist))
    atomic_write(csv_path.with_suffix(".png"),
                 history_png(hist, f"{model.name}: {case.name} ({args.strut}, {_rotational(args)})"))
    print(f"{csv_path}: {len(hist.t)} samples, {hist.steps} steps of {hist.dt:.3g} s in {hist.wall_s:.2f} s; "
          f"final CG {', '.join(f'{x:.4f}' for x in hist.cg_mm[-1])} mm, "
          f"{', '.join(f'{x:.4f}' for x in hist.cg_deg[-1])} deg", file=sys.stderr)
    return 0
