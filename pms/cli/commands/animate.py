"""``pms animate``: a GIF of the powertrain, its mounts and struts moving in a mode, or through
the load-ramp history that MuJoCo computes.

    pms animate MODEL --mode N [--kinematics paper|exact] [--strut ...] [--rotational ...]
                [--frames K] -o FILE.gif
    pms animate MODEL --case NAME [--strut ...] [--rotational ...] [--strut-mass KG]
                [--duration SECONDS] [--frames K] -o FILE.gif

--mode N: mode N (1-6, ascending frequency) at the dead-weight equilibrium
(``pms_analytic.linear.modes``), one period in --frames frames: the powertrain's schematic box, its
CG and mount points, each strut body moving with its own unknowns (recovered from the
condensation, x_s = -K_ss^+ K_sp x_p), the body-side mount points fixed.  --case NAME: the
time history of ``pms_mujoco.dynamics.simulate`` (the load ramped onto the dead-weight
equilibrium, then held), --frames frames evenly in time; a strut is drawn from its mount 1
point on the powertrain to its mount 2 point on the body (the history records the
powertrain's pose).  Displacements are scaled so that the largest is drawn as 10 % of the
layout's size; the scale is printed in every frame.  Matplotlib draws the frames, Pillow
writes the GIF (no system libraries).

Exit status: 0; 2 bad input (one line on stderr); 3 the simulation went unstable.
"""

from __future__ import annotations

import argparse
import functools
from collections.abc import Callable
from typing import NoReturn

from pms.cli.arguments import add_model, add_option, count, options_from, positive
from pms_analytic.model.reader import read_model

FRAMES = 36  #: frames by default (one period of a mode; evenly in time for a history)
MAX_FRAMES = 1000  #: more frames are refused unless --max-frames raises the limit
#: what a frame costs (the figures the refusal names): at 345 x 302 px, measured on the paper
#: model at load 0.4, 0.4 s and 0.3 MB (100 frames in 44 s, 111 MB peak against 85 MB for 10);
#: the 880 x 770 px frames cost 1.7x the CPU (0.275 against 0.16 CPU s a frame, 10 and 60 frames)
#: and 1.44 MB a frame (peak 179 MB for 60 against 107 MB for 10)
FRAME_SECONDS, FRAME_MB = 0.7, 1.5


def add_command(sub: argparse._SubParsersAction) -> None:
    """Register ``pms animate`` on the ``pms`` parser's subparsers ``sub``."""
    p = sub.add_parser("animate", help="a GIF of a mode, or of a load case's MuJoCo time history")
    add_model(p, cases=False)
    what = p.add_mutually_exclusive_group(required=True)
    what.add_argument("--mode", type=count, metavar="N", help="mode N (1-6, ascending) at the dead-weight equilibrium")
    what.add_argument("--case", metavar="NAME", help="the load case whose MuJoCo load-ramp history to play")
    add_option(p, "kinematics")
    add_option(p, "strut_mass")
    p.add_argument("--duration", type=positive, metavar="SECONDS",
                   help="with --case: the simulated time (default: pms simulate's, the ramp plus the decay)")
    p.add_argument("--frames", type=count, default=FRAMES, metavar="K", help=f"frames (default {FRAMES})")
    p.add_argument("--max-frames", type=count, default=MAX_FRAMES, metavar="N",
                   help=f"refuse more --frames than this (default {MAX_FRAMES}: about "
                        f"{MAX_FRAMES * FRAME_SECONDS / 60:.0f} min and {MAX_FRAMES * FRAME_MB:.0f} MB)")
    p.add_argument("-o", "--output", required=True, metavar="FILE.gif", help="the GIF to write")
    p.set_defaults(func=functools.partial(cmd_animate, fail=p.error))


def _duration(seconds: float) -> str:
    """``seconds`` in words: '40 s', '7 min', '3 h', '5 days'."""
    for unit, size in (("days", 86400.0), ("h", 3600.0), ("min", 60.0)):
        if seconds >= 2 * size:
            return f"{seconds / size:.0f} {unit}"
    return f"{seconds:.0f} s"


def cmd_animate(args: argparse.Namespace, fail: Callable[[str], NoReturn]) -> int:
    """``pms animate``; returns the exit status."""
    from pms.animation import frames_png, gif_bytes, history_frames, mode_frames
    from pms.files import model_inputs, write_output

    if args.frames > args.max_frames:
        fail(f"--frames {args.frames}: would take about {_duration(args.frames * FRAME_SECONDS)} to draw "
             f"({FRAME_SECONDS:g} s a frame) and about {args.frames * FRAME_MB / 1000:.4g} GB of memory; the limit is "
             f"{args.max_frames} frames (--max-frames N raises it)")
    model = read_model(args.model)
    options = options_from(args)
    if args.mode is not None:
        if args.duration is not None:
            fail("--duration goes with --case")
        if args.mode > 6:
            fail(f"--mode: the powertrain has six modes (1-6), got {args.mode}")
        layout, moved, texts, title = mode_frames(model, options, args.mode, args.frames)
    else:
        import sys

        from pms_mujoco.dynamics import SimulationUnstable

        model.case(args.case)  # ModelError naming the known cases
        try:
            layout, moved, texts, title = history_frames(model, options, args.case, args.duration, args.frames)
        except SimulationUnstable as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 3
    write_output(args.output, gif_bytes(frames_png(layout, moved, texts, title)), inputs=model_inputs(args.model))
    return 0
