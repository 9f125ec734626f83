"""``pms modes``: the six rigid-body modes at the dead-weight point and at load cases.

    pms modes MODEL [--case NAME]... [--static] [--kinematics paper|exact]
              [--strut generic|simplified] [--rotational ...] [--no-dynamic]
              [--format text|json|csv] [-o FILE]
              [--strut-mass KG] [--crosscheck] [--plot FILE.png]

``--strut-mass KG``: every strut a rod of that mass (``model.strut_inertia``, the inertia
MuJoCo gives it): the six powertrain modes from the full eigenproblem, the struts' own modes
listed separately (default: massless struts, condensed statically).  ``--crosscheck``: the
frequencies at every operating point against MuJoCo's linearisation of its own forces at its
own static answer (``pms.checks.modes``: exact kinematics, static tangent stiffness, the same
strut mass or massless), required to agree to ``tolerances.MODES_REL``.  ``--plot FILE.png``:
the mode shapes of every operating point drawn into FILE.png (``plots.mode_shapes``).

Exit status: 0 (an unstable operating point is reported, stable false, with status 0); 1 when
``--crosscheck`` finds a frequency that does not agree; 2 for bad input (a model without
powertrain.inertia among it); 3 when an operating point's solve did not converge (its modes
are not computed).
"""

from __future__ import annotations

import csv
import io
import json
import sys
from typing import Any, Sequence

import numpy as np

from pms_analytic.statics.analysis import SolvedSystem, analyse
from pms_analytic.model import tolerances as tol
from pms_analytic.model.model import POWERTRAIN, ModelError, connections
from pms_analytic.linear.modes import COORDINATES, Modes, StrutModes, operating_modes, operating_modes_with_struts
from pms_analytic.model.output import csv_bool, num
from pms_analytic.model.reader import read_model
from pms_analytic.model.units import DEG, MM

from pms.cli.arguments import add_model, add_option, options_from, strut_mass
from pms.cli.files import emit, model_inputs, write_output

STATIC = "static"
#: --strut-mass below this fraction of the powertrain's mass is refused: the struts' own modes
#: would lie so far above the powertrain's that the full eigenproblem loses the powertrain
#: modes' digits (measured on the paper's model: 5e-8 relative at 1e-7 of the mass, 7e-7 at
#: 1.5e-11, 4 % at 1.5e-14)
STRUT_MASS_MIN_FRACTION = 1e-7


def add_command(sub) -> None:
    """Register ``pms modes`` on the ``pms`` parser's subparsers ``sub``."""
    p = sub.add_parser("modes", help="the six rigid-body modes at the dead weight and at load cases")
    add_model(p)
    p.add_argument("--static", action="store_true",
                   help="the dead-weight point (always reported, first; the flag only says so)")
    add_option(p, "kinematics")
    p.add_argument("--no-dynamic", action="store_true",
                   help="ignore the mounts' dynamic_factor (use the static tangent stiffness)")
    p.add_argument("--constant-factor", action="store_true",
                   help="leave out the modes at the stiffness of their own frequency (the mounts' dynamic_stiffness "
                        "tables, hydraulic and maxwell laws): the constant-factor modes only")
    p.add_argument("--format", choices=("text", "json", "csv"), default="text",
                   help="text: the tables of a report; json: every number; csv: one row per operating point "
                        "and mode (default: text)")
    p.add_argument("-o", "--output", metavar="FILE", help="write to FILE instead of standard output")
    p.add_argument("--strut-mass", type=strut_mass, metavar="KG", default=None,
                   help="give every strut this mass, kg (a rod, the inertia MuJoCo gives it): the six powertrain "
                        "modes from the full eigenproblem and the struts' own modes listed (default: massless "
                        "struts, condensed statically)")
    p.add_argument("--crosscheck", action="store_true",
                   help="check the frequencies at every operating point against MuJoCo's linearisation of its own "
                        "forces (exact kinematics, static tangent stiffness); exit status 1 when one disagrees")
    p.add_argument("--plot", metavar="FILE.png", help="draw the mode shapes of every operating point into FILE.png")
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


