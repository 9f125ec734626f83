"""``pms frf``: the powertrain's response and every mount's transmitted force over frequency.

    pms frf MODEL [--case NAME] [--kinematics paper|exact] [--strut ...] [--rotational ...]
            (--force FX FY FZ | --moment MX MY MZ | --inline4 M_REC_KG CRANK_MM ROD_MM
             [--cylinder-axis X Y Z] | --torque-pulse MEAN_NM RATIO)
            (--frequencies LIST|START:STOP:STEP | --rpm LIST|START:STOP:STEP [--order K])
            [--no-dynamic] [--format text|json|csv] [-o FILE] [--plot FILE.png]
            [--crosscheck] [--strut-mass KG]

The answer is ``pms_analytic.linear.frf`` (docs/vibration.md); the excitations are
``pms_analytic.linear.excitation``; ``--crosscheck`` runs MuJoCo in the time domain
(``pms_mujoco.harmonic``) at three frequencies and compares.  Exit status: 0; 1 the
cross-check disagrees; 2 bad input or usage (one line on stderr); 3 the operating point's
solve did not converge.
"""

from __future__ import annotations

import csv
import dataclasses
import functools
import io
import json
import math
import sys
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np

from pms_analytic.linear import excitation
from pms_analytic.model import units
from pms_analytic.model import tolerances as tol
from pms_analytic.statics.analysis import STATIC, SolvedSystem, analyse
from pms_analytic.linear.frf import STRUCTURAL, Linearisation, Response, linearise, solve, variable_summary
from pms_analytic.model.model import LIMITS, Model, ModelError
from pms_analytic.linear.modes import operating_modes
from pms_analytic.model.options import Options
from pms_analytic.model.output import num
from pms_analytic.model.reader import read_model

from pms.cli.arguments import add_model, add_option, options_from

EXIT_OK, EXIT_DISAGREE, EXIT_USAGE, EXIT_NOT_CONVERGED = 0, 1, 2, 3
MAX_FREQUENCIES = 100_000  #: a longer list is refused (a typo in the step)
MAX_FREQUENCY_HZ = 1e6  #: a higher frequency is refused: far above any mount model, and (w^2 M) stays finite
CHECK_DEFLECTION_M = 1e-5  #: cross-check load: the largest mount deflection amplitude, m (0.01 mm) ...
CHECK_ROTATION_RAD = 0.01 * units.DEG  #: ... and rotation (0.01 deg): on the linear part of the curves

EPILOG = """\
Excitation (one of): --force / --moment, a harmonic force (N) or moment (N m) at the CG in PCS
axes, the same amplitude at every frequency; --inline4 M_REC_KG CRANK_MM ROD_MM, an inline
four's second-order unbalanced force 4 m r w^2 (r/l) along --cylinder-axis (PCS, default
0 0 1), order 2; --torque-pulse MEAN_NM RATIO, an order's torque RATIO x MEAN_NM about the
model's powertrain.crank_axis (its reaction on the block). The engine excitations grow or not
with speed as their formulas say (docs/vibration.md).

Frequencies: --frequencies 5,10,20 or 1:200:0.5 (Hz, the stop included); or --rpm
800:6000:50 with --order K (f = K rpm / 60; --inline4 is order 2).

Operating point: the dead-weight equilibrium, or --case NAME's. Damping per mount: its
loss_factor (structural, k (1 + i eta)) where the model gives one, else its viscous damping,
given or the default the MJCF uses; the output says which. Stiffness: the tangent at the
operating point times each mount's dynamic_factor (--no-dynamic: without); a mount direction
with a dynamic stiffness table, a hydraulic element or a Maxwell series has its K*(w) instead
(its damping included; a frequency outside a table is flagged extrapolated), unless
--constant-factor (or --no-dynamic).

--crosscheck: MuJoCo forced harmonically at three frequencies of the band asked for (the
lowest, the one of the largest response per unit load, the highest), run to steady state
(RK4, at least 50 steps a period; its own free modes fitted alongside so that a transient is
not taken for the response), against this frequency response in exact kinematics (MuJoCo
has no small-angle form), the dynamic factor as printed (MuJoCo scales its slopes by it),
the struts with MuJoCo's strut mass, within 0.5 %. The line above the tables and the check's
own table say how far the printed response is from the checked one. Progress on stderr.

Exit status: 0; 1 the cross-check disagrees; 2 bad input; 3 the operating point did not
converge."""


