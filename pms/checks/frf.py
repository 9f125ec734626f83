"""The frequency response against MuJoCo (``pms frf --crosscheck`` and the report): MuJoCo's
steady harmonic response (``pms_mujoco.harmonic``, RK4 in the time domain) at a few
frequencies against ``pms_analytic.linear.frf`` in exact kinematics, per unit load, required
to agree to ``tolerances.FRF_REL``; ``frf_crosscheck`` runs it, ``check_frequencies`` and
``band_frequencies`` choose where, ``crosscheck_dict`` and ``crosscheck_lines`` give it as
JSON and text."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from pms_analytic.linear.frf import STRUCTURAL, Linearisation, linearise, solve
from pms_analytic.linear.frf_run import FrfRun, cg_response, need_inertia
from pms_analytic.linear.modes import operating_body_modes
from pms_analytic.model import tolerances as tol
from pms_analytic.model.dynamic import HYDRAULIC, MAXWELL, TABLE
from pms_analytic.model.model import Model, ModelError
from pms_analytic.model.options import Options
from pms_analytic.model.output import num, text_table
from pms_analytic.statics.analysis import STATIC, analyse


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
        k = max(self.differences, key=lambda q: self.differences[q])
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
        constant_factor: True when the model has dynamic stiffness tables, checked with
            tangent x dynamic_factor there (a table has no time-domain form; the hydraulic and
            Maxwell laws are checked as they are: MuJoCo steps them in the time domain).
        time_domain_laws: True when hydraulic or Maxwell laws are checked as they are
            (MuJoCo: the fluid bodies and the branch states, ``pms_mujoco.time_domain``).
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
    time_domain_laws: bool = False

    @property
    def all_agree(self) -> bool:
        """Every frequency agrees."""
        return all(r.agree for r in self.rows)


def check_frequencies(modes_hz: Sequence[float], lin: Linearisation, direction: np.ndarray) -> list[tuple[float, str]]:
    """Three frequencies: half the lowest mode, the mode at which ``direction`` moves the CG
    most (mm and deg), twice the highest mode (``modes_hz``: ascending, every body's: the
    powertrain's six, a subframe's)."""
    f = np.array([m for m in modes_hz if m > 0])
    if not f.size:
        raise ModelError("cross-check: no mode with a positive frequency (an unstable operating point)")
    r = solve(lin, f, direction)
    size = np.linalg.norm(np.abs(cg_response(r)), axis=1)
    k = int(np.argmax(size))
    return [(0.5 * float(f.min()), "below the modes"), (float(f[k]), f"near mode {k + 1 + (len(modes_hz) - f.size)}"),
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
        size = np.linalg.norm(np.abs(cg_response(r)), axis=1) / np.where(a > 0, a, np.inf)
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
    deflection amplitude is tolerances.FRF_CHECK_DEFLECTION_M (or the rotation FRF_CHECK_ROTATION_RAD), and
    amplitudes are compared per unit load.  ``printed``: the run the command printed (its
    frequencies must include those checked): how far it is from the checked configuration is
    reported per frequency.  ``progress(line)``: told what runs (for stderr)."""
    import time

    from pms.checks.modes import slope_factors
    from pms_mujoco.harmonic import harmonic_response, relative_differences
    from pms_mujoco.system import build_system

    need_inertia(model)
    exact = options.with_(kinematics="exact")
    system = analyse(model, [case] if case else [], options=exact)
    if case and not system.case(case).converged:
        raise ModelError(f"{model.source}: load case '{case}': the equilibrium did not converge")
    # MuJoCo steps the hydraulic and Maxwell laws in the time domain (fluid bodies, branch states:
    # pms_mujoco.time_domain); a table has no time-domain form: both sides use tangent x dynamic_factor there
    laws = {law.kind for c in system.assembly.conns for law in c.mount.frequency_dependent if law is not None}
    carried = dynamic and bool(laws & set(TIME_DOMAIN_KINDS))
    mj = build_system(model, strut=exact.strut, rotational=exact.rotational, strut_mass=exact.strut_mass,
                      time_domain_mounts=carried)
    has_struts = bool(system.assembly.strut_names)  # strut bodies (a subframe is not one)
    lin_mass = linearise(system, case, dynamic=dynamic, strut_mass=mj.strut_mass if has_struts else None,
                         frequency_dependent=TIME_DOMAIN_KINDS)
    lin_free = linearise(system, case, dynamic=dynamic, frequency_dependent=TIME_DOMAIN_KINDS)
    constant = dynamic and TABLE in laws
    dynamic = bool(lin_mass.dynamic)
    factors = time_domain_factors(lin_mass, slope_factors(system, mj), mj) if dynamic or carried else None
    direction = np.asarray(direction, dtype=complex).reshape(6)
    eta = np.full((len(lin_mass.names), 6), np.nan)
    for c, d in enumerate(lin_mass.damping):
        for g in (0, 1):
            if d.kinds[g] == STRUCTURAL:
                eta[c, 3 * g:3 * g + 3] = d.loss_factor[3 * g:3 * g + 3]
        for j, kind in enumerate(d.frequency_dependent):
            if kind:  # the law's own damping (MuJoCo's: c_r and the fluid's c_f, or the branches)
                eta[c, j] = np.nan
    structural = bool(np.isfinite(eta).any())
    if frequencies is None:
        # every body's modes with its own mass (a subframe's too), the struts without one massless
        modes_hz = operating_body_modes(system, [case], dynamic=dynamic)[0].frequencies_Hz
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
        scale = min(tol.FRF_CHECK_DEFLECTION_M / max(float(e[:, :3].max()), 1e-300),
                    tol.FRF_CHECK_ROTATION_RAD / max(float(e[:, 3:].max()), 1e-300))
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
                         printed.system.options.kinematics if printed is not None else "", constant, carried)