def modes_dict(system: SolvedSystem, points: list[Modes], dynamic: bool,
               struts: list[StrutModes] | None = None, check=None) -> dict[str, Any]:
    """The JSON form (``pms modes --format json``); ``struts``: the struts' own modes per
    point (``--strut-mass``), ``check``: a ``modes_check.ModesCheck`` (``--crosscheck``)."""
    by_name = {s.name: s for s in struts or []}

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
        if m.name in by_name:
            d["strut_modes_Hz"] = list(by_name[m.name].frequencies_Hz)
            d["strut_share_percent"] = list(by_name[m.name].strut_share_percent)
        return d
    return {"model": system.model.name, "source": system.model.source, "options": system.options.as_dict(),
            "dynamic_factor_applied": dynamic and _has_dynamic(system),
            "struts": _struts_said(struts),
            "operating_points": [op(m) for m in points],
            **({"mujoco_check": check_dict(check)} if check is not None else {})}


def _struts_said(struts: list[StrutModes] | None) -> str:
    if struts:
        return f"{struts[0].strut_mass_kg:g} kg each (a rod), full eigenproblem"
    return "massless, condensed statically"


def check_dict(check) -> dict[str, Any]:
    """The JSON form of a ``modes_check.ModesCheck``."""
    printed = dict(zip([p.name for p in check.points], check.printed_hz))
    r, name, mode = check.printed_difference()
    return {"mujoco_version": check.mujoco_version, "kinematics": "exact",
            "stiffness": "tangent times the dynamic_factor" if check.dynamic else "static tangent",
            "dynamic_factor_applied": check.dynamic, "printed_kinematics": check.printed_kinematics,
            "checks_printed_frequencies": check.printed_checked,
            "printed_vs_exact_largest_relative": None if check.printed_checked else
            {"relative": r, "operating_point": name, "mode": mode},
            "strut_mass_kg": check.strut_mass_kg, "required_relative": tol.MODES_REL,
            "all_agree": check.all_agree, "max_relative_difference": check.max_relative,
            "operating_points": [{"name": p.name, "agree": p.agree, "ill_posed": p.ill_posed,
                                  **({"printed_frequencies_Hz": list(printed[p.name])} if printed else {}),
                                  "exact_frequencies_Hz": list(p.exact.frequencies_Hz),
                                  "mujoco_frequencies_Hz": list(p.mujoco_hz),
                                  "relative_difference": list(p.relative),
                                  "exact_strut_modes_Hz": list(p.exact_struts.frequencies_Hz) if p.exact_struts else [],
                                  "mujoco_strut_modes_Hz": list(p.mujoco_strut_hz),
                                  "strut_relative_difference": list(p.strut_relative),
                                  "ked_difference_points": p.ked_difference,
                                  "mujoco_residual": p.mujoco_residual,
                                  "mujoco_converged": p.mujoco_converged} for p in check.points]}


def _has_dynamic(system: SolvedSystem) -> bool:
    return any(f != 1.0 for c in system.assembly.conns for f in c.mount.dynamic_factor)


MODE_COLUMNS = ["operating_point", "stable", "mode", "frequency_Hz", "dominant", "decoupling_percent",
                "x_mm", "y_mm", "z_mm", "rx_deg", "ry_deg", "rz_deg",
                *(f"ked_{c}_percent" for c in COORDINATES), "tra_roll_share_percent"]


CHECK_COLUMNS = ["exact_frequency_Hz", "mujoco_frequency_Hz", "mujoco_relative_difference", "mujoco_agree"]