def add_command(sub) -> None:
    """Register ``pms frf`` on the ``pms`` parser's subparsers ``sub``."""
    p = sub.add_parser("frf", help="frequency response: CG motion and transmitted mount forces under a harmonic "
                                   "load", epilog=EPILOG, formatter_class=_raw())
    add_model(p, cases=False)
    p.add_argument("--case", metavar="NAME", help="the load case whose equilibrium is the operating point "
                                                  "(default: the dead-weight equilibrium)")
    add_option(p, "kinematics")
    add_option(p, "strut_mass")
    load = p.add_mutually_exclusive_group(required=True)
    load.add_argument("--force", nargs=3, type=functools.partial(_finite, quantity="force"), metavar=("FX", "FY", "FZ"),
                      help="harmonic force amplitude at the CG, N, PCS axes")
    load.add_argument("--moment", nargs=3, type=functools.partial(_finite, quantity="moment"),
                      metavar=("MX", "MY", "MZ"), help="harmonic moment amplitude at the CG, N m, PCS axes")
    load.add_argument("--inline4", nargs=3, type=_finite, metavar=("M_REC_KG", "CRANK_MM", "ROD_MM"),
                      help="an inline four's second-order force: reciprocating mass per cylinder (kg), crank "
                           "radius (mm), connecting-rod length (mm)")
    load.add_argument("--torque-pulse", nargs=2, type=functools.partial(_finite, quantity="moment"),
                      metavar=("MEAN_NM", "RATIO"),
                      help="engine torque pulses: mean torque (N m) and the order's amplitude ratio")
    p.add_argument("--cylinder-axis", nargs=3, type=_finite, metavar=("X", "Y", "Z"),
                   help="with --inline4: the cylinders' axis, PCS (default 0 0 1)")
    freq = p.add_mutually_exclusive_group(required=True)
    freq.add_argument("--frequencies", type=functools.partial(value_list, what="frequency"), metavar="LIST",
                      help="Hz: a comma-separated list or START:STOP:STEP")
    freq.add_argument("--rpm", type=functools.partial(value_list, what="rpm"), metavar="LIST",
                      help="engine speeds, rev/min: a list or START:STOP:STEP (with --order)")
    p.add_argument("--order", type=_positive, metavar="K", help="the excitation order with --rpm: f = K rpm / 60")
    p.add_argument("--no-dynamic", action="store_true", help="ignore the mounts' dynamic_factor (and their "
                                                             "frequency-dependent stiffness): the static tangent")
    p.add_argument("--constant-factor", action="store_true",
                   help="ignore the mounts' dynamic_stiffness tables, hydraulic and maxwell elements: tangent x "
                        "dynamic_factor and loss_factor in every direction")
    p.add_argument("--format", choices=("text", "json", "csv"), default="text",
                   help="text: tables; json: every number; csv: one row per frequency (default: text)")
    p.add_argument("-o", "--output", metavar="FILE", help="write to FILE instead of standard output")
    p.add_argument("--plot", metavar="FILE.png", help="also write the transmissibility plot (log-log)")
    p.add_argument("--crosscheck", action="store_true",
                   help="check against MuJoCo in the time domain at three frequencies of the band (seconds; progress on stderr)")
    p.set_defaults(func=functools.partial(cmd_frf, fail=p.error))


def _raw():
    import argparse

    return argparse.RawDescriptionHelpFormatter


def _finite(text: str, quantity: str | None = None) -> float:
    from pms.cli.arguments import number

    return number(text, quantity=quantity)


def _positive(text: str) -> float:
    from pms.cli.arguments import positive

    return positive(text)


def value_list(text: str, what: str = "value") -> np.ndarray:
    """argparse type: a comma-separated list of numbers >= 0, or START:STOP:STEP (the stop
    included when it falls on a step; STEP > 0, STOP >= START)."""
    import argparse

    def one(s: str) -> float:
        try:
            x = float(s)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a number: '{s}' in '{text}'") from None
        if not math.isfinite(x) or x < 0:
            raise argparse.ArgumentTypeError(f"each {what} must be a finite number >= 0, got '{s}'")
        return x

    if ":" in text:
        parts = text.split(":")
        if len(parts) != 3:
            raise argparse.ArgumentTypeError(f"a range is START:STOP:STEP, got '{text}'")
        start, stop, step = (one(p) for p in parts)
        if not step > 0 or stop < start:
            raise argparse.ArgumentTypeError(f"a range needs STEP > 0 and STOP >= START, got '{text}'")
        steps = (stop - start) / step * (1 + 1e-12) + 1e-9
        if not steps < MAX_FREQUENCIES:  # also inf: a step far below the span
            many = f"{steps + 1:.3g}" if math.isfinite(steps) else f"more than {MAX_FREQUENCIES}"
            raise argparse.ArgumentTypeError(f"'{text}' gives {many} values (at most {MAX_FREQUENCIES}: a larger STEP "
                                             "or a shorter range)")
        return start + step * np.arange(int(math.floor(steps)) + 1)
    values = [one(s) for s in text.split(",") if s.strip()]
    if not values:
        raise argparse.ArgumentTypeError(f"no {what} in '{text}'")
    if len(values) > MAX_FREQUENCIES:
        raise argparse.ArgumentTypeError(f"{len(values)} values (at most {MAX_FREQUENCIES})")
    return np.array(values)


# -- the excitation ---------------------------------------------------------------------------

@dataclass(frozen=True)
class Excitation:
    """The harmonic load of a run, per frequency.

    Attributes:
        kind: 'force', 'moment', 'inline4' or 'torque_pulse'.
        unit: 'N' (a force) or 'N m' (a moment).
        direction: (6,) unit load direction (force, moment) in PCS.
        amplitude: (nf,) the amplitude at each frequency (N or N m).
        frequencies_Hz: (nf,).
        rpm: (nf,) engine speeds, or None.
        order: the excitation order, or None.
        description: one line for the output.
        parameters: the inputs, for JSON.
    """

    kind: str
    unit: str
    direction: np.ndarray
    amplitude: np.ndarray
    frequencies_Hz: np.ndarray
    rpm: np.ndarray | None
    order: float | None
    description: str
    parameters: dict[str, Any]

    @property
    def load(self) -> np.ndarray:
        """(nf, 6) the load amplitude at each frequency (N, N m)."""
        return self.amplitude[:, None] * self.direction[None, :]


def _unit(v: Sequence[float], what: str, fail: Callable[[str], None]) -> np.ndarray:
    a = np.asarray(v, dtype=float)
    norm = float(np.linalg.norm(a))
    if not norm > 0:
        fail(f"{what} must not be the zero vector")
    return a / norm


