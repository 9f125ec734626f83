"""The forms of the modes (``pms modes``): ``modes_text`` (the tables of a report),
``modes_dict`` (JSON), ``modes_csv`` (one row per operating point and mode) and
``plot_shapes`` (the mode shapes' figure); a MuJoCo check (``pms.checks.modes``) goes with
each of the three."""

from __future__ import annotations

import csv
import io
from typing import Any

import numpy as np

from pms.checks.modes import ModesCheck, check_dict, check_said, check_text
from pms_analytic.linear.modes import COORDINATES, Modes, StrutModes, has_dynamic_factor
from pms_analytic.model.model import POWERTRAIN, connections
from pms_analytic.model.output import csv_bool, num, text_table
from pms_analytic.model.units import DEG, MM
from pms_analytic.statics.analysis import SolvedSystem


def modes_dict(system: SolvedSystem, points: list[Modes], dynamic: bool,
               struts: list[StrutModes] | None = None, check: ModesCheck | None = None) -> dict[str, Any]:
    """The JSON form (``pms modes --format json``); ``struts``: the struts' own modes per
    point (``--strut-mass``), ``check``: a ``pms.checks.modes.ModesCheck`` (``--crosscheck``)."""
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
            "dynamic_factor_applied": dynamic and has_dynamic_factor(system),
            "struts": _struts_said(struts),
            "operating_points": [op(m) for m in points],
            **({"mujoco_check": check_dict(check)} if check is not None else {})}


def _struts_said(struts: list[StrutModes] | None) -> str:
    if struts:
        return f"{struts[0].strut_mass_kg:g} kg each (a rod), full eigenproblem"
    return "massless, condensed statically"

MODE_COLUMNS = ["operating_point", "stable", "mode", "frequency_Hz", "dominant", "decoupling_percent",
                "x_mm", "y_mm", "z_mm", "rx_deg", "ry_deg", "rz_deg",
                *(f"ked_{c}_percent" for c in COORDINATES), "tra_roll_share_percent"]


CHECK_COLUMNS = ["exact_frequency_Hz", "mujoco_frequency_Hz", "mujoco_relative_difference", "mujoco_agree"]


def modes_csv(points: list[Modes], check: ModesCheck | None = None) -> str:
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

def _energy_dict(e: Any) -> dict[str, Any]:
    return {"mounts": [{"name": n, "strain_energy_percent": e.strain_energy_percent[:, c].tolist(),
                        "deflection": {"translation_mm": e.amplitude[:, c, :3].tolist(),
                                       "rotation_deg": e.amplitude[:, c, 3:].tolist()}}
                       for c, n in enumerate(e.mounts)],
            "layout": "per mount: [mode][u, v, w (translational), u, v, w (rotational)]; the deflections of the mode "
                      "shape as printed (largest CG component 1 mm or 1 deg)"}


def extras_dict(extra: dict[str, Any]) -> dict[str, Any]:
    """The JSON keys of ``modal_energy.mode_extras``: ``mode_energy`` and
    ``frequency_dependent_modes`` per operating point."""
    out: dict[str, Any] = {"mode_energy": {k: _energy_dict(v["energy"]) for k, v in extra.items() if v["energy"]}}
    dyn = {k: v["dynamic"] for k, v in extra.items() if v["dynamic"] is not None}
    if dyn:
        out["frequency_dependent_modes"] = {
            k: {"frequencies_Hz": list(d.frequencies_Hz), "constant_factor_Hz": list(d.constant_Hz),
                "damping_ratio": list(d.damping_ratio), "iterations": list(d.iterations),
                "converged": list(d.converged), "dominant": list(d.dominant), "ked_percent": d.ked_percent.tolist(),
                "shapes": d.shapes.tolist(), "energy": _energy_dict(d.energy)} for k, d in dyn.items()}
    return out


def energy_lines(e: Any, title: str) -> list[str]:
    """The strain-energy shares (mount directions holding at least 0.05 % in some mode) and
    every mount's translational deflection per mode, as text."""
    lines = ["", f"Strain energy per mount and direction (% of the mode's mount strain energy){title}"]
    rows = []
    for c, name in enumerate(e.mounts):
        for k, d in enumerate(("u", "v", "w", "ru", "rv", "rw")):
            col = e.strain_energy_percent[:, c, k]
            if np.nanmax(np.abs(col)) >= 0.05:
                rows.append([f"{name} {d}", *(num(v, 1) for v in col)])
    lines += text_table(["mount", *(f"{j + 1}" for j in range(6))], rows)
    lines += ["", "Mount deflection per mode (mm along u, v, w; the shapes as printed)"]
    lines += text_table(["mount", *(f"{j + 1}" for j in range(6))],
                        [[n, *("/".join(num(v, 2) for v in e.amplitude[j, c, :3]) for j in range(6))]
                         for c, n in enumerate(e.mounts)])
    return lines