def modes_csv(points: list[Modes], check=None) -> str:
    """CSV: one row per operating point and mode (shape normalised to a largest component 1);
    with ``check`` (``--crosscheck``) the exact and MuJoCo frequencies of that mode, their
    relative difference and the point's verdict (empty: ill-posed) in CHECK_COLUMNS."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(MODE_COLUMNS + (CHECK_COLUMNS if check is not None else []))
    by_name = {p.name: p for p in check.points} if check is not None else {}
    for m in points:
        for j in range(6):
            share = repr(m.tra.roll_share_percent[j]) if m.tra is not None else ""
            extra = []
            if check is not None:
                p = by_name[m.name]
                extra = [repr(p.exact.frequencies_Hz[j]), repr(p.mujoco_hz[j]), repr(p.relative[j]),
                         "" if p.agree is None else csv_bool(p.agree)]
            w.writerow([m.name, csv_bool(m.stable), j + 1, repr(m.frequencies_Hz[j]), m.dominant[j],
                        repr(m.decoupling_percent[j]), *map(repr, m.shapes[j].tolist()),
                        *map(repr, m.ked_percent[:, j].tolist()), share, *extra])
    return buf.getvalue()


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    widths = [max(len(r[i]) for r in [header] + rows) for i in range(len(header))]
    return ["  ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(r, widths))).rstrip()
            for r in [header, ["-" * w for w in widths]] + rows]


def mode_extras(system: SolvedSystem, names: Sequence[str | None], points: list[Modes], dynamic: bool,
                massless: bool, frequency_dependent: bool) -> dict[str, Any]:
    """Per operating point name: 'energy' (``modal_energy.constant_energy`` of its modes;
    massless struts only) and 'dynamic' (``modal_energy.dynamic_modes``, when some mount has
    a frequency-dependent law, ``dynamic`` and ``frequency_dependent``)."""
    from pms_analytic.linear.modal_energy import constant_energy, dynamic_modes

    laws = any(law is not None for c in system.assembly.conns for law in c.mount.frequency_dependent)
    out: dict[str, Any] = {}
    for point, m in zip(names, points):
        out[m.name] = {"energy": constant_energy(system, point, m, dynamic=dynamic) if massless else None,
                       "dynamic": dynamic_modes(system, point) if laws and dynamic and frequency_dependent and massless
                       else None}
    return out


def _energy_dict(e) -> dict[str, Any]:
    return {"mounts": [{"name": n, "strain_energy_percent": e.strain_energy_percent[:, c].tolist(),
                        "deflection": {"translation_mm": e.amplitude[:, c, :3].tolist(),
                                       "rotation_deg": e.amplitude[:, c, 3:].tolist()}}
                       for c, n in enumerate(e.mounts)],
            "layout": "per mount: [mode][u, v, w (translational), u, v, w (rotational)]; the deflections of the mode "
                      "shape as printed (largest CG component 1 mm or 1 deg)"}


def extras_dict(extra: dict[str, Any]) -> dict[str, Any]:
    """The JSON keys of ``mode_extras``: ``mode_energy`` and ``frequency_dependent_modes``
    per operating point."""
    out: dict[str, Any] = {"mode_energy": {k: _energy_dict(v["energy"]) for k, v in extra.items() if v["energy"]}}
    dyn = {k: v["dynamic"] for k, v in extra.items() if v["dynamic"] is not None}
    if dyn:
        out["frequency_dependent_modes"] = {
            k: {"frequencies_Hz": list(d.frequencies_Hz), "constant_factor_Hz": list(d.constant_Hz),
                "damping_ratio": list(d.damping_ratio), "iterations": list(d.iterations),
                "converged": list(d.converged), "dominant": list(d.dominant), "ked_percent": d.ked_percent.tolist(),
                "shapes": d.shapes.tolist(), "energy": _energy_dict(d.energy)} for k, d in dyn.items()}
    return out


def energy_lines(e, title: str) -> list[str]:
    """The strain-energy shares (mount directions holding at least 0.05 % in some mode) and
    every mount's translational deflection per mode, as text."""
    lines = ["", f"Strain energy per mount and direction (% of the mode's mount strain energy){title}"]
    rows = []
    for c, name in enumerate(e.mounts):
        for k, d in enumerate(("u", "v", "w", "ru", "rv", "rw")):
            col = e.strain_energy_percent[:, c, k]
            if np.nanmax(np.abs(col)) >= 0.05:
                rows.append([f"{name} {d}", *(num(v, 1) for v in col)])
    lines += _table(["mount", *(f"{j + 1}" for j in range(6))], rows)
    lines += ["", "Mount deflection per mode (mm along u, v, w; the shapes as printed)"]
    lines += _table(["mount", *(f"{j + 1}" for j in range(6))],
                    [[n, *("/".join(num(v, 2) for v in e.amplitude[j, c, :3]) for j in range(6))]
                     for c, n in enumerate(e.mounts)])
    return lines