def excitation_from(args, model: Model, fail: Callable[[str], None]) -> Excitation:
    """The excitation and the frequencies named on the command line (``fail(message)`` for a
    usage mistake: one line, exit 2; also for an excitation that is zero at every frequency:
    there is no response to report, and no transmissibility)."""
    exc = _excitation(args, model, fail)
    if not np.any(exc.amplitude > 0):
        flag = "--" + exc.kind.replace("_", "-")
        fail(f"{flag}: the excitation is zero at every frequency ({exc.description}): nothing to respond to")
    return exc


def _excitation(args, model: Model, fail: Callable[[str], None]) -> Excitation:
    order = args.order
    if args.inline4 is not None:
        if order is not None and order != excitation.INLINE4_ORDER:
            fail(f"--inline4 is order {excitation.INLINE4_ORDER:g} (the second-order force), not --order {order:g}")
        order = excitation.INLINE4_ORDER
    elif args.cylinder_axis is not None:
        fail("--cylinder-axis goes with --inline4")
    if args.rpm is not None:
        if order is None:
            fail("--rpm needs --order K (f = K rpm / 60)")
        rpm = np.asarray(args.rpm, dtype=float)
        f = excitation.order_frequency(rpm, order)
    else:
        f = np.asarray(args.frequencies, dtype=float)
        rpm = None if order is None else 60.0 * f / order
    if args.inline4 is not None or args.torque_pulse is not None:
        if rpm is not None and not np.all(rpm > 0):
            fail("an engine excitation needs engine speeds > 0")
    if not np.all(f <= MAX_FREQUENCY_HZ):
        fail(f"a frequency of {float(np.max(f)):.3g} Hz is above {MAX_FREQUENCY_HZ:g} Hz, the highest this command "
             "takes (far beyond any mount model)")
    nf = f.size
    z3 = np.zeros(3)
    if args.force is not None:
        d = _unit(args.force, "--force", fail)
        a = float(np.linalg.norm(args.force))
        return Excitation("force", "N", np.concatenate([d, z3]), np.full(nf, a), f, rpm, order,
                          f"harmonic force ({', '.join(num(x, 3) for x in args.force)}) N at the CG, PCS axes",
                          {"force_N": list(args.force)})
    if args.moment is not None:
        d = _unit(args.moment, "--moment", fail)
        a = float(np.linalg.norm(args.moment))
        return Excitation("moment", "N m", np.concatenate([z3, d]), np.full(nf, a), f, rpm, order,
                          f"harmonic moment ({', '.join(num(x, 3) for x in args.moment)}) N m at the CG, PCS axes",
                          {"moment_Nm": list(args.moment)})
    if args.inline4 is not None:
        m_rec, r_mm, l_mm = args.inline4
        for value, quantity, what in ((m_rec, "mass", "M_REC_KG"), (r_mm, "length", "CRANK_MM"), (l_mm, "length", "ROD_MM")):
            problem = LIMITS[quantity].problem(value)
            if problem:
                fail(f"argument --inline4: {what} {problem} (the physical range of a {quantity})")
        axis = _unit(args.cylinder_axis if args.cylinder_axis is not None else (0.0, 0.0, 1.0), "--cylinder-axis", fail)
        speeds = rpm if rpm is not None else 60.0 * f / order
        try:
            amp = excitation.inline4_second_order(m_rec, r_mm * units.MM, l_mm * units.MM, speeds)
        except ValueError as exc:
            fail(f"--inline4: {exc}")
        return Excitation("inline4", "N", np.concatenate([axis, z3]), np.asarray(amp, dtype=float).reshape(nf), f,
                          speeds, order,
                          f"inline four, second order: 4 m r w^2 (r/l) with m {m_rec:g} kg, r {r_mm:g} mm, l {l_mm:g} mm, "
                          f"along ({', '.join(num(x, 3) for x in axis)}) (PCS), order 2",
                          {"reciprocating_mass_kg": m_rec, "crank_radius_mm": r_mm, "rod_length_mm": l_mm,
                           "cylinder_axis": axis.tolist()})
    mean, ratio = args.torque_pulse
    crank = model.powertrain.crank_axis
    if crank is None:
        fail(f"--torque-pulse: {model.source}: powertrain.crank_axis is not given (the axis of the torque)")
    try:
        amp = excitation.torque_pulse(mean, ratio)
    except ValueError as exc:
        fail(f"--torque-pulse: {exc}")
    d = -np.asarray(crank, dtype=float) / np.linalg.norm(crank)  # the reaction on the block
    return Excitation("torque_pulse", "N m", np.concatenate([z3, d]), np.full(nf, amp), f, rpm, order,
                      f"torque pulse {ratio:g} x {mean:g} N m = {amp:g} N m about the crank axis "
                      f"({', '.join(num(x, 3) for x in crank)}), its reaction on the block"
                      + (f", order {order:g}" if order is not None else ""),
                      {"mean_torque_Nm": mean, "ratio": ratio, "crank_axis": list(map(float, crank))})


# -- the run ----------------------------------------------------------------------------------

@dataclass(frozen=True)
class FrfRun:
    """A frequency response as the command reports it.

    Attributes:
        system: the solved system (the operating point's options).
        point: 'static' or the load case's name.
        excitation: the load.
        lin: the linearisation.
        response: the response.
        modes_Hz: the six undamped mode frequencies at the point (struts condensed).
        stable: the operating point's tangent stiffness has no negative eigenvalue.
    """

    system: SolvedSystem
    point: str
    excitation: Excitation
    lin: Linearisation
    response: Response
    modes_Hz: tuple[float, ...]
    stable: bool