TIME_DOMAIN_KINDS = (HYDRAULIC, MAXWELL)  #: the laws MuJoCo steps in the time domain


def time_domain_factors(lin: Linearisation, factors: np.ndarray, mj) -> np.ndarray:
    """The slope factors (nc, 6, MuJoCo's connections) with every direction of a time-domain
    law (``lin.variable``) at the factor of its law's 0 Hz stiffness: 1 (the static tangent),
    or k0 / tangent for a Maxwell series that gives k0."""
    out = np.array(factors, dtype=float)
    index = {c.name: i for i, c in enumerate(mj.connections)}
    for v in lin.variable:
        k0 = getattr(v.law, "k0", None)
        out[index[v.name], v.direction] = 1.0 if k0 is None else k0 / v.tangent
    return out


def _quantities(names):
    from pms_mujoco.harmonic import quantities

    return quantities(names)


def crosscheck_dict(check: FrfCrosscheck) -> dict[str, Any]:
    """The JSON form of the cross-check."""
    return {"tolerance_relative": tol.FRF_REL, "operating_point": check.point, "kinematics": "exact",
            "dynamic_factor_applied": check.dynamic, "strut_mass_kg": check.strut_mass,
            "printed_kinematics": check.printed_kinematics or None, "configuration": checked_said(check),
            "structural_damping_as": "viscous eta k / omega at each frequency" if check.structural else None,
            "time_domain_laws": check.time_domain_laws, "tables_as_constant_factor": check.constant_factor,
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
               "the printed ones are massless, a strut the model gives a mass excepted: it has its own everywhere)"
               if check.strut_mass else "")
            + (", loss factors as viscous eta k / w" if check.structural else "")
            + (", the hydraulic and Maxwell mounts as they are (K*(w) on the frequency side; MuJoCo: a fluid body per "
               "hydraulic mount, the Maxwell branches' states stepped)" if check.time_domain_laws else "")
            + ("; the dynamic stiffness tables as tangent x dynamic_factor with their loss factor or damping on both "
               "sides (a table has no time-domain form: fit it with pms fit-dynamic for a Maxwell series MuJoCo "
               "steps)" if check.constant_factor else ""))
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
    lines += text_table(["f (Hz)", "where", "largest diff.", "in", "phase (deg)", "massless struts",
                     *(["printed vs checked"] if printed else []), "dt (s)",
                     "steps/period", "simulated (s)", "transient", "verdict"], rows, label=False)
    return lines