def dynamic_lines(d) -> list[str]:
    """The modes at the stiffness of their own frequency beside the constant-factor ones."""
    lines = ["", "Modes at the stiffness of their own frequency (frequency-dependent mounts; iterated to 1e-6 Hz; "
                 "damping ratio from the complex eigenvalue, docs/vibration.md section 9)"]
    lines += _table(["mode", "f (Hz)", "constant factor (Hz)", "change (%)", "damping ratio (%)", "dominant",
                     "iterations"],
                    [[str(j + 1), num(f, 3), num(c, 3), num(100 * (f / c - 1), 2) if c > 0 else "-",
                      num(100 * z, 2), dom, str(n) + ("" if ok else " NOT CONVERGED")]
                     for j, (f, c, z, dom, n, ok) in enumerate(zip(d.frequencies_Hz, d.constant_Hz, d.damping_ratio,
                                                                   d.dominant, d.iterations, d.converged))])
    return lines + energy_lines(d.energy, " at each mode's own frequency")


def modes_text(system: SolvedSystem, points: list[Modes], dynamic: bool,
               struts: list[StrutModes] | None = None, check=None, extra: dict[str, Any] | None = None) -> str:
    """The tables an engineer pastes into a report: per operating point, the frequencies,
    dominant coordinate and decoupling, the KED matrix, the mode shapes and the TRA (and the
    struts' own modes, ``struts``; the MuJoCo check, ``check``, at the end)."""
    o = system.options
    by_name = {s.name: s for s in struts or []}
    said = (f"struts {struts[0].strut_mass_kg:g} kg each (full eigenproblem)" if struts
            else "struts massless (condensed)")
    lines = [f"Model: {system.model.name} ({system.model.source})",
             f"Modes: kinematics {o.kinematics}, strut {o.strut}, rotational {o.rotational}; {said}"
             f"; stiffness: tangent at each operating point"
             + (", times the mounts' dynamic_factor" if dynamic and _has_dynamic(system) else
                " (static; no dynamic_factor applied)")]
    if check is not None:
        lines.append(check_said(check))
    lines.append("")
    for m in points:
        lines.append(f"Operating point {m.name}: {'stable' if m.stable else 'UNSTABLE (negative stiffness)'}")
        lines += _table(["mode", "f (Hz)", "dominant", "decoupling (%)"],
                        [[str(j + 1), num(m.frequencies_Hz[j], 3), m.dominant[j], num(m.decoupling_percent[j], 1)]
                         for j in range(6)])
        if m.name in by_name:
            s = by_name[m.name]
            lines.append(f"Strut modes (Hz): {', '.join(num(f, 1) for f in s.frequencies_Hz)}; the struts carry at most "
                         f"{num(max(s.strut_share_percent), 2)} % of a powertrain mode's kinetic energy"
                         if s.frequencies_Hz else "Strut modes: none (no strut body in this strut model)")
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
        more = (extra or {}).get(m.name, {})
        if more.get("energy") is not None:
            lines += energy_lines(more["energy"], "")
        if more.get("dynamic") is not None:
            lines += dynamic_lines(more["dynamic"])
        lines.append("")
    if check is not None:
        lines += check_text(check)
    return "\n".join(lines)