def need_inertia(model: Model) -> None:
    """ModelError naming powertrain.inertia when the model has none (the mass matrix)."""
    if model.powertrain.inertia is None:
        raise ModelError(f"{model.source or model.name}: powertrain.inertia: not given; the frequency response needs "
                         "the powertrain's inertia ([Ixx, Iyy, Izz, Ixy, Ixz, Iyz], kg m^2)")


def run_frf(system: SolvedSystem, point: str | None, exc: Excitation, *, dynamic: bool = True,
            frequency_dependent: bool = True) -> FrfRun:
    """The frequency response of ``system`` at ``point`` (None: the dead weight's) to ``exc``
    (``frequency_dependent``: the mounts' tables, hydraulic and Maxwell laws where given)."""
    lin = linearise(system, point, dynamic=dynamic, frequency_dependent=frequency_dependent)
    response = solve(lin, exc.frequencies_Hz, exc.load)
    m = operating_modes(system, [point], dynamic=dynamic)[0]
    return FrfRun(system, lin.point, exc, lin, response, tuple(m.frequencies_Hz), m.stable)


def not_finite(run: FrfRun) -> str | None:
    """Where the response of ``run`` is not finite (NaN or inf: an undamped resonance hit
    exactly, or a load beyond double precision), in words; None when every number is."""
    r = run.response
    parts = [r.cg_translation, r.cg_rotation, r.transmitted.reshape(len(r.frequencies_Hz), -1)]
    good = np.all(np.isfinite(np.concatenate([np.abs(p).reshape(len(r.frequencies_Hz), -1) for p in parts], axis=1)),
                  axis=1) & np.isfinite(run.excitation.amplitude)
    if good.all():
        return None
    first = float(r.frequencies_Hz[int(np.argmin(good))])
    return (f"the frequency response is not finite (NaN or inf) at {int((~good).sum())} of {good.size} frequencies, "
            f"the first {first:g} Hz: an undamped resonance hit exactly, or a load beyond double precision")


def transmissibility(run: FrfRun) -> np.ndarray:
    """(nf, nc, 3) |transmitted force component| per unit excitation amplitude (N/N, or
    N/(N m) for a moment); NaN where the amplitude is 0."""
    a = run.excitation.amplitude
    safe = np.where(a > 0, a, np.nan)
    return np.abs(run.response.transmitted[:, :, :3]) / safe[:, None, None]


def damping_summary(lin: Linearisation) -> list[dict[str, Any]]:
    """Per connection the damping used, in the file's units (N s/mm, N m s/deg, or the loss
    factor)."""
    out = []
    for d in lin.damping:
        row: dict[str, Any] = {"name": d.name}
        for g, (key, conv, unit) in enumerate((("translational", units.MM, "N s/mm"), ("rotational", units.DEG, "N m s/deg"))):
            kind = d.kinds[g]
            if kind == STRUCTURAL:
                row[key] = {"kind": kind, "loss_factor": d.loss_factor[3 * g:3 * g + 3].tolist()}
            else:
                row[key] = {"kind": kind, "damping": (d.viscous[3 * g:3 * g + 3] * conv).tolist(), "unit": unit}
        out.append(row)
    return out


def damping_kind(lin: Linearisation) -> str:
    """'viscous', 'structural' or 'mixed' (viscous and structural groups)."""
    kinds = {("structural" if k == STRUCTURAL else "viscous") for d in lin.damping for k in d.kinds}
    return kinds.pop() if len(kinds) == 1 else "mixed"


def _amp_phase(values: np.ndarray, scale: float = 1.0) -> tuple[list, list]:
    return (np.abs(values) * scale).tolist(), np.degrees(np.angle(values)).tolist()


def struts_text(run: FrfRun) -> str:
    """How the struts enter: massless bodies condensed at each frequency, or none."""
    if run.lin.n > 6:
        return "massless, condensed exactly at each frequency"
    return "no strut body (the simplified model: one mount per strut)" if run.system.model.struts else "none"


def frf_dict(run: FrfRun, check: "FrfCrosscheck | None" = None) -> dict[str, Any]:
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
                       "moment_phase_deg": m_ph, "transmissibility": np.where(np.isnan(T[:, c]), None, T[:, c]).tolist()})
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
        "mode_frequencies_Hz": list(run.modes_Hz),
        "frequencies_Hz": r.frequencies_Hz.tolist(),
        "cg": {"translation_mm": t_amp, "rotation_deg": r_amp, "translation_phase_deg": t_ph,
               "rotation_phase_deg": r_ph},
        "mounts": mounts,
        "phase_convention": "a quantity is amplitude * cos(w t + phase) under the load amplitude * cos(w t)",
    }
    if check is not None:
        out["crosscheck"] = crosscheck_dict(check)
    return out


CSV_CG = [f"cg_{a}_{u}" for a, u in (("x", "mm"), ("y", "mm"), ("z", "mm"), ("rx", "deg"), ("ry", "deg"), ("rz", "deg"))]


