"""``pms view``: the whole analysis of a model on one self-contained HTML page.

    pms view MODEL [--case NAME]... [--kinematics paper|exact] [--strut ...] [--rotational ...]
             -o FILE.html
    pms view MODEL --mujoco [--case NAME] [--duration SECONDS] [--ramp SECONDS] [--strut-mass KG]

The 3-D layout, every load case's displaced shape with a slider for the scale, every mode at
the dead weight animated, the mount curves with each case's operating point, the frequency
response, and the tables (preloads, load cases, modes with KED, requirements with pass or
fail): ``pms.report.view``.  Plotly's JavaScript is embedded: the file opens offline, with no
server.  A case whose solve did not converge is left out (said on stderr).

``--mujoco``: MuJoCo's own interactive viewer on the generated model instead, with the mount
callback installed, the case's load ramped on as ``pms simulate`` does and every mount's
current force in a text overlay (``pms_mujoco.live``); it needs a display.

Exit status: 0; 2 bad input (one line on stderr).
"""

from __future__ import annotations

import functools
import sys
from pathlib import Path

from pms.cli.arguments import add_model, add_option, nonnegative, options_from, positive
from pms.files import model_inputs, write_output


def add_command(sub) -> None:
    """Register ``pms view`` on the ``pms`` parser's subparsers ``sub``."""
    p = sub.add_parser("view", help="the whole analysis on one self-contained HTML page (plotly, works offline)")
    add_model(p)
    add_option(p, "kinematics")
    p.add_argument("-o", "--output", metavar="FILE.html", help="the page to write (not with --mujoco)")
    p.add_argument("--mujoco", action="store_true",
                   help="open MuJoCo's interactive viewer instead: the mount callback installed, the --case load "
                        "ramped on as in simulate (none: the dead weight alone), every mount's force shown live")
    p.add_argument("--duration", type=positive, metavar="SECONDS",
                   help="with --mujoco: close the viewer after this much simulated time (default: when closed)")
    p.add_argument("--ramp", type=nonnegative, default=0.2, metavar="SECONDS",
                   help="with --mujoco: the load's ramp, s (default 0.2, as simulate)")
    add_option(p, "strut_mass")
    p.set_defaults(func=functools.partial(cmd_view, fail=p.error))


def cmd_view(args, fail) -> int:
    """``pms view``; returns the exit status."""
    from pms.report.requirements import check_rows, check_solved
    from pms.report.view import view_page
    from pms_analytic.model.reader import read_model
    from pms_analytic.model.requirements import on_mounts
    from pms_analytic.statics.analysis import analyse

    if args.mujoco:
        return _mujoco(args, fail)
    if args.output is None:
        fail("the following arguments are required: -o/--output (or --mujoco)")
        return 2
    if Path(args.output).suffix.lower() not in (".html", ".htm"):
        fail(f"argument -o/--output: {args.output}: the file name must end in .html")
        return 2  # fail raises; this is for the type checker
    model = read_model(args.model)
    system = analyse(model, args.case, options=options_from(args))
    bad = [c.name for c in system.cases if not c.converged]
    if bad:
        print(f"warning: {args.model}: load case {', '.join(bad)}: the equilibrium did not converge; left out of "
              "the page (pms solve gives the details)", file=sys.stderr)
    rows = None
    if model.requirements:
        reqs, _ = on_mounts(model.requirements, set(system.assembly.names))
        rows = check_rows(check_solved(system, reqs), [c.name for c in system.cases])
    page = view_page(system, rows)
    write_output(args.output, page.html, inputs=model_inputs(args.model))
    print(f"pms view: {args.output} written ({len(page.html.encode()) / 1e6:.1f} MB: {len(page.mounts)} mounts, "
          f"{len(page.cases)} load cases, {page.modes} modes)", file=sys.stderr)
    return 0


def _mujoco(args, fail) -> int:
    """``pms view --mujoco``: MuJoCo's viewer with the live mount forces (``pms_mujoco.live``);
    the forces at the end printed on stderr."""
    import os

    from pms_analytic.model.reader import read_model
    from pms_mujoco.live import watch
    from pms_mujoco.system import build_system

    if args.output is not None:
        fail("argument -o/--output: not with --mujoco (the viewer is a window; leave --mujoco out for the page)")
    if args.case and len(args.case) > 1:
        fail("argument --case: --mujoco runs one load case")
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        fail("--mujoco: no display (DISPLAY is not set): the viewer needs a window; run it under a desktop or "
             "xvfb-run")
    model = read_model(args.model)
    case = args.case[0] if args.case else None
    load = model.case(case) if case else ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    system = build_system(model, options_from(args))
    end = watch(system, load, args.ramp, args.duration)
    print(f"pms view --mujoco: {end.frames} frames, {end.t:.2f} s simulated; mount forces at the end (N, PCS):",
          file=sys.stderr)
    for name, f in zip(end.names, end.forces_N):
        print(f"  {name}: {f[0]:.2f} {f[1]:.2f} {f[2]:.2f}", file=sys.stderr)
    # MuJoCo's passive viewer (its GLFW thread) may crash Python's teardown after the window has
    # closed (seen under Xvfb: SIGSEGV at exit, now and then, with everything done and printed):
    # leave at once with the status, the streams flushed
    if os.path.basename(sys.argv[0] if sys.argv else "") in ("pms", "__main__.py", "main.py"):  # run as the program
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(0)
    return 0
