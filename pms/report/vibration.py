"""The validation report's vibration section and figures (``pms validate``), per model.

Generic strut model, rotational set I, paper kinematics (the report's reference answer), at
the dead-weight equilibrium, the stiffness tangent there times the mounts' dynamic factors,
the damping the model gives (or the MJCF's default): the frequency response
(``pms_analytic.linear.frf``) to a harmonic vertical force at the CG (Zp) and to a harmonic moment
about the crankshaft axis (Yp for a model without one), FREQUENCIES log-spaced from F_LOW to
F_HIGH Hz and 0 Hz (the static limit), as transmissibility plots (every mount's transmitted
force per unit excitation) and a table of their static values and peaks; then the MuJoCo
cross-check of the vertical force at three frequencies (below, near and above the modes:
``pms.checks.frf.frf_crosscheck``, exact kinematics, no dynamic factor, the struts with
MuJoCo's strut mass) with the effect of that strut mass beside it.

``vibration_section(run)`` gives the Markdown lines, ``figures(run)`` the PNGs by file name
(``FIGURE_TEXT``: their captions, keyed as ``pms.report.validation`` keys its own).  Both compute once
per run (``vibration_run``, kept while the run lives).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pms_analytic.model import tolerances as tol
from pms_analytic.linear.excitation import band, force_excitation, moment_excitation
from pms_analytic.linear.frf_run import FrfRun, damping_kind, damping_summary, run_frf, transmissibility

from pms import plots
from pms.checks.frf import FrfCrosscheck, frf_crosscheck
from pms.report.markdown import table

CONFIG = ("generic", "all")  #: the configuration the section shows
F_LOW, F_HIGH, FREQUENCIES = 0.5, 200.0, 300  #: Hz, Hz, log-spaced points (and 0 Hz)

FIGURE_TEXT = {
    "transmissibility_force": "transmissibility under a harmonic vertical force at the CG: every mount's transmitted "
                              "force (Xp, Yp, Zp and the whole vector) per newton of excitation, log-log, the mode "
                              "frequencies dotted (paper kinematics, dead weight, the model's damping)",
    "transmissibility_moment": "transmissibility under a harmonic moment about the crankshaft axis at the CG: every "
                               "mount's transmitted force per N m of excitation (the same conditions)",
}


@dataclass(frozen=True)
class VibrationRun:
    """The vibration results of one model for the report.

    Attributes:
        force, moment: the frequency responses to the vertical force and the crank-axis moment.
        check: MuJoCo against the force's frequency response.
        missing: why there is none ('' when there is).
    """

    force: FrfRun | None
    moment: FrfRun | None
    check: FrfCrosscheck | None
    missing: str = ""


_RUNS: dict[int, tuple[object, VibrationRun]] = {}


def vibration_run(run) -> VibrationRun:
    """The vibration results of a ``pms.report.validation.ModelRun`` (computed once per run object)."""
    key = id(run)
    if key in _RUNS and _RUNS[key][0] is run:
        return _RUNS[key][1]
    model = run.model
    if model.powertrain.inertia is None:
        out = VibrationRun(None, None, None, "the model gives no powertrain.inertia")
    else:
        cc = run.checks[CONFIG]
        f = np.concatenate([[0.0], np.geomspace(F_LOW, F_HIGH, FREQUENCIES)])
        crank = model.powertrain.crank_axis
        axis = np.asarray(crank, float) if crank is not None else np.array([0.0, 1.0, 0.0])
        at = band(f)
        force = run_frf(cc.paper, None, force_excitation((0.0, 0.0, 1.0), at, "a vertical force (Zp) at the CG"))
        moment = run_frf(cc.paper, None, moment_excitation(
            axis, at, "a moment about the crankshaft axis at the CG"
            + ("" if crank is not None else " (Yp: no crank_axis given)")))
        check = frf_crosscheck(model, cc.exact.options, force.excitation.direction)
        out = VibrationRun(force, moment, check)
    _RUNS[key] = (run, out)
    return out


def failures(run) -> list[str]:
    """What the vibration section of a ``pms.report.validation.ModelRun`` reports as failing
    (a DISAGREE verdict of the MuJoCo check), one phrase each; empty when all agree."""
    check = vibration_run(run).check
    if check is None:
        return []
    return [f"{run.stem}: frequency response at {r.frequency_Hz:.4g} Hz: MuJoCo and the analytic answer disagree"
            for r in check.rows if not r.agree]


def _g(v: float) -> str:
    return f"{v:.4g}"


def _peak_rows(fr: FrfRun) -> list[list[str]]:
    """Per mount: |F| per unit excitation at 0 Hz, its peak and where, and at F_HIGH."""
    T = np.linalg.norm(transmissibility(fr), axis=2)  # (nf, nc)
    f = fr.response.frequencies_Hz
    rows = []
    for c, name in enumerate(fr.lin.names):
        k = int(np.nanargmax(T[:, c]))
        rows.append([name, _g(T[0, c]), _g(T[k, c]), f"{f[k]:.2f}", _g(T[-1, c])])
    return rows


def _ground_sum(fr: FrfRun) -> np.ndarray:
    """|sum of the forces on the body| per unit excitation at each frequency (the mounts fixed
    to the body: ordinary mounts and each strut's mount 2)."""
    conns = fr.system.assembly.conns
    ground = [c for c, conn in enumerate(conns) if conn.body_b < 0]
    total = fr.response.transmitted[:, ground, :3].sum(axis=1)
    return np.linalg.norm(np.abs(total), axis=1) / fr.excitation.amplitude


def _check_rows(check: FrfCrosscheck) -> list[list[str]]:
    rows = []
    for r in check.rows:
        q, d = r.worst
        h = r.mujoco
        inertia = f"{r.strut_inertia:.1e}" if check.strut_mass else "-"
        rows.append([r.role, f"{r.frequency_Hz:.3f}", f"{d:.1e}", q, f"{r.phase_deg:.3f}", inertia,
                     f"{h.dt:.3g}", str(h.steps_per_period), f"{h.duration_s:.2f}", f"{h.transient:.0e}",
                     "agree" if r.agree else "**DISAGREE**"])
    return rows


def vibration_section(run) -> list[str]:
    """The Markdown lines of the vibration section of one ``pms.report.validation.ModelRun``."""
    vr = vibration_run(run)
    if vr.missing:
        return [f"No frequency response: {vr.missing}.", ""]
    assert vr.force is not None and vr.moment is not None and vr.check is not None  # all there unless missing
    fr = vr.force
    damping = damping_summary(fr.lin)
    kinds = sorted({d[g]["kind"] for d in damping for g in ("translational", "rotational")})
    modes = ", ".join(f"{m:.3f}" for m in fr.modes_Hz)
    lines = [
        "Generic strut model, rotational set I, paper kinematics, at the dead-weight equilibrium: the frequency "
        "response (`pms frf`) of the powertrain on its mounts, (K_T + i H + i w C - w^2 M) X = F with K_T the "
        "tangent stiffness there" + (" times the mounts' dynamic_factor" if fr.lin.dynamic else "") + ", the "
        "damping of the model per mount (" + ", ".join(kinds) + f"; {damping_kind(fr.lin)} overall) and the "
        "struts massless, condensed exactly at each frequency. Excitations: a harmonic vertical force (Zp) and a "
        f"harmonic moment about the crankshaft axis, both at the CG, {FREQUENCIES} frequencies log-spaced from "
        f"{F_LOW:g} to {F_HIGH:g} Hz and 0 Hz. Modes (undamped, Hz): {modes}.", "",
        "Transmitted force |F| (the whole vector's amplitude) per unit excitation (N/N for the force, N/(N m) for "
        "the moment): at 0 Hz, at its peak, and at the highest frequency:", ""]
    for title, run_ in (("vertical force", fr), ("moment about the crankshaft axis", vr.moment)):
        lines += [f"Under a {title}:", ""]
        lines += table(["mount", "0 Hz", "peak", "at (Hz)", f"{F_HIGH:g} Hz"], _peak_rows(run_))
    g = _ground_sum(fr)
    lines += [f"The forces on the body (the ordinary mounts and each strut's mount 2) add up, at 0 Hz, to "
              f"{g[0]:.9f} of the vertical force (the static limit: the mounts carry the whole load), and to "
              f"{g[-1]:.3g} of it at {F_HIGH:g} Hz (isolation).", ""]
    c = vr.check
    lines += ["MuJoCo cross-check of the vertical force: the MJCF model forced harmonically with its mount damping "
              "(`pms_mujoco.harmonic`: MuJoCo's RK4 with the load at every stage's time, at least 50 steps a period "
              "and below the stable step, a smooth start, run until the transient left is below 1e-4, amplitudes "
              "fitted by least squares on sin/cos over whole periods), the load scaled so that the largest mount "
              "deflection amplitude is 0.01 mm or 0.01 deg, against the frequency response in exact kinematics "
              "(MuJoCo's), without dynamic factor (MuJoCo's curves have none)"
              + (f", the struts with MuJoCo's mass {c.strut_mass:.4g} kg (the 'massless struts' column: how far the "
                 "massless struts' answer lies from that, the strut's own inertia)" if c.strut_mass else "")
              + (", loss factors as the viscous damping eta k / w at each frequency" if c.structural else "")
              + f". Required: {tol.FRF_REL:g} relative, every amplitude of every quantity (CG translation, CG "
                "rotation, each mount's force and moment) against the quantity's largest.", ""]
    lines += table(["where", "f (Hz)", "largest difference", "in", "phase (deg)", "massless struts", "dt (s)",
                     "steps/period", "simulated (s)", "transient", "verdict"], _check_rows(c))
    return lines


def _placeholder(text: str) -> bytes:
    return plots.transmissibility(np.array([1.0]), np.full((1, 0, 3), np.nan), [], [], "-", text)


def figures(run) -> dict[str, bytes]:
    """The vibration figures of one ``pms.report.validation.ModelRun`` by file name (keys of FIGURE_TEXT)."""
    vr = vibration_run(run)
    label = run.model.name
    if vr.missing:
        return {f"{run.stem}_{k}.png": _placeholder(f"No frequency response: {vr.missing}: {label}") for k in FIGURE_TEXT}
    assert vr.force is not None and vr.moment is not None  # both there unless missing
    out = {}
    for key, fr in (("transmissibility_force", vr.force), ("transmissibility_moment", vr.moment)):
        exc = fr.excitation
        out[f"{run.stem}_{key}.png"] = plots.transmissibility(
            fr.response.frequencies_Hz, transmissibility(fr), list(fr.lin.names), fr.modes_Hz,
            "N/N" if exc.unit == "N" else "N/(N m)",
            f"Transmissibility, {exc.description} (dead-weight equilibrium, paper kinematics, generic, set I): {label}")
    return out