def frf_csv(run: FrfRun) -> str:
    """CSV: one row per frequency: frequency_Hz, rpm (empty without), the excitation
    amplitude, the CG amplitudes and phases, and per mount Fx Fy Fz amplitudes and phases."""
    r, exc = run.response, run.excitation
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    head = ["frequency_Hz", "rpm", f"excitation_{'N' if exc.unit == 'N' else 'Nm'}"]
    for col in CSV_CG:
        head += [col, col.rsplit("_", 1)[0] + "_phase_deg"]
    for name in run.lin.names:
        for a in "xyz":
            head += [f"{name}:F{a}_N", f"{name}:F{a}_phase_deg"]
    w.writerow(head)
    cg = np.concatenate([r.cg_translation / units.MM, r.cg_rotation / units.DEG], axis=1)
    for i, f in enumerate(r.frequencies_Hz):
        row = [repr(float(f)), "" if exc.rpm is None else repr(float(exc.rpm[i])), repr(float(exc.amplitude[i]))]
        for v in cg[i]:
            row += [repr(float(abs(v))), repr(float(np.degrees(np.angle(v))))]
        for v in r.transmitted[i, :, :3].reshape(-1):
            row += [repr(float(abs(v))), repr(float(np.degrees(np.angle(v))))]
        w.writerow(row)
    return buf.getvalue()


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    widths = [max(len(r[i]) for r in [header] + rows) for i in range(len(header))]
    return ["  ".join(c.rjust(w) for c, w in zip(r, widths)).rstrip()
            for r in [header, ["-" * w for w in widths]] + rows]


def peaks(run: FrfRun) -> list[tuple[str, float, float, float]]:
    """Per mount (name, peak |F| (N, the vector's amplitude sqrt(|Fx|^2 + |Fy|^2 + |Fz|^2)),
    its frequency Hz, and |F| per unit excitation at the lowest frequency)."""
    F = np.linalg.norm(np.abs(run.response.transmitted[:, :, :3]), axis=2)
    out = []
    a0 = run.excitation.amplitude[0]
    for c, name in enumerate(run.lin.names):
        k = int(np.argmax(F[:, c]))
        out.append((name, float(F[k, c]), float(run.response.frequencies_Hz[k]), float(F[0, c] / a0) if a0 > 0 else math.nan))
    return out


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


def frf_text(run: FrfRun, check: "FrfCrosscheck | None" = None) -> str:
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
    unit = "N/N" if exc.unit == "N" else "N/(N m)"
    lines += ["", f"Peak transmitted force per mount (|F| = sqrt(|Fx|^2 + |Fy|^2 + |Fz|^2)); per unit excitation at "
                  f"{num(r.frequencies_Hz[0], 3)} Hz ({unit}):"]
    lines += _table(["mount", "peak |F| (N)", "at (Hz)", "lowest-f |F|/excitation"],
                    [[n, f"{p:.4g}", num(f, 3), f"{t:.4g}"] for n, p, f, t in peaks(run)])
    rpm = exc.rpm is not None
    head = ["f (Hz)"] + (["rpm"] if rpm else []) + [f"excit. ({exc.unit})", "x (mm)", "y (mm)", "z (mm)",
                                                      "rx (deg)", "ry (deg)", "rz (deg)"]
    rows = []
    cg = np.abs(np.concatenate([r.cg_translation / units.MM, r.cg_rotation / units.DEG], axis=1))
    for i, f in enumerate(r.frequencies_Hz):
        rows.append([num(f, 3)] + ([num(exc.rpm[i], 1)] if rpm else []) + [f"{exc.amplitude[i]:.4g}"]
                    + [f"{v:.4g}" for v in cg[i]])
    lines += ["", "CG response (amplitudes)"] + _table(head, rows)
    F = np.abs(r.transmitted[:, :, :3])
    head = ["f (Hz)"] + [f"{n} {a}" for n in run.lin.names for a in ("Fx", "Fy", "Fz")]
    rows = [[num(f, 3)] + [f"{v:.4g}" for v in F[i].reshape(-1)] for i, f in enumerate(r.frequencies_Hz)]
    lines += ["", "Transmitted force amplitudes (N, PCS axes, on what each mount is fixed to; damping included)"]
    lines += _table(head, rows)
    if check is not None:
        lines += [""] + crosscheck_lines(check)
    return "\n".join(lines) + "\n"


# -- the MuJoCo cross-check -------------------------------------------------------------------

@dataclass(frozen=True)
class FrfCheck:
    """One frequency of the cross-check.

    Attributes:
        frequency_Hz: Hz.
        role: where it lies ('below the modes', 'near mode k', 'above the modes', 'given').
        differences: per quantity (``harmonic.relative_differences``) MuJoCo's amplitude
            against the frequency response's, relative.
        phase_deg: the largest phase difference of the quantities compared, deg.
        strut_inertia: the largest relative difference of the massless struts' answer from
            the one with MuJoCo's strut mass (information: the strut's own inertia).
        mujoco: the time run.
        agree: every difference within tolerances.FRF_REL and the run settled.
        printed: the largest relative difference (amplitudes, ``harmonic.relative_differences``)
            of the printed response at this frequency from the checked one, when the printed
            configuration is not the checked one (paper kinematics, massless struts); None
            when nothing printed was given.
    """

    frequency_Hz: float
    role: str
    differences: dict[str, float]
    phase_deg: float
    strut_inertia: float
    mujoco: Any
    agree: bool
    printed: float | None = None

    @property
    def worst(self) -> tuple[str, float]:
        """(quantity, its relative difference) of the largest difference."""
        k = max(self.differences, key=self.differences.get)
        return k, self.differences[k]


