"""``pms modes``: the six rigid-body modes at the dead-weight point and at load cases.

    pms modes MODEL [--case NAME]... [--static] [--kinematics paper|exact]
              [--strut generic|simplified] [--rotational ...] [--no-dynamic]
              [--format text|json|csv] [-o FILE]

Exit status: 0 (an unstable operating point is reported, stable false, with status 0); 2 for
bad input (a model without powertrain.inertia among it); 3 when an operating point's solve
did not converge (its modes are not computed).
"""

from __future__ import annotations

import csv
import io
import json
import sys
from typing import Any, Sequence

from pms_analytic.analysis import SolvedSystem, analyse
from pms_analytic.model import ModelError
from pms_analytic.modes import COORDINATES, Modes, operating_modes
from pms_analytic.output import csv_bool, num
from pms_analytic.reader import read_model

from .arguments import add_model, add_option, options_from
from .files import emit

STATIC = "static"


def add_command(sub) -> None:
    """Register ``pms modes`` on the ``pms`` parser's subparsers ``sub``."""
    p = sub.add_parser("modes", help="the six rigid-body modes at the dead weight and at load cases")
    add_model(p)
    p.add_argument("--static", action="store_true",
                   help="the dead-weight point (always reported, first; the flag only says so)")
    add_option(p, "kinematics")
    p.add_argument("--no-dynamic", action="store_true",
                   help="ignore the mounts' dynamic_factor (use the static tangent stiffness)")
    p.add_argument("--format", choices=("text", "json", "csv"), default="text",
                   help="text: the tables of a report; json: every number; csv: one row per operating point "
                        "and mode (default: text)")
    p.add_argument("-o", "--output", metavar="FILE", help="write to FILE instead of standard output")
    p.set_defaults(func=cmd_modes)


def solve_points(model_path: str, cases: Sequence[str] | None, options) -> tuple[SolvedSystem, list[str]]:
    """The solved system and its operating points: 'static' first, then the named cases."""
    model = read_model(model_path)
    if model.powertrain.inertia is None:
        raise ModelError(f"{model.source}: powertrain.inertia: not given; modes need the powertrain's inertia "
                         "([Ixx, Iyy, Izz, Ixy, Ixz, Iyz], kg m^2)")
    names = list(dict.fromkeys(cases or []))
    system = analyse(model, names, options=options)
    return system, [STATIC] + names


def modes_dict(system: SolvedSystem, points: list[Modes], dynamic: bool) -> dict[str, Any]:
    """The JSON form (``pms modes --format json``)."""
    def op(m: Modes) -> dict[str, Any]:
        d = {"name": m.name, "stable": m.stable, "frequencies_Hz": list(m.frequencies_Hz),
             "ked_percent": m.ked_percent.tolist(),
             "modes": [{"frequency_Hz": m.frequencies_Hz[j],
                        "shape": {"translation_mm": m.shapes[j, :3].tolist(), "rotation_deg": m.shapes[j, 3:].tolist()},
                        "dominant": m.dominant[j], "decoupling_percent": m.decoupling_percent[j]}
                       for j in range(6)],
             "eigenvalue_imaginary_part": m.complex_part}
        if m.tra is not None:
            t = m.tra
            d["tra"] = {"crank_axis": list(t.crank_axis), "direction": list(t.direction),
                        "etra_direction": list(t.etra_direction), "angle_deg": t.angle_deg,
                        "roll_share_percent": list(t.roll_share_percent)}
        return d
    return {"model": system.model.name, "source": system.model.source, "options": system.options.as_dict(),
            "dynamic_factor_applied": dynamic and _has_dynamic(system),
            "struts": "massless, condensed statically",
            "operating_points": [op(m) for m in points]}


def _has_dynamic(system: SolvedSystem) -> bool:
    return any(f != 1.0 for c in system.assembly.conns for f in c.mount.dynamic_factor)


MODE_COLUMNS = ["operating_point", "stable", "mode", "frequency_Hz", "dominant", "decoupling_percent",
                "x_mm", "y_mm", "z_mm", "rx_deg", "ry_deg", "rz_deg",
                *(f"ked_{c}_percent" for c in COORDINATES), "tra_roll_share_percent"]