def check_text(check) -> list[str]:
    """The MuJoCo check as text lines: per operating point and mode, the exact and MuJoCo
    frequencies and their relative difference (and the printed paper-kinematics frequency
    beside them when that is not the one checked), then the verdict."""
    mass = ("struts massless (MuJoCo's strut dofs condensed)" if check.strut_mass_kg is None
            else f"struts {check.strut_mass_kg:g} kg on both sides")
    dyn = ("the mounts' dynamic_factor on both sides (MuJoCo's slopes scaled by it about its own operating "
           "deflections)" if check.dynamic else "static tangent stiffness on both sides")
    what = ("the printed frequencies" if check.printed_checked else
            f"the exact-kinematics frequencies below, not the printed {check.printed_kinematics}-kinematics ones "
            "(column 'printed'; MuJoCo has no small-angle form)")
    lines = [f"MuJoCo check (MuJoCo {check.mujoco_version}) of {what}: exact kinematics against MuJoCo's "
             f"linearisation of its own forces at its own static answer; {dyn}; {mass}; required: every frequency "
             f"within {tol.MODES_REL:g} relative"]
    rows = []
    printed = dict(zip([p.name for p in check.points], check.printed_hz))
    for p in check.points:
        verdict = "ill-posed (not required)" if p.agree is None else ("agree" if p.agree else "DISAGREE")
        for j in range(6):
            extra = []
            if printed:
                f_p = printed[p.name][j]
                extra = [num(f_p, 6), f"{f_p / p.exact.frequencies_Hz[j] - 1.0:+.2e}"]
            rows.append([p.name if j == 0 else "", str(j + 1), *extra, num(p.exact.frequencies_Hz[j], 6),
                         num(p.mujoco_hz[j], 6), f"{p.relative[j]:.1e}", verdict if j == 0 else ""])
    head = ["point", "mode", *(["printed (Hz)", "printed/exact - 1"] if printed else []), "exact (Hz)",
            "MuJoCo (Hz)", "relative difference", "verdict"]
    lines += _table(head, rows)
    for p in check.points:
        if p.exact_struts is not None and p.mujoco_strut_hz:
            lines.append(f"{p.name}: strut modes, exact {', '.join(num(f, 1) for f in p.exact_struts.frequencies_Hz)} "
                         f"Hz; MuJoCo {', '.join(num(f, 1) for f in p.mujoco_strut_hz)} Hz; largest relative "
                         f"difference {max(p.strut_relative):.1e}")
    n = sum(1 for p in check.points if p.agree is not None)
    head = f"{len(check.points)} operating point{'' if len(check.points) == 1 else 's'}, {n} compared: "
    if not n:
        verdict = "NOTHING WAS CHECKED (ill-posed: the exact equilibrium is not unique)"
    else:
        verdict = (("all agree" if check.all_agree else "SOME DISAGREE")
                   + f" (largest relative difference {check.max_relative:.1e})")
    lines += ["", head + verdict]
    if not check.printed_checked:
        r, name, mode = check.printed_difference()
        lines.append(f"The printed {check.printed_kinematics}-kinematics frequencies are not checked by MuJoCo; they "
                     f"differ from the checked exact ones by up to {100 * r:.3g} % (mode {mode}, {name}): the "
                     "difference of the two kinematics, not an error (pms modes --kinematics exact prints the "
                     "checked ones)")
    lines.append("")
    return lines


def _mount_points(system: SolvedSystem) -> np.ndarray:
    """(k, 3) the powertrain's mount points (PCS, m, from the CG) under the system's options."""
    o = system.options
    return np.array([c.position for c in connections(system.model, o.strut, o.rotational)
                     if c.body_a == POWERTRAIN], float).reshape(-1, 3)


def plot_shapes(system: SolvedSystem, points: list[Modes]) -> bytes:
    """The PNG of ``pms modes --plot``: the mode shapes of every operating point."""
    from pms import plots

    si = np.array([m.shapes for m in points], float)
    si[..., :3] *= MM  # the shapes are in mm and deg (largest 1): back to m and rad, same shape
    si[..., 3:] *= DEG
    o = system.options
    return plots.mode_shapes([m.name for m in points], _mount_points(system), si,
                             np.array([m.frequencies_Hz for m in points]),
                             f"Mode shapes: {system.model.name} (kinematics {o.kinematics}, strut {o.strut})")