@dataclass(frozen=True)
class FrfCrosscheck:
    """The cross-check of a frequency response against MuJoCo.

    Attributes:
        model: the model's name.
        point: the operating point.
        options: the analysis options (the analytic side in exact kinematics).
        strut_mass: MuJoCo's strut mass, kg (the analytic side uses it too; 0 without struts).
        structural: True when some mount is damped by a loss factor (MuJoCo: eta k / w).
        rows: one per frequency.
        dynamic: both sides carry the mounts' dynamic factors (MuJoCo: its slopes scaled by
            them about its operating deflections).
        printed_kinematics: the kinematics of the printed response ('' when none was given).
        constant_factor: True when the model has frequency-dependent mounts, checked with
            tangent x dynamic_factor there (MuJoCo does not carry those laws yet).
    """

    model: str
    point: str
    options: Options
    strut_mass: float
    structural: bool
    rows: tuple[FrfCheck, ...]
    dynamic: bool = False
    printed_kinematics: str = ""
    constant_factor: bool = False

    @property
    def all_agree(self) -> bool:
        """Every frequency agrees."""
        return all(r.agree for r in self.rows)


def check_frequencies(modes_hz: Sequence[float], lin: Linearisation, direction: np.ndarray) -> list[tuple[float, str]]:
    """Three frequencies: half the lowest mode, the mode at which ``direction`` moves the CG
    most (mm and deg), twice the highest mode."""
    f = np.array([m for m in modes_hz if m > 0])
    if not f.size:
        raise ModelError("cross-check: no mode with a positive frequency (an unstable operating point)")
    r = solve(lin, f, direction)
    size = np.linalg.norm(np.abs(np.concatenate([r.cg_translation / units.MM, r.cg_rotation / units.DEG], axis=1)), axis=1)
    k = int(np.argmax(size))
    return [(0.5 * float(f.min()), "below the modes"), (float(f[k]), f"near mode {k + 1 + (6 - f.size)}"),
            (2.0 * float(f.max()), "above the modes")]


def band_frequencies(run: FrfRun) -> list[tuple[float, str]]:
    """The frequencies the cross-check of ``run`` checks, from those it printed (above 0 Hz):
    the lowest, the highest, and between them the one of the largest CG response per unit
    load (mm and deg) when that is a peak (larger than both its neighbours: a resonance in
    the band), else the one nearest the band's geometric middle (no peak inside it); fewer
    when the band has fewer."""
    f = np.asarray(run.response.frequencies_Hz, dtype=float)
    a = np.asarray(run.excitation.amplitude, dtype=float)
    idx = np.flatnonzero(f > 0)
    if not idx.size:
        raise ModelError("cross-check: no frequency above 0 Hz to force MuJoCo at")
    lo, hi = int(idx[np.argmin(f[idx])]), int(idx[np.argmax(f[idx])])
    out = [(float(f[lo]), "lowest of the band")]
    inner = [i for i in idx if f[i] not in (f[lo], f[hi])]
    if inner:
        r = run.response
        size = np.linalg.norm(np.abs(np.concatenate([r.cg_translation / units.MM, r.cg_rotation / units.DEG],
                                                    axis=1)), axis=1) / np.where(a > 0, a, np.inf)
        order = idx[np.argsort(f[idx], kind="stable")]
        k = inner[int(np.argmax(size[inner]))]
        at = int(np.flatnonzero(order == k)[0])
        if size[order[at - 1]] < size[k] > size[order[at + 1]]:
            out.append((float(f[k]), "the band's largest peak"))
        else:
            middle = math.sqrt(f[lo] * f[hi])
            k = inner[int(np.argmin(np.abs(np.log(f[inner] / middle))))]
            out.append((float(f[k]), "middle of the band (no peak inside)"))
    if f[hi] != f[lo]:
        out.append((float(f[hi]), "highest of the band"))
    return out


def _vector(x: np.ndarray, transmitted: np.ndarray) -> np.ndarray:
    return np.concatenate([x[:6], transmitted.reshape(-1)])


