"""``pms fit-dynamic``: fit a generalised Maxwell series to a rig's dynamic stiffness table.

    pms fit-dynamic FILE.csv --branches N [--direction u|v|w|ru|rv|rw] [--amplitude A]

Reads the table as a model's ``dynamic_stiffness`` file is read (``frequency_Hz, stiffness,
loss_angle_deg`` and optionally an amplitude column: the curve of ``--amplitude``, default the
smallest), fits K*(w) = k0 + sum_i k_i i w tau_i / (1 + i w tau_i) with N branches
(``pms_analytic.model.dynamic.fit_maxwell``: k_i >= 0), prints the table beside the fit with
the relative error per frequency, and the ``[mount.maxwell]`` lines to paste into the model
(N/mm or N m/deg, s; ``k0`` the fitted stiffness at 0 Hz).  Bad input: one line, exit 2.
"""

from __future__ import annotations

import argparse
import math
import sys

from pms_analytic.model.model import ModelError

MAX_BRANCHES = 12  #: more branches than this are refused (the fit has nothing to determine them)


def add_command(sub) -> None:
    """Register ``fit-dynamic`` on the ``pms`` subparsers ``sub``."""
    from pms_analytic.model.dynamic import DIRECTIONS

    p = sub.add_parser("fit-dynamic", help="fit a Maxwell series (k0, k_i, tau_i) to a dynamic stiffness table")
    p.add_argument("csv", metavar="FILE.csv", help="frequency_Hz, stiffness (N/mm or N m/deg), loss_angle_deg "
                                                   "[, amplitude_mm] rows")
    p.add_argument("--branches", type=_branches, required=True, metavar="N",
                   help=f"the number of Maxwell branches (1 to {MAX_BRANCHES})")
    p.add_argument("--direction", choices=DIRECTIONS, default="w",
                   help="the mount direction the table is (u v w: N/mm; ru rv rw: N m/deg) (default: w)")
    p.add_argument("--amplitude", type=float, metavar="A",
                   help="with an amplitude column: the curve of this amplitude (mm or deg; default the smallest)")
    p.set_defaults(func=cmd_fit_dynamic)


def _branches(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number, got {text!r}") from None
    if not 1 <= n <= MAX_BRANCHES:
        raise argparse.ArgumentTypeError(f"must be 1 to {MAX_BRANCHES}, got {n}")
    return n


def cmd_fit_dynamic(args) -> int:
    """``pms fit-dynamic``; returns the exit status (ModelError for bad data: one line, exit 2)."""
    import numpy as np

    from pms_analytic.model import dynamic as dyn
    from pms_analytic.model import units
    from pms_analytic.model.reader import read_text_file

    text = read_text_file(args.csv)
    try:
        curves = dyn.table_curves(dyn.parse_table(text))
    except dyn.TableDataError as exc:
        raise ModelError(f"{args.csv}: {exc}") from None
    rotational = args.direction.startswith("r")
    k_unit = units.NM_PER_DEG if rotational else units.N_PER_MM
    shown, x_shown = ("N m/deg", "deg") if rotational else ("N/mm", "mm")
    amps = [g[0].amplitude for g in curves]
    if amps[0] is None:
        if args.amplitude is not None:
            raise ModelError(f"{args.csv}: --amplitude {args.amplitude:g}: the table has no amplitude column")
        rows = curves[0]
    else:
        want = amps[0] if args.amplitude is None else args.amplitude
        match = [g for g, a in zip(curves, amps) if a is not None and math.isclose(a, want, rel_tol=1e-9)]
        if not match:
            raise ModelError(f"{args.csv}: --amplitude {want:g}: the table's amplitudes are "
                             f"{', '.join(f'{a:g}' for a in amps)} {x_shown}; fit one of them")
        rows = match[0]
    n = len(rows)
    if 2 * n < 1 + 2 * args.branches:
        raise ModelError(f"{args.csv}: {n} frequencies cannot determine {args.branches} branches and k0 "
                         f"({2 * n} numbers for {1 + 2 * args.branches} unknowns): use fewer branches")
    f = np.array([r.frequency for r in rows])
    K = np.array([r.stiffness * (1 + 1j * math.tan(math.radians(r.loss_angle))) for r in rows]) * k_unit
    fit = dyn.fit_maxwell(f, K, args.branches)
    k0 = float(fit.law.k0 or 0.0)  # always given by a fit
    err = fit.relative_error
    amp = "" if amps[0] is None else f", the curve of amplitude {rows[0].amplitude:g} {x_shown}"
    out = [(f"Maxwell series fitted to {args.csv} ({n} frequencies{amp}): K*(w) = k0 + sum_i k_i i w tau_i / "
           f"(1 + i w tau_i), {args.branches} branches, k_i >= 0"),
           "",
           (f"{'f (Hz)':>10}  {'K table':>12}  {'K fit':>12}  {'tan d table':>11}  {'tan d fit':>11}  "
           f"{'|K* error|':>10}"),
           f"{'':>10}  {'(' + shown + ')':>12}  {'(' + shown + ')':>12}  {'':>11}  {'':>11}  {'(%)':>10}"]
    for fi, a, b, e in zip(f, fit.measured, fit.fitted, err):
        out.append(f"{fi:>10.4g}  {a.real / k_unit:>12.5g}  {b.real / k_unit:>12.5g}  {a.imag / a.real:>11.4g}  "
                   f"{b.imag / b.real:>11.4g}  {100 * e:>10.3g}")
    out += ["", (f"RMS relative error {100 * float(np.sqrt(np.mean(err ** 2))):.3g} %, largest "
                f"{100 * float(err.max()):.3g} % (at {float(f[int(np.argmax(err))]):g} Hz)")]
    unused = [i for i, (k, _) in enumerate(fit.law.branches) if k == 0.0]
    if unused:
        out.append(f"Note: {len(unused)} of the {args.branches} branches came out with k_i = 0 (the data needs no "
                   "more); they can be left out")
    out += ["", "# paste into the mount's table (a [[mount]] or a strut's mount1/mount2); it replaces the direction's",
            "# tangent x dynamic_factor and damping in pms modes and pms frf",
            "[mount.maxwell]",
            f'direction = "{args.direction}"',
            f"k0 = {k0 / k_unit:.10g}  # {shown}: the fitted stiffness at 0 Hz",
            "branches = [" + ", ".join(f"[{k / k_unit:.10g}, {tau:.10g}]" for k, tau in fit.law.branches)
            + f"]  # [k_i {shown}, tau_i s]"]
    print("\n".join(out))
    if float(err.max()) > 0.05:
        print(f"pms fit-dynamic: the fit misses the table by up to {100 * float(err.max()):.3g} %: try more "
              "branches", file=sys.stderr)
    return 0