def dynamic_lines(d: Any) -> list[str]:
    """The modes at the stiffness of their own frequency beside the constant-factor ones."""
    lines = ["", "Modes at the stiffness of their own frequency (frequency-dependent mounts; iterated to 1e-6 Hz; "
                 "damping ratio from the complex eigenvalue, docs/vibration.md section 9)"]
    lines += text_table(["mode", "f (Hz)", "constant factor (Hz)", "change (%)", "damping ratio (%)", "dominant",
                         "iterations"],
                        [[str(j + 1), num(f, 3), num(c, 3), num(100 * (f / c - 1), 2) if c > 0 else "-",
                          num(100 * z, 2), dom, str(n) + ("" if ok else " NOT CONVERGED")]
                         for j, (f, c, z, dom, n, ok) in enumerate(zip(d.frequencies_Hz, d.constant_Hz,
                                                                       d.damping_ratio, d.dominant, d.iterations,
                                                                       d.converged))])
    return lines + energy_lines(d.energy, " at each mode's own frequency")


def modes_text(system: SolvedSystem, points: list[Modes], dynamic: bool,
               struts: list[StrutModes] | None = None, check: ModesCheck | None = None,
               extra: dict[str, Any] | None = None) -> str:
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
             + (", times the mounts' dynamic_factor" if dynamic and has_dynamic_factor(system) else
                " (static; no dynamic_factor applied)")]
    if check is not None:
        lines.append(check_said(check))
    lines.append("")
    for m in points:
        lines.append(f"Operating point {m.name}: {'stable' if m.stable else 'UNSTABLE (negative stiffness)'}")
        lines += text_table(["mode", "f (Hz)", "dominant", "decoupling (%)"],
                        [[str(j + 1), num(m.frequencies_Hz[j], 3), m.dominant[j], num(m.decoupling_percent[j], 1)]
                         for j in range(6)])
        if m.name in by_name:
            s = by_name[m.name]
            lines.append(f"Strut modes (Hz): {', '.join(num(f, 1) for f in s.frequencies_Hz)}; the struts carry at most "
                         f"{num(max(s.strut_share_percent), 2)} % of a powertrain mode's kinetic energy"
                         if s.frequencies_Hz else "Strut modes: none (no strut body in this strut model)")
        lines += ["", "Kinetic energy distribution (%): rows coordinates, columns modes"]
        lines += text_table(["", *(f"{j + 1}" for j in range(6))],
                        [[c, *(num(v, 1) for v in m.ked_percent[i])] for i, c in enumerate(COORDINATES)])
        lines += ["", "Mode shapes at the CG (mm, deg; largest component 1)"]
        lines += text_table(["mode", *(f"{c} ({'mm' if i < 3 else 'deg'})" for i, c in enumerate(COORDINATES))],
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

def _mount_points(system: SolvedSystem) -> np.ndarray:
    """(k, 3) the powertrain's mount points (PCS, m, from the CG) under the system's options."""
    o = system.options
    return np.array([c.position for c in connections(system.model, o.strut, o.rotational_set)
                     if c.body_a == POWERTRAIN], float).reshape(-1, 3)


def plot_shapes(system: SolvedSystem, points: list[Modes]) -> bytes:
    """The PNG of ``pms modes --plot``: the mode shapes of every operating point."""
    from pms import plots

    si = np.array([m.shapes for m in points], float)
    si[..., :3] *= MM  # the shapes are in mm and deg (largest 1): back to m and rad, same shape
    si[..., 3:] *= DEG
    o = system.options
    names = [c.name for c in connections(system.model, o.strut, o.rotational_set) if c.body_a == POWERTRAIN]
    cg = system.model.powertrain.cg
    struts = [(s.name, s.mount1.position - cg, s.mount2.position - cg) for s in system.model.struts] \
        if o.strut == "generic" else []
    return plots.mode_shapes([m.name for m in points], _mount_points(system), si,
                             np.array([m.frequencies_Hz for m in points]),
                             f"Mode shapes: {system.model.name} (kinematics {o.kinematics}, strut {o.strut})",
                             names=names, struts=struts)