def frf_crosscheck(model: Model, options: Options, direction: np.ndarray, case: str | None = None,
                   frequencies: Sequence[float] | Sequence[tuple[float, str]] | None = None, *,
                   dynamic: bool = False, printed: FrfRun | None = None,
                   progress: Callable[[str], None] | None = None) -> FrfCrosscheck:
    """MuJoCo's steady harmonic response against the frequency response (exact kinematics,
    the struts with MuJoCo's mass; ``dynamic``: the mounts' dynamic factors on both sides,
    MuJoCo's slopes scaled by them about its operating deflections) for the load direction
    ``direction`` ((6,), force and moment at the CG, PCS) at ``frequencies`` (Hz, or (Hz,
    role) pairs, e.g. ``band_frequencies``; None: ``check_frequencies``), about the dead
    weight's equilibrium or ``case``'s.  The load is scaled so that the largest mount
    deflection amplitude is CHECK_DEFLECTION_M (or the rotation CHECK_ROTATION_RAD), and
    amplitudes are compared per unit load.  ``printed``: the run the command printed (its
    frequencies must include those checked): how far it is from the checked configuration is
    reported per frequency.  ``progress(line)``: told what runs (for stderr)."""
    import time

    from pms_mujoco.harmonic import harmonic_response, relative_differences
    from pms_mujoco.system import build_system

    from pms.checks.modes import slope_factors

    need_inertia(model)
    exact = options.with_(kinematics="exact")
    system = analyse(model, [case] if case else [], options=exact)
    if case and not system.case(case).converged:
        raise ModelError(f"{model.source}: load case '{case}': the equilibrium did not converge")
    mj = build_system(model, strut=exact.strut, rotational=exact.rotational, strut_mass=exact.strut_mass)
    has_struts = system.assembly.n > 6
    # MuJoCo carries no frequency-dependent law yet: both sides use tangent x dynamic_factor there
    lin_mass = linearise(system, case, dynamic=dynamic, strut_mass=mj.strut_mass if has_struts else None,
                         frequency_dependent=False)
    lin_free = linearise(system, case, dynamic=dynamic, frequency_dependent=False)
    constant = bool(linearise(system, case, dynamic=dynamic).variable)
    dynamic = bool(lin_mass.dynamic)
    factors = slope_factors(system, mj) if dynamic else None
    direction = np.asarray(direction, dtype=complex).reshape(6)
    eta = np.full((len(lin_mass.names), 6), np.nan)
    for c, d in enumerate(lin_mass.damping):
        for g in (0, 1):
            if d.kinds[g] == STRUCTURAL:
                eta[c, 3 * g:3 * g + 3] = d.loss_factor[3 * g:3 * g + 3]
    structural = bool(np.isfinite(eta).any())
    if frequencies is None:
        modes_hz = operating_modes(system, [case], dynamic=dynamic)[0].frequencies_Hz
        chosen = check_frequencies(modes_hz, lin_mass, direction)
    else:
        chosen = [(float(f[0]), str(f[1])) if isinstance(f, tuple) else (float(f), "given") for f in frequencies]
    rows = []
    for i, (f, role) in enumerate(chosen):
        if progress is not None:
            progress(f"pms frf --crosscheck: MuJoCo at {f:.4g} Hz ({i + 1} of {len(chosen)}, {role}) ...")
        t0 = time.perf_counter()
        ref = solve(lin_mass, [f], direction)
        free = solve(lin_free, [f], direction)
        e = np.abs(np.einsum("cjn,n->cj", lin_mass.D, ref.x[0]))
        scale = min(CHECK_DEFLECTION_M / max(float(e[:, :3].max()), 1e-300),
                    CHECK_ROTATION_RAD / max(float(e[:, 3:].max()), 1e-300))
        report = None if progress is None else (
            lambda t, longest, f=f: progress(f"  {f:.4g} Hz: {t:.3g} s simulated (at most {longest:.3g} s)"))
        h = harmonic_response(mj, f, scale * direction, case, loss_factor=eta if structural else None,
                              slope_factors=factors, progress=report)
        a = _vector(ref.x[0], ref.transmitted[0])
        b = _vector(np.concatenate([h.cg_translation, h.cg_rotation]), h.transmitted) / scale
        diffs = relative_differences(np.abs(a), np.abs(b), lin_mass.names)
        keep = relative_differences(a, b, lin_mass.names)  # the same quantities, for the phase
        phase = 0.0
        for label, _, sl in _quantities(lin_mass.names):
            if label in keep:
                big = np.abs(a[sl]) > 1e-3 * np.abs(a[sl]).max()
                phase = max(phase, float(np.degrees(np.abs(np.angle(b[sl][big] / a[sl][big]))).max()))
        inertia = relative_differences(_vector(ref.x[0], ref.transmitted[0]),
                                       _vector(free.x[0], free.transmitted[0]), lin_mass.names)
        agree = h.settled and max(diffs.values()) <= tol.FRF_REL
        shown = None
        if printed is not None:
            k = int(np.argmin(np.abs(printed.response.frequencies_Hz - f)))
            p = printed.response
            amp = float(printed.excitation.amplitude[k])
            pv = _vector(np.concatenate([p.cg_translation[k], p.cg_rotation[k]]), p.transmitted[k]) / amp
            shown = max(relative_differences(np.abs(a), np.abs(pv), lin_mass.names).values())
        rows.append(FrfCheck(f, role, diffs, phase, max(inertia.values()) if inertia else 0.0, h, agree, shown))
        if progress is not None:
            progress(f"pms frf --crosscheck: {f:.4g} Hz {'settled' if h.settled else 'NOT settled'} after "
                     f"{h.duration_s:.3g} s simulated ({h.steps} steps of {h.dt:.3g} s) in {time.perf_counter() - t0:.3g} s"
                     f": largest difference {max(diffs.values()):.2e} ({'agree' if agree else 'DISAGREE'})")
    return FrfCrosscheck(model.name, STATIC if case is None else case, exact, mj.strut_mass if has_struts else 0.0,
                         structural, tuple(rows), dynamic,
                         printed.system.options.kinematics if printed is not None else "", constant)


def _quantities(names):
    from pms_mujoco.harmonic import quantities

    return quantities(names)


def crosscheck_dict(check: FrfCrosscheck) -> dict[str, Any]:
    """The JSON form of the cross-check."""
    return {"tolerance_relative": tol.FRF_REL, "operating_point": check.point, "kinematics": "exact",
            "dynamic_factor_applied": check.dynamic, "strut_mass_kg": check.strut_mass,
            "printed_kinematics": check.printed_kinematics or None, "configuration": checked_said(check),
            "structural_damping_as": "viscous eta k / omega at each frequency" if check.structural else None,
            "all_agree": check.all_agree,
            "frequencies": [{"frequency_Hz": r.frequency_Hz, "role": r.role, "differences": r.differences,
                             "worst": {"quantity": r.worst[0], "relative": r.worst[1]}, "phase_deg": r.phase_deg,
                             "strut_inertia_relative": r.strut_inertia, "agree": r.agree,
                             "printed_vs_checked_relative": r.printed,
                             "mujoco": {"dt_s": r.mujoco.dt, "steps_per_period": r.mujoco.steps_per_period,
                                        "steps": r.mujoco.steps, "duration_s": r.mujoco.duration_s,
                                        "ramp_s": r.mujoco.ramp_s, "settled": r.mujoco.settled,
                                        "transient_relative": r.mujoco.transient, "wall_s": r.mujoco.wall_s}}
                            for r in check.rows]}


