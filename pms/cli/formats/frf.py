"""The forms of a frequency response (``pms frf``): ``frf_text`` (the tables), ``frf_dict``
(JSON), ``frf_csv`` (one row per frequency) and ``plot_png`` (the transmissibility plot); a
MuJoCo cross-check (``pms.checks.frf``) goes with the text and the JSON."""

from __future__ import annotations

import csv
import dataclasses
import io
from typing import Any

import numpy as np

from pms.checks.frf import (
    FrfCrosscheck,
    crosscheck_dict,
    crosscheck_lines,
    crosscheck_said,
)
from pms_analytic.linear.frf_run import (
    FrfRun,
    cg_response,
    damping_kind,
    damping_summary,
    motion_transmissibility,
    peaks,
    struts_text,
    transmissibility,
    transmissibility_unit,
)
from pms_analytic.linear.frf import variable_summary
from pms_analytic.model import units
from pms_analytic.model.output import num, text_table
from pms_analytic.statics.analysis import STATIC

CSV_CG = [f"cg_{a}_{u}" for a, u in (("x", "mm"), ("y", "mm"), ("z", "mm"), ("rx", "deg"), ("ry", "deg"), ("rz", "deg"))]


def _amp_phase(values: np.ndarray, scale: float = 1.0) -> tuple[list, list]:
    return (np.abs(values) * scale).tolist(), np.degrees(np.angle(values)).tolist()


def frf_dict(run: FrfRun, check: FrfCrosscheck | None = None) -> dict[str, Any]:
    """The JSON form (``pms frf --format json``)."""
    r, exc, sysm = run.response, run.excitation, run.system
    t_amp, t_ph = _amp_phase(r.cg_translation, 1.0 / units.MM)
    r_amp, r_ph = _amp_phase(r.cg_rotation, 1.0 / units.DEG)
    T = transmissibility(run)
    mounts = []
    for c, name in enumerate(run.lin.names):
        f_amp, f_ph = _amp_phase(r.transmitted[:, c, :3])
        m_amp, m_ph = _amp_phase(r.transmitted[:, c, 3:])
        mounts.append({"name": name, "force_N": f_amp, "force_phase_deg": f_ph, "moment_Nm": m_amp,
                       "moment_phase_deg": m_ph, "transmissibility": [[None if np.isnan(v) else v for v in row] for row in T[:, c].tolist()]})
    out: dict[str, Any] = {
        "model": sysm.model.name, "source": sysm.model.source, "options": sysm.options.as_dict(),
        "operating_point": run.point, "stable": run.stable,
        "excitation": {"kind": exc.kind, "unit": exc.unit, "description": exc.description,
                       "direction": exc.direction.tolist(), "amplitude": exc.amplitude.tolist(),
                       "order": exc.order, **({"rpm": exc.rpm.tolist()} if exc.rpm is not None else {}),
                       "parameters": exc.parameters},
        "damping": {"kind": damping_kind(run.lin), "mounts": damping_summary(run.lin)},
        "dynamic_factor_applied": run.lin.dynamic,
        "frequency_dependent": [dataclasses.asdict(v) for v in variable_summary(run.lin, r.frequencies_Hz)],
        "struts": struts_text(run),
        "strut_mass_warnings": list(run.notes),
        "mode_frequencies_Hz": list(run.modes_Hz),
        "frequencies_Hz": r.frequencies_Hz.tolist(),
        "cg": {"translation_mm": t_amp, "rotation_deg": r_amp, "translation_phase_deg": t_ph,
               "rotation_phase_deg": r_ph},
        "mounts": mounts,
        "phase_convention": "a quantity is amplitude * cos(w t + phase) under the load amplitude * cos(w t)",
    }
    motion = motion_transmissibility(run)
    if motion is not None:
        out["motion_transmissibility"] = motion.tolist()  # (nf, 3) |CG translation| / |body displacement|
    if check is not None:
        out["crosscheck"] = crosscheck_dict(check)
    return out


def frf_csv(run: FrfRun) -> str:
    """CSV: one row per frequency: frequency_Hz, rpm (empty without), the excitation
    amplitude, the CG amplitudes and phases, and per mount Fx Fy Fz amplitudes and phases."""
    r, exc = run.response, run.excitation
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    head = ["frequency_Hz", "rpm", f"excitation_{ {'N': 'N', 'N m': 'Nm', 'mm': 'mm'}.get(exc.unit, 'm_per_s2')}"]
    for col in CSV_CG:
        head += [col, col.rsplit("_", 1)[0] + "_phase_deg"]
    for name in run.lin.names:
        for a in "xyz":
            head += [f"{name}:F{a}_N", f"{name}:F{a}_phase_deg"]
    w.writerow(head)
    cg = cg_response(r)
    for i, f in enumerate(r.frequencies_Hz):
        row = [repr(float(f)), "" if exc.rpm is None else repr(float(exc.rpm[i])), repr(float(exc.amplitude[i]))]
        for v in cg[i]:
            row += [repr(float(abs(v))), repr(float(np.degrees(np.angle(v))))]
        for v in r.transmitted[i, :, :3].reshape(-1):
            row += [repr(float(abs(v))), repr(float(np.degrees(np.angle(v))))]
        w.writerow(row)
    return buf.getvalue()