def cmd_modes(args) -> int:
    """``pms modes``; returns the exit status."""
    system, names = solve_points(args.model, args.case, options_from(args))
    pt_mass = system.model.powertrain.mass
    if args.strut_mass is not None and args.strut_mass < STRUT_MASS_MIN_FRACTION * pt_mass:
        raise ModelError(f"pms modes: argument --strut-mass: {args.strut_mass:g} kg is below {STRUT_MASS_MIN_FRACTION:g} "
                         f"of the powertrain's mass ({pt_mass:g} kg in {args.model}): the eigenproblem would lose the "
                         "powertrain modes' digits; leave --strut-mass out for massless struts")
    bad = [c.name for c in system.cases if not c.converged]
    if bad:
        print(f"error: {args.model}: load case {', '.join(bad)}: the equilibrium did not converge, so it has no "
              "modes (pms solve gives the details)", file=sys.stderr)
        return 3
    dynamic = not args.no_dynamic
    struts = None
    if args.strut_mass is not None:
        points, struts = operating_modes_with_struts(system, names, args.strut_mass, dynamic=dynamic)
    else:
        points = operating_modes(system, names, dynamic=dynamic)
    check = _crosscheck(system, args.strut_mass, dynamic, points, struts) if args.crosscheck else None
    extra = mode_extras(system, names, points, dynamic, args.strut_mass is None, not args.constant_factor)
    if args.format == "json":
        text = json.dumps({**modes_dict(system, points, dynamic, struts, check), **extras_dict(extra)}, indent=2) + "\n"
    elif args.format == "csv":
        text = modes_csv(points, check)
    else:
        text = modes_text(system, points, dynamic, struts, check, extra)
    if args.plot:
        write_output(args.plot, plot_shapes(system, points), inputs=model_inputs(args.model) + ([args.output] if args.output else []))
        print(f"pms modes: mode shapes of {', '.join(m.name for m in points)} written to {args.plot}", file=sys.stderr)
    emit(text, args.output, model_inputs(args.model))
    return 1 if check is not None and not check.all_agree else 0


def _crosscheck(system: SolvedSystem, strut_mass: float | None, dynamic: bool, points: list[Modes],
                struts: list[StrutModes] | None):
    """The modes check against MuJoCo of the printed configuration (``modes_check``): the
    same dynamic factors and strut mass; exact kinematics (the printed modes themselves when
    they are exact, else the exact ones, with the printed paper ones kept to say how far)."""
    from pms.checks.modes import check_solved, modes_crosscheck, mujoco_system

    dynamic = dynamic and _has_dynamic(system)
    if system.options.kinematics == "exact":
        return check_solved(system, mujoco_system(system.model, system.options, strut_mass), strut_mass,
                            dynamic=dynamic, printed=points, printed_struts=struts)
    return modes_crosscheck(system.model, [c.name for c in system.cases], options=system.options,
                            strut_mass=strut_mass, dynamic=dynamic, printed=points)


def check_said(check) -> str:
    """In words, what the MuJoCo check compared (the line above the main table)."""
    dyn = "with the mounts' dynamic_factor on both sides" if check.dynamic else "static tangent stiffness"
    mass = ("struts massless (MuJoCo's strut dofs condensed)" if check.strut_mass_kg is None
            else f"struts {check.strut_mass_kg:g} kg on both sides")
    if check.printed_checked:
        return f"MuJoCo check (at the end): these frequencies themselves (exact kinematics, {dyn}, {mass})"
    r, name, mode = check.printed_difference()
    return (f"MuJoCo check (at the end): not these {check.printed_kinematics}-kinematics frequencies but the exact-"
            f"kinematics ones ({dyn}, {mass}), listed there: MuJoCo has no small-angle form; these differ from the "
            f"checked exact ones by up to {100 * r:.3g} % (mode {mode}, {name})")