def checked_said(check: FrfCrosscheck) -> str:
    """In words, which configuration MuJoCo checked and how it differs from the printed one."""
    said = ("exact kinematics" + (f" (printed: {check.printed_kinematics}; MuJoCo has no small-angle form)"
                                  if check.printed_kinematics and check.printed_kinematics != "exact" else "")
            + (", the mounts' dynamic_factor on both sides (MuJoCo's slopes scaled by it about its operating "
               "deflections)" if check.dynamic else ", no dynamic factor")
            + (f", struts of MuJoCo's mass {check.strut_mass:.4g} kg on both sides (MuJoCo's struts need a mass; "
               "the printed ones are massless)" if check.strut_mass else "")
            + (", loss factors as viscous eta k / w" if check.structural else "")
            + ("; the frequency-dependent mounts (tables, hydraulic, maxwell) as tangent x dynamic_factor with their "
               "loss factor or damping on both sides: MuJoCo does not carry those laws yet" if check.constant_factor
               else ""))
    return said


def crosscheck_said(check: FrfCrosscheck) -> str:
    """The line beside the main tables: which frequencies and configuration were checked, and
    how far the printed response is from the checked one there."""
    freqs = ", ".join(f"{r.frequency_Hz:.4g}" for r in check.rows)
    line = f"MuJoCo check (at the end): at {freqs} Hz of the band asked for; {checked_said(check)}"
    shown = [r.printed for r in check.rows if r.printed is not None]
    if shown:
        line += (f"; the printed response differs from the checked one there by up to {100 * max(shown):.3g} % "
                 "(what the printed configuration leaves out: column 'printed vs checked' of the check)")
    return line


def crosscheck_lines(check: FrfCrosscheck) -> list[str]:
    """The cross-check as text: one row per frequency."""
    lines = ["MuJoCo cross-check (time domain, RK4, steady state fitted over whole periods) against this frequency "
             f"response in {checked_said(check)}; required: {tol.FRF_REL:g} relative (amplitudes):"]
    rows = []
    printed = any(r.printed is not None for r in check.rows)
    for r in check.rows:
        q, d = r.worst
        inertia = f"{r.strut_inertia:.2e}" if check.strut_mass else "-"
        rows.append([num(r.frequency_Hz, 3), r.role, f"{d:.2e}", q, f"{r.phase_deg:.3f}", inertia,
                     *([f"{r.printed:.2e}"] if printed else []),
                     f"{r.mujoco.dt:.3g}", str(r.mujoco.steps_per_period), f"{r.mujoco.duration_s:.3g}",
                     f"{r.mujoco.transient:.1e}", "agree" if r.agree else "DISAGREE"])
    lines += _table(["f (Hz)", "where", "largest diff.", "in", "phase (deg)", "massless struts",
                     *(["printed vs checked"] if printed else []), "dt (s)",
                     "steps/period", "simulated (s)", "transient", "verdict"], rows)
    return lines


# -- the command ------------------------------------------------------------------------------

def cmd_frf(args, fail: Callable[[str], None]) -> int:
    """``pms frf``; returns the exit status."""
    from pms.cli.files import STDOUT, model_inputs, write_output

    model = read_model(args.model)
    need_inertia(model)
    exc = excitation_from(args, model, fail)
    cases = [args.case] if args.case else []
    system = analyse(model, cases, options=options_from(args))
    if args.case and not system.case(args.case).converged:
        print(f"error: {args.model}: load case '{args.case}': the equilibrium did not converge, so there is no "
              "operating point (pms solve gives the details)", file=sys.stderr)
        return EXIT_NOT_CONVERGED
    run = run_frf(system, args.case, exc, dynamic=not args.no_dynamic,
                  frequency_dependent=not args.constant_factor)
    bad = not_finite(run)
    if bad:
        print(f"error: {args.model}: {bad}; nothing written", file=sys.stderr)
        return EXIT_USAGE
    check = None
    if args.crosscheck:
        check = frf_crosscheck(model, options_from(args), exc.direction, args.case, band_frequencies(run),
                               dynamic=not args.no_dynamic, printed=run,
                               progress=lambda line: print(line, file=sys.stderr, flush=True))
    if args.format == "json":
        text = json.dumps(frf_dict(run, check), indent=2) + "\n"
    elif args.format == "csv":
        text = frf_csv(run)
    else:
        text = frf_text(run, check)
    write_output(STDOUT if args.output is None else args.output, text, inputs=model_inputs(args.model))
    if args.plot:
        write_output(args.plot, plot_png(run), inputs=model_inputs(args.model))
    if check is not None and args.format == "csv":
        print("\n".join(crosscheck_lines(check)), file=sys.stderr)
    return EXIT_OK if check is None or check.all_agree else EXIT_DISAGREE


def plot_png(run: FrfRun, title: str | None = None) -> bytes:
    """The transmissibility plot of ``run`` (``plots.transmissibility``)."""
    from pms import plots

    exc = run.excitation
    point = "dead-weight equilibrium" if run.point == STATIC else f"load case '{run.point}'"
    return plots.transmissibility(run.response.frequencies_Hz, transmissibility(run), list(run.lin.names),
                                  run.modes_Hz, "N/N" if exc.unit == "N" else "N/(N m)",
                                  title or f"{run.system.model.name}: {exc.description}; {point}")
