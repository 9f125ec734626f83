"""``pms view``: the whole analysis of a model on one self-contained HTML page.

    pms view MODEL [--case NAME]... [--kinematics paper|exact] [--strut ...] [--rotational ...]
             -o FILE.html

The 3-D layout, every load case's displaced shape with a slider for the scale, every mode at
the dead weight animated, the mount curves with each case's operating point, the frequency
response, and the tables (preloads, load cases, modes with KED, requirements with pass or
fail): ``pms.report.view``.  Plotly's JavaScript is embedded: the file opens offline, with no
server.  A case whose solve did not converge is left out (said on stderr).

Exit status: 0; 2 bad input (one line on stderr).
"""

from __future__ import annotations

import functools
import sys
from pathlib import Path

from pms.cli.arguments import add_model, add_option, options_from
from pms.cli.files import model_inputs, write_output


def add_command(sub) -> None:
    """Register ``pms view`` on the ``pms`` parser's subparsers ``sub``."""
    p = sub.add_parser("view", help="the whole analysis on one self-contained HTML page (plotly, works offline)")
    add_model(p)
    add_option(p, "kinematics")
    p.add_argument("-o", "--output", required=True, metavar="FILE.html", help="the page to write")
    p.set_defaults(func=functools.partial(cmd_view, fail=p.error))


def cmd_view(args, fail) -> int:
    """``pms view``; returns the exit status."""
    from pms.report.requirements import check_rows, check_solved
    from pms.report.view import view_page
    from pms_analytic.model.reader import read_model
    from pms_analytic.model.requirements import on_mounts
    from pms_analytic.statics.analysis import analyse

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