def modes_csv(points: list[Modes]) -> str:
    """CSV: one row per operating point and mode (shape normalised to a largest component 1)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(MODE_COLUMNS)
    for m in points:
        for j in range(6):
            share = repr(m.tra.roll_share_percent[j]) if m.tra is not None else ""
            w.writerow([m.name, csv_bool(m.stable), j + 1, repr(m.frequencies_Hz[j]), m.dominant[j],
                        repr(m.decoupling_percent[j]), *map(repr, m.shapes[j].tolist()),
                        *map(repr, m.ked_percent[:, j].tolist()), share])
    return buf.getvalue()


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    widths = [max(len(r[i]) for r in [header] + rows) for i in range(len(header))]
    return ["  ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(r, widths))).rstrip()
            for r in [header, ["-" * w for w in widths]] + rows]


def modes_text(system: SolvedSystem, points: list[Modes], dynamic: bool) -> str:
    """The tables an engineer pastes into a report: per operating point, the frequencies,
    dominant coordinate and decoupling, the KED matrix, the mode shapes and the TRA."""
    o = system.options
    lines = [f"Model: {system.model.name} ({system.model.source})",
             f"Modes: kinematics {o.kinematics}, strut {o.strut}, rotational {o.rotational}; struts massless "
             f"(condensed); stiffness: tangent at each operating point"
             + (", times the mounts' dynamic_factor" if dynamic and _has_dynamic(system) else
                " (static; no dynamic_factor applied)"), ""]
    for m in points:
        lines.append(f"Operating point {m.name}: {'stable' if m.stable else 'UNSTABLE (negative stiffness)'}")
        lines += _table(["mode", "f (Hz)", "dominant", "decoupling (%)"],
                        [[str(j + 1), num(m.frequencies_Hz[j], 3), m.dominant[j], num(m.decoupling_percent[j], 1)]
                         for j in range(6)])
        lines += ["", "Kinetic energy distribution (%): rows coordinates, columns modes"]
        lines += _table(["", *(f"{j + 1}" for j in range(6))],
                        [[c, *(num(v, 1) for v in m.ked_percent[i])] for i, c in enumerate(COORDINATES)])
        lines += ["", "Mode shapes at the CG (mm, deg; largest component 1)"]
        lines += _table(["mode", *(f"{c} ({'mm' if i < 3 else 'deg'})" for i, c in enumerate(COORDINATES))],
                        [[str(j + 1), *(num(v, 3) for v in m.shapes[j])] for j in range(6)])
        if m.tra is not None:
            t = m.tra
            lines += ["", f"Torque roll axis {', '.join(num(v, 3) for v in t.direction)}; elastic axis "
                          f"{', '.join(num(v, 3) for v in t.etra_direction)}; angle {num(t.angle_deg, 2)} deg",
                      "Kinetic energy in roll about the TRA (%): "
                      + ", ".join(f"mode {j + 1} {num(v, 1)}" for j, v in enumerate(t.roll_share_percent))]
        if m.complex_part > 1e-9:
            lines.append(f"note: the tangent stiffness is not symmetric here (eigenvalues with a relative imaginary "
                         f"part of {m.complex_part:.2g}; the real parts are reported)")
        lines.append("")
    return "\n".join(lines)


def cmd_modes(args) -> int:
    """``pms modes``; returns the exit status."""
    system, names = solve_points(args.model, args.case, options_from(args))
    bad = [c.name for c in system.cases if not c.converged]
    if bad:
        print(f"error: {args.model}: load case {', '.join(bad)}: the equilibrium did not converge, so it has no "
              "modes (pms solve gives the details)", file=sys.stderr)
        return 3
    dynamic = not args.no_dynamic
    points = operating_modes(system, names, dynamic=dynamic)
    if args.format == "json":
        text = json.dumps(modes_dict(system, points, dynamic), indent=2) + "\n"
    elif args.format == "csv":
        text = modes_csv(points)
    else:
        text = modes_text(system, points, dynamic)
    emit(text, args.output, [args.model])
    return 0