def variable_lines(run: FrfRun) -> list[str]:
    """The frequency-dependent mount directions of ``run`` and the frequencies outside their
    tables, in words (none: no line)."""
    summary = variable_summary(run.lin, run.response.frequencies_Hz)
    if not summary:
        return []
    out = ["Frequency-dependent stiffness K*(w) instead of tangent x dynamic_factor and the damping above "
           "(docs/vibration.md section 8):"]
    for v in summary:
        line = f"  {v.mount} {v.direction}: {v.description}"
        if v.extrapolated_Hz:
            n, total = len(v.extrapolated_Hz), run.response.frequencies_Hz.size
            at = ", ".join(f"{x:g}" for x in v.extrapolated_Hz[:6]) + (", ..." if n > 6 else "")
            line += (f"; EXTRAPOLATED at {n} of {total} frequencies ({at} Hz): outside the table, its end values "
                     "held there (no data)")
        out.append(line)
    return out


def frf_text(run: FrfRun, check: FrfCrosscheck | None = None) -> str:
    """The tables: the operating point, excitation, damping and modes, the peaks, the CG
    amplitudes and every mount's transmitted force amplitude per frequency."""
    s, exc, r = run.system, run.excitation, run.response
    o = s.options
    point = "the dead-weight equilibrium" if run.point == STATIC else f"load case '{run.point}'"
    lines = [f"Model: {s.model.name} ({s.model.source})",
             f"Frequency response at {point}: kinematics {o.kinematics}, strut {o.strut}, rotational {o.rotational}; "
             "stiffness: tangent at the operating point" + (" times the mounts' dynamic_factor" if run.lin.dynamic else ""),
             f"Excitation: {exc.description}",
             f"Struts: {struts_text(run)}",
             *(f"warning: {n}" for n in run.notes),
             f"Damping ({damping_kind(run.lin)}):"]
    for d in damping_summary(run.lin):
        parts = []
        for key in ("translational", "rotational"):
            g = d[key]
            vals = g.get("loss_factor", g.get("damping"))
            unit = "" if "loss_factor" in g else f" {g['unit']}"
            parts.append(f"{key} {g['kind']} {', '.join(f'{v:.4g}' for v in vals)}{unit}")
        lines.append(f"  {d['name']}: " + "; ".join(parts))
    lines += variable_lines(run)
    lines.append("Modes (undamped, Hz): " + ", ".join(num(f, 3) for f in run.modes_Hz)
                 + ("" if run.stable else "  -- UNSTABLE operating point: the response is not meaningful"))
    if check is not None:
        lines.append(crosscheck_said(check))
    unit = transmissibility_unit(exc)
    lines += ["", f"Peak transmitted force per mount (|F| = sqrt(|Fx|^2 + |Fy|^2 + |Fz|^2)); per unit excitation at "
                  f"{num(r.frequencies_Hz[0], 3)} Hz ({unit}):"]
    lines += text_table(["mount", "peak |F| (N)", "at (Hz)", "lowest-f |F|/excitation"],
                        [[n, f"{p:.4g}", num(f, 3), f"{t:.4g}"] for n, p, f, t in peaks(run)], label=False)
    rpm = exc.rpm is not None
    head = ["f (Hz)"] + (["rpm"] if rpm else []) + [f"excit. ({exc.unit})", "x (mm)", "y (mm)", "z (mm)",
                                                      "rx (deg)", "ry (deg)", "rz (deg)"]
    rows = []
    cg = np.abs(cg_response(r))
    for i, f in enumerate(r.frequencies_Hz):
        rows.append([num(f, 3)] + ([num(exc.rpm[i], 1)] if exc.rpm is not None else []) + [f"{exc.amplitude[i]:.4g}"]
                    + [f"{v:.4g}" for v in cg[i]])
    lines += ["", "CG response (amplitudes)"] + text_table(head, rows, label=False)
    motion = motion_transmissibility(run)
    if motion is not None:
        rows = [[num(f, 3)] + [f"{v:.4g}" for v in motion[i]] for i, f in enumerate(r.frequencies_Hz)]
        lines += ["", "Motion transmissibility: |CG translation| / |body displacement| (the largest motion's)"]
        lines += text_table(["f (Hz)", "x", "y", "z"], rows, label=False)
    F = np.abs(r.transmitted[:, :, :3])
    head = ["f (Hz)"] + [f"{n} {a}" for n in run.lin.names for a in ("Fx", "Fy", "Fz")]
    rows = [[num(f, 3)] + [f"{v:.4g}" for v in F[i].reshape(-1)] for i, f in enumerate(r.frequencies_Hz)]
    lines += ["", "Transmitted force amplitudes (N, PCS axes, on what each mount is fixed to; damping included)"]
    lines += text_table(head, rows, label=False)
    if check is not None:
        lines += [""] + crosscheck_lines(check)
    return "\n".join(lines) + "\n"


def plot_png(run: FrfRun, title: str | None = None) -> bytes:
    """The transmissibility plot of ``run`` (``plots.transmissibility``)."""
    from pms import plots

    exc = run.excitation
    point = "dead-weight equilibrium" if run.point == STATIC else f"load case '{run.point}'"
    engine = exc.kind in ("inline4", "torque_pulse") and exc.rpm is not None  # an order track: the force itself, N
    values = np.abs(run.response.transmitted[:, :, :3]) if engine else transmissibility(run)
    unit = "N" if engine else transmissibility_unit(exc)
    return plots.transmissibility(run.response.frequencies_Hz, values, list(run.lin.names), run.modes_Hz, unit,
                                  title or f"{run.system.model.name}: {exc.description}; {point}",
                                  speeds_rpm=exc.rpm, order=exc.order, per_unit=not engine)
