"""The validation report's section on a powertrain on a subframe (``pms validate``), per model
with a [[body]].

The model beside its rigid-ground twin (``pms_analytic.model.model.on_rigid_ground``: the
same powertrain, each mount or strut end on a [[body]] re-attached to the ground at the same
point, the bodies and their bushings removed), generic strut model, rotational set I:

- statics (the cross-check's own solves, Newton in exact and paper kinematics): the CG
  displacement per load case of both models and their difference, the deflections and forces
  of the mounts both have, the subframe's bushings, and the subframe's own displacement;
- modes at the dead weight: every mode of the bodies with a mass (12 with one subframe), the
  body each lives on, the KED per body and coordinate, beside the twin's six;
- the force transmitted into the body (the sum over the connections fixed to the ground, by
  what they come from: the powertrain's mounts, the subframe's bushings, a strut) under a unit
  vertical force and a unit moment about the crankshaft axis at the CG (the vibration
  section's runs, paper kinematics, dead weight; the twin under the same excitations): a
  figure and a table of the 0 Hz, peak and high-frequency values, and the 0 Hz balance;
- every MuJoCo check of the subframe model: the statics cross-check (``pms crosscheck``'s, the
  run's own), the modes check (the modes section's), the frequency-response check of the
  vertical force (the vibration section's) and of the moment (this section's own, three
  frequencies: half the lowest mode, the mode that moves the CG most, twice the highest).

Only the moment's frequency-response check is MuJoCo work of this section's own (about 3 s of
CPU time here); building the section on a run that holds only the generic, set I
cross-check (as the tests do) costs about 25 s in all, the cross-check's 5 s, the modes
section's ringdowns 6 s and the two harmonic checks 7 s among it.

``subframe_section(run, number)`` gives the Markdown lines (none for a model without a
[[body]]), ``figures(run)`` the PNGs by file name, ``failures(run)`` what fails; all compute
once per run (``subframe_run``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pms import plots
from pms.checks.frf import FrfCrosscheck, frf_crosscheck
from pms.report import modes as report_modes, vibration as report_vibration
from pms.report.markdown import f1, f2, f3, sci, table
from pms_analytic.linear.frf_run import FrfRun, run_frf
from pms_analytic.linear.modes import COORDINATES, NP, BodyModes, Modes, operating_body_modes, operating_modes
from pms_analytic.model import tolerances as tol
from pms_analytic.model.model import GROUND, Model, body_names, on_rigid_ground
from pms_analytic.model.results import CaseResult, ModelResult
from pms_analytic.statics.analysis import SolvedSystem, analyse

CONFIG = report_vibration.CONFIG  #: the configuration the section shows (the vibration section's)
TWIN = "rigid ground"  #: the label of the twin in tables and figures

FIGURE_TEXT = {
    "subframe_force": "the force transmitted into the body under a unit vertical force (Zp) at the CG, the "
                      "subframe model beside the same powertrain on rigid ground: the vector sum over every "
                      "connection fixed to the body and over each path (the powertrain's mounts, the subframe's "
                      "bushings, the strut), per newton (paper kinematics, dead weight, the model's damping); "
                      "dotted: the subframe model's modes",
    "subframe_moment": "the same under a unit moment about the crankshaft axis at the CG, per N m",
}


@dataclass(frozen=True)
class Paths:
    """The force into the body of one frequency response, by path.

    Attributes:
        names: 'into the body' (every connection fixed to it), then one per moving body the
            connections fixed to the body come from ('from the powertrain', 'from subframe',
            'from strut lower_strut').
        members: per path the names of its connections.
        force: (nf, npaths, 3) complex force amplitude per unit excitation, N/N or N/(N m), PCS.
        balance: (6,) at 0 Hz |the sum of the forces (N) and of their moments about the CG
            (N m, each connection's own moment included) on the body, minus the unit load|
            (a residual: zero when the mounts carry the whole static load).
    """

    names: tuple[str, ...]
    members: tuple[tuple[str, ...], ...]
    force: np.ndarray
    balance: np.ndarray


@dataclass(frozen=True)
class SubframeRun:
    """The subframe model and its rigid-ground twin for the report.

    Attributes:
        twin: the rigid-ground model (``on_rigid_ground``).
        exact, paper: the subframe model solved (the cross-check's solves).
        twin_exact, twin_paper: the twin solved with the same options.
        modes: (paper, exact) every mode of the massive bodies at the dead weight.
        twin_modes: (paper, exact) the twin's six modes at the dead weight.
        frf: the subframe model's frequency responses (force, moment: the vibration section's).
        twin_frf: the twin's under the same excitations.
        paths, twin_paths: the force into the body by path (force, moment).
        moment_check: MuJoCo against the moment's frequency response (exact kinematics).
    """

    twin: Model
    exact: SolvedSystem
    paper: SolvedSystem
    twin_exact: SolvedSystem
    twin_paper: SolvedSystem
    modes: tuple[BodyModes, BodyModes]
    twin_modes: tuple[Modes, Modes]
    frf: tuple[FrfRun, FrfRun]
    twin_frf: tuple[FrfRun, FrfRun]
    paths: tuple[Paths, Paths]
    twin_paths: tuple[Paths, Paths]
    moment_check: FrfCrosscheck


def body_paths(fr: FrfRun) -> Paths:
    """The force into the body of ``fr`` per unit excitation: the sum over every connection
    fixed to the ground, and over those coming from each moving body (``Paths``)."""
    asm = fr.system.assembly
    model = fr.system.model
    names = body_names(model, asm.strut)
    extra = {b.name for b in model.bodies}
    ground = [c for c in range(len(asm.conns)) if asm.conns[c].body_b == GROUND]
    groups = {"into the body": ground}
    for b, body in enumerate(names):
        rows = [c for c in ground if asm.conns[c].body_a == b]
        if rows:
            groups["from the powertrain" if b == 0 else f"from {body}" if body in extra else f"from strut {body}"] = rows
    amp = np.asarray(fr.excitation.amplitude, dtype=float)
    T = fr.response.transmitted / np.where(amp > 0, amp, np.nan)[:, None, None]
    force = np.stack([T[:, rows, :3].sum(axis=1) for rows in groups.values()], axis=1)
    pos = np.array([asm.conns[c].position for c in ground]).reshape(len(ground), 3)
    at0 = T[0, ground]
    total = np.concatenate([at0[:, :3].sum(axis=0), (np.cross(pos, at0[:, :3]) + at0[:, 3:]).sum(axis=0)])
    load = fr.response.load[0] / (amp[0] if amp[0] > 0 else np.nan)
    members = tuple(tuple(asm.conns[c].name for c in rows) for rows in groups.values())
    return Paths(tuple(groups), members, force, np.abs(total - load))


_RUNS: dict[int, tuple[object, SubframeRun]] = {}


def subframe_run(run) -> SubframeRun:
    """The subframe comparison of a ``pms.report.validation.ModelRun`` whose model has a
    [[body]] (computed once per run object; the run's cross-check, the modes and the vibration
    sections' results are reused)."""
    key = id(run)
    if key in _RUNS and _RUNS[key][0] is run:
        return _RUNS[key][1]
    cc = run.checks[CONFIG]
    exact, paper = cc.exact, cc.paper
    twin = on_rigid_ground(run.model)
    twin_exact = analyse(twin, options=exact.options)
    twin_paper = analyse(twin, options=paper.options)
    modes = (operating_body_modes(paper, [None], dynamic=False)[0], operating_body_modes(exact, [None], dynamic=False)[0])
    twin_modes = (operating_modes(twin_paper, [None], dynamic=False)[0], operating_modes(twin_exact, [None], dynamic=False)[0])
    vr = report_vibration.vibration_run(run)
    assert vr.force is not None and vr.moment is not None  # a [[body]] model has its inertia (the reader's check)
    frf = (vr.force, vr.moment)
    twin_frf = tuple(run_frf(twin_paper, None, fr.excitation) for fr in frf)
    moment_check = frf_crosscheck(run.model, exact.options, vr.moment.excitation.direction)
    out = SubframeRun(twin, exact, paper, twin_exact, twin_paper, modes, twin_modes, frf,
                      (twin_frf[0], twin_frf[1]), (body_paths(frf[0]), body_paths(frf[1])),
                      (body_paths(twin_frf[0]), body_paths(twin_frf[1])), moment_check)
    _RUNS[key] = (run, out)
    return out


def failures(run) -> list[str]:
    """What this section of a ``pms.report.validation.ModelRun`` reports as failing (the
    rigid-ground twin's solve, the MuJoCo check of the moment's frequency response), one
    phrase each; empty for a model without a [[body]] or when all hold.  The cross-check, the
    modes check and the vertical force's check are the other sections' (their failures)."""
    if not run.model.bodies:
        return []
    sr = subframe_run(run)
    out = [f"{run.stem}: on rigid ground, load case '{c.name}' ({k} kinematics): the solve did not converge"
           for k, res in (("exact", sr.twin_exact), ("paper", sr.twin_paper)) for c in res.cases if not c.converged]
    out += [f"{run.stem}: frequency response to the moment at {r.frequency_Hz:.4g} Hz: MuJoCo and the analytic "
            "answer disagree" for r in sr.moment_check.rows if not r.agree]
    return out


# -- statics -----------------------------------------------------------------------------

def _pose(c: CaseResult) -> np.ndarray:
    return np.array([*c.cg_translation_mm, *c.cg_rotation_deg])


def _cg_rows(sr: SubframeRun) -> list[list[str]]:
    rows = []
    for ce, te, cp, tp in zip(sr.exact.cases, sr.twin_exact.cases, sr.paper.cases, sr.twin_paper.cases):
        a, b = _pose(ce), _pose(te)
        rows.append([ce.name, "subframe", *map(f3, a)])
        rows.append(["", TWIN, *map(f3, b)])
        rows.append(["", "difference", *map(f3, a - b)])
        rows.append(["", "difference, paper kinematics", *map(f3, _pose(cp) - _pose(tp))])
    return rows


def _vec(v) -> str:
    return " ".join(f3(x) for x in v)


def _mount_rows(sr: SubframeRun) -> list[list[str]]:
    rows = []
    for ce, te in zip(sr.exact.cases, sr.twin_exact.cases):
        for i, tm in enumerate(te.mounts):
            m = ce.mount(tm.name)
            dd = float(np.abs(np.subtract(m.deflection_mm, tm.deflection_mm)).max())
            df = float(np.abs(np.subtract(m.force_N, tm.force_N)).max())
            rows.append([ce.name if i == 0 else "", tm.name, _vec(m.deflection_mm), _vec(tm.deflection_mm), f3(dd),
                         " ".join(f2(x) for x in m.force_N), " ".join(f2(x) for x in tm.force_N), f2(df)])
    return rows


def _bushing_rows(sr: SubframeRun) -> list[list[str]]:
    kept = {m.name for m in sr.twin_exact.cases[0].mounts} if sr.twin_exact.cases else set()
    rows = []
    for ce in sr.exact.cases:
        first = True
        for m in ce.mounts:
            if m.name in kept:
                continue
            rows.append([ce.name if first else "", m.name, _vec(m.deflection_mm), _vec(m.rotation_deg),
                         " ".join(f2(x) for x in m.force_N), " ".join(map(str, m.range_translational))])
            first = False
    return rows


def _body_rows(sr: SubframeRun) -> list[list[str]]:
    bodies = [b.name for b in sr.exact.model.bodies]
    rows = []
    for label, pe, pp in [("static (under the weights, from the unloaded mounts)", sr.exact.static.bodies,
                           sr.paper.static.bodies),
                          *((c.name, c.bodies, p.bodies) for c, p in zip(sr.exact.cases, sr.paper.cases))]:
        for b in bodies:
            e = next(x for x in pe if x.name == b)
            p = next(x for x in pp if x.name == b)
            rows.append([label, b, *map(f3, (*e.translation_mm, *e.rotation_deg)),
                         *map(f3, (*p.translation_mm, *p.rotation_deg))])
    return rows


def _largest_difference(a: ModelResult, b: ModelResult) -> tuple[float, float, str, str]:
    """(mm, deg, case of mm, case of deg): the largest CG difference between the two models."""
    mm = [(float(np.abs(_pose(x)[:3] - _pose(y)[:3]).max()), x.name) for x, y in zip(a.cases, b.cases)]
    dg = [(float(np.abs(_pose(x)[3:] - _pose(y)[3:]).max()), x.name) for x, y in zip(a.cases, b.cases)]
    (m, mc), (d, dc) = max(mm, default=(0.0, "-")), max(dg, default=(0.0, "-"))
    return m, d, mc, dc


def _statics_lines(sr: SubframeRun) -> list[str]:
    st, ts = sr.exact.static, sr.twin_exact.static
    mm, dg, mc, dc = _largest_difference(sr.exact, sr.twin_exact)
    lines = ["#### Statics: the subframe beside rigid ground", "",
             "Generic strut model, rotational set I, Newton in both kinematics, every body in equilibrium with its "
             f"weight (the dead-weight step on the subframe too). Under the weights alone the CG sags "
             f"{st.cg_translation_mm[2]:.4f} mm on the subframe and {ts.cg_translation_mm[2]:.4f} mm on rigid ground. "
             "The CG displacement from the static equilibrium per load case, exact kinematics (xp yp zp in mm, "
             "alpha beta gamma in deg), the subframe model, the same powertrain on rigid ground, their difference, "
             "and the difference in paper kinematics. Largest difference, exact kinematics: "
             f"{f3(mm)} mm ({mc}), {f3(dg)} deg ({dc}).", ""]
    lines += table(["case", "model", "xp (mm)", "yp (mm)", "zp (mm)", "alpha (deg)", "beta (deg)", "gamma (deg)"],
                   _cg_rows(sr))
    lines += ["The mounts both models have, exact kinematics: deflection (LCS, total, mm, u v w) and reaction (PCS, "
              "N, Fx Fy Fz) on the subframe and on rigid ground, and the largest difference of a component:", ""]
    lines += table(["case", "mount", "deflection, subframe (mm)", f"deflection, {TWIN} (mm)", "largest |diff| (mm)",
                    "force, subframe (N)", f"force, {TWIN} (N)", "largest |diff| (N)"], _mount_rows(sr))
    lines += ["The subframe's bushings (exact kinematics): deflection (mm), rotation (deg), reaction (N) and the "
              "curves' ranges (u v w):", ""]
    lines += table(["case", "bushing", "deflection u v w (mm)", "rotation u v w (deg)", "force Fx Fy Fz (N)",
                    "ranges u v w"], _bushing_rows(sr))
    lines += ["The subframe's own displacement (its CG, PCS axes; the static row from the unloaded bushings, the "
              "cases from the static equilibrium), exact and paper kinematics:", ""]
    lines += table(["point", "body", "x (mm)", "y (mm)", "z (mm)", "rx (deg)", "ry (deg)", "rz (deg)",
                    "paper: x (mm)", "y (mm)", "z (mm)", "rx (deg)", "ry (deg)", "rz (deg)"], _body_rows(sr))
    return lines


# -- modes -------------------------------------------------------------------------------

def _massive(bm: BodyModes) -> list[int]:
    """The bodies (indices into ``bm.bodies``) that take kinetic energy (massless struts do not)."""
    return [b for b in range(len(bm.bodies)) if bm.body_share_percent[b].max() > 0.0]


def _dominant(bm: BodyModes, j: int) -> str:
    i = int(np.argmax(bm.ked_percent[:, j]))
    return f"{bm.bodies[i // NP]} {COORDINATES[i % NP]}"


def _modes_lines(sr: SubframeRun, run) -> list[str]:
    (bp, be), (tp, te) = sr.modes, sr.twin_modes
    pt = be.powertrain_modes
    twin_of = {j: k for k, j in enumerate(pt)}  # the powertrain's modes paired with the twin's in ascending order
    keep = _massive(be)
    rows = []
    for j, f in enumerate(be.frequencies_Hz):
        shares = " / ".join(f1(be.body_share_percent[b, j]) for b in keep)
        k = twin_of.get(j)
        twin = ["-", "-", "-"] if k is None else [
            f"{f3(tp.frequencies_Hz[k])} / {f3(te.frequencies_Hz[k])}", te.dominant[k],
            f2(100.0 * (f / te.frequencies_Hz[k] - 1.0))]
        rows.append([str(j + 1), f"{f3(bp.frequencies_Hz[j])} / {f3(f)}", be.body[j], shares, _dominant(be, j), *twin])
    mr = report_modes.modes_run(run)
    lines = ["#### Modes: the subframe beside rigid ground", "",
             f"At the dead weight, static tangent stiffness (no dynamic factor), the struts massless (condensed): "
             f"every mode of the bodies with a mass, {len(be.frequencies_Hz)} on the subframe model "
             f"({sum(1 for b in be.body if b == 'powertrain')} living on the powertrain, "
             f"{sum(1 for b in be.body if b != 'powertrain')} on the subframe: the body with the largest share of "
             "the mode's kinetic energy), beside the six of the same powertrain on rigid ground, paired in ascending "
             "order with the six that live on the powertrain (the change: subframe over rigid ground, exact "
             "kinematics). Frequencies in Hz, paper / exact kinematics:", ""]
    lines += table(["mode", "subframe model (Hz)", "lives on",
                    "kinetic energy, " + " / ".join(be.bodies[b] for b in keep) + " (%)",
                    "dominant coordinate", f"{TWIN} (Hz)", f"{TWIN}: dominant", "change (%)"], rows)
    lines += ["KED of the subframe model per body and coordinate (% of each mode's kinetic energy; exact "
              "kinematics, at each body's CG, PCS axes):", ""]
    lines += table(["", *(f"{j + 1}: {f2(f)} Hz" for j, f in enumerate(be.frequencies_Hz))],
                   [[f"{be.bodies[b]} {c}", *(f1(be.ked_percent[NP * b + i, j]) for j in range(len(be.frequencies_Hz)))]
                    for b in keep for i, c in enumerate(COORDINATES)])
    lines += [f"KED on {TWIN} (%; exact kinematics):", ""]
    lines += table(["", *(f"{k + 1}: {f2(f)} Hz" for k, f in enumerate(te.frequencies_Hz))],
                   [[c, *(f1(te.ked_percent[i, k]) for k in range(6))] for i, c in enumerate(COORDINATES)])
    if mr.check is not None:
        p = mr.check.points[0]
        lines += ["MuJoCo's modes of the subframe model (the modes section's check: its own static answer and the "
                  "central differences of its own forces, the subframe a body of its own in the MJCF, its bushings "
                  "in the same force callback), at the dead weight, against exact kinematics (Hz):", ""]
        lines += table(["", *(str(j + 1) for j in range(len(p.mujoco_hz) + len(p.mujoco_strut_hz)))],
                       [["exact", *(f"{f:.6f}" for f in (*p.exact.frequencies_Hz, *p.exact_other_hz))],
                        ["MuJoCo", *(f"{f:.6f}" for f in (*p.mujoco_hz, *p.mujoco_strut_hz))],
                        ["relative", *(sci(r) for r in (*p.relative, *p.strut_relative))]])
        verdict = "all agree" if mr.check.all_agree else "**SOME DISAGREE**"
        lines += [f"Over the dead weight and every load case ({len(mr.check.points)} points, powertrain and subframe "
                  f"modes): largest relative difference {sci(mr.check.max_relative)} (required {tol.MODES_REL:g}): "
                  f"{verdict}.", ""]
    return lines


# -- transmitted forces ------------------------------------------------------------------

def _g(v: float) -> str:
    return f"{v:.4g}"


def isolation_frequency(sr: SubframeRun) -> float:
    """Hz: twice the highest of the subframe model's powertrain modes (paper kinematics, the
    frequency responses'): above it the powertrain is isolated, and the subframe's own modes lie."""
    bp = sr.modes[0]
    return 2.0 * max(bp.frequencies_Hz[j] for j in bp.powertrain_modes)


def local_peak(f: np.ndarray, size: np.ndarray, above: float) -> int | None:
    """The index of the largest local peak of ``size`` (nf,) above ``above`` Hz (a value
    larger than both its neighbours), or None when it has none there."""
    k = [i for i in range(1, len(f) - 1) if f[i] > above and size[i - 1] < size[i] > size[i + 1]]
    return max(k, key=lambda i: size[i]) if k else None


def _path_rows(label: str, fr: FrfRun, paths: Paths, above: float) -> list[list[str]]:
    f = fr.response.frequencies_Hz
    size = np.linalg.norm(np.abs(paths.force), axis=2)  # (nf, npaths)
    rows = []
    for p, (name, members) in enumerate(zip(paths.names, paths.members)):
        k = int(np.nanargmax(size[:, p]))
        kh = local_peak(f, size[:, p], above)
        high = ["none", "-"] if kh is None else [_g(size[kh, p]), f"{f[kh]:.2f}"]
        rows.append([label if p == 0 else "", name if p == 0 else f"{name}: {', '.join(members)}", _g(size[0, p]),
                     _g(size[k, p]), f"{f[k]:.2f}", *high, _g(size[-1, p])])
    return rows


def _transmitted_lines(sr: SubframeRun, stem: str) -> list[str]:
    above = isolation_frequency(sr)
    f_high = sr.frf[0].response.frequencies_Hz[-1]
    lines = ["#### The force into the body: through the subframe and directly on rigid ground", "",
             "The vibration section's frequency responses of the subframe model (paper kinematics, dead weight, the "
             "model's damping: its default where it gives none, the same for the mounts both models have) and the "
             "same excitations on rigid ground. |F| is the amplitude of the vector sum of the forces on the body "
             "over the connections named, per unit excitation (N/N; N/(N m) for the moment): at 0 Hz, at its peak, "
             f"at its largest local peak above {above:.2f} Hz (twice the highest powertrain mode: in the isolation "
             f"range, where the subframe's own modes lie; 'none' where it falls without one) and at {f_high:g} Hz.",
             ""]
    for title, k, unit in (("a unit vertical force (Zp) at the CG", 0, "N/N"),
                           ("a unit moment about the crankshaft axis at the CG", 1, "N/(N m)")):
        lines += [f"Under {title} ({unit}):", ""]
        lines += table(["model", "path", "0 Hz", "peak", "at (Hz)", f"local peak above {above:.2f} Hz", "at (Hz)",
                        f"{f_high:g} Hz"],
                       _path_rows("subframe", sr.frf[k], sr.paths[k], above)
                       + _path_rows(TWIN, sr.twin_frf[k], sr.twin_paths[k], above))
    worst = max(float(p.balance.max()) for p in (*sr.paths, *sr.twin_paths))
    lines += ["At 0 Hz the forces on the body add up to the load and their moments about the CG to the moment, in "
              f"both models (the static limit): the largest residual of the four balances is {sci(worst)} N or N m "
              "per unit load.", ""]
    for key, text in FIGURE_TEXT.items():
        lines += [f"![{text}]({stem}_{key}.png)", "", f"*{stem}_{key}.png: {text}.*", ""]
    return lines


# -- MuJoCo ------------------------------------------------------------------------------

def _mujoco_lines(run, sr: SubframeRun) -> list[str]:
    cc = run.checks[CONFIG]
    rows = []
    for c in cc.cases:
        s, n = c.settle_vs_exact, c.newton_vs_exact
        verdict = "ill-posed (not required)" if c.agree is None else ("agree" if c.agree else "**DISAGREE**")
        rows.append([c.name, *(f"{sci(max(d.cg_translation_mm, d.mount_deflection_mm))} / "
                               f"{sci(max(d.cg_rotation_deg, d.mount_rotation_deg))} / {sci(d.force_N)}" for d in (s, n)),
                     sci(c.inverse_residual_at_exact), verdict])
    lines = ["#### Every MuJoCo check of the subframe model", "",
             "Statics (`pms crosscheck`: MuJoCo settled and MuJoCo Newton against the analytic exact answer, the "
             "subframe a body of its own in the MJCF with its weight; its bushings' deflections are among the "
             f"mounts compared). Largest |difference| in mm / deg / N (required {tol.CROSSCHECK_MM:g} mm, "
             f"{tol.CROSSCHECK_DEG:g} deg, {tol.CROSSCHECK_N:g} N; inverse residual {tol.INVERSE_RESIDUAL:g}):", ""]
    lines += table(["case", "settled vs exact", "Newton vs exact", "inverse residual at exact (N, N m)", "verdict"],
                   rows)
    vr = report_vibration.vibration_run(run)
    checks = [("vertical force", vr.check), ("moment about the crank axis", sr.moment_check)]
    rows = []
    for what, check in checks:
        if check is None:
            continue
        for r in check.rows:
            q, d = r.worst
            rows.append([what, r.role, f"{r.frequency_Hz:.3f}", f"{d:.1e}", q, f"{r.phase_deg:.3f}",
                         f"{r.mujoco.duration_s:.2f}", "agree" if r.agree else "**DISAGREE**"])
    lines += ["Frequency response (`pms frf --crosscheck`: MuJoCo's RK4 forced harmonically, exact kinematics, the "
              "struts with MuJoCo's mass, no dynamic factor; the vertical force is the vibration section's check, the "
              "moment this section's), every amplitude of every quantity (CG translation and rotation, each mount's "
              f"and bushing's force and moment) against the quantity's largest, required {tol.FRF_REL:g}:", ""]
    lines += table(["excitation", "where", "f (Hz)", "largest difference", "in", "phase (deg)", "simulated (s)",
                    "verdict"], rows)
    lines += ["The modes check is in the modes table above (and in the modes section).", ""]
    return lines


# -- the section -------------------------------------------------------------------------

def subframe_section(run, number: str) -> list[str]:
    """The Markdown lines of the subframe section of a ``pms.report.validation.ModelRun``,
    headed ``### {number}``; none for a model without a [[body]]."""
    if not run.model.bodies:
        return []
    sr = subframe_run(run)
    removed = [m.name for m in run.model.mounts if m.name not in {x.name for x in sr.twin.mounts}]
    bodies = ", ".join(b.name for b in run.model.bodies)
    lines = [f"### {number} On a subframe and on rigid ground", "",
             f"The same powertrain on rigid ground is derived in code from this model "
             "(`pms_analytic.model.model.on_rigid_ground`): every mount and strut end on the subframe "
             f"({bodies}) re-attached to the ground at the same point in the same frame, the subframe and its "
             f"bushings ({', '.join(removed)}) removed. The data are illustrative (the model file says so): the "
             "comparison shows what the subframe changes, not what a given car does.", ""]
    lines += _statics_lines(sr)
    lines += _modes_lines(sr, run)
    lines += _transmitted_lines(sr, run.stem)
    lines += _mujoco_lines(run, sr)
    return lines


def figures(run) -> dict[str, bytes]:
    """The section's PNGs by file name (keys of FIGURE_TEXT, after the model's stem); none
    for a model without a [[body]]."""
    if not run.model.bodies:
        return {}
    sr = subframe_run(run)
    modes = sr.modes[0].frequencies_Hz
    out = {}
    for k, (key, unit) in enumerate((("subframe_force", "N/N"), ("subframe_moment", "N/(N m)"))):
        f = sr.frf[k].response.frequencies_Hz
        names = [f"subframe: {n}" for n in sr.paths[k].names] + [f"{TWIN}: {n}" for n in sr.twin_paths[k].names]
        ratios = np.abs(np.concatenate([sr.paths[k].force, sr.twin_paths[k].force], axis=1))
        out[f"{run.stem}_{key}.png"] = plots.transmissibility(
            f, ratios, names, modes, unit,
            f"Force into the body, {sr.frf[k].excitation.description}: on the subframe and on rigid ground "
            f"(paper kinematics, dead weight): {run.model.name}")
    return out


__all__ = ["FIGURE_TEXT", "Paths", "SubframeRun", "body_paths", "failures", "figures", "isolation_frequency",
           "subframe_run", "subframe_section"]
