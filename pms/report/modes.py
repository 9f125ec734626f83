"""The validation report's modes section and figures (``pms validate``), per model.

For the generic strut model with rotational set I (the model's default): the six modes at the
dead weight and at each load case in paper kinematics, exact kinematics and MuJoCo (its own
static answer and the central differences of its own forces, ``pms.checks.modes``), with the
static tangent stiffness (MuJoCo's forces carry no ``dynamic_factor``); the strut's mass
(the MJCF's default, 1e-3 of the powertrain mass, on both sides) against the massless
struts; and a ringdown of each mode at the dead weight in MuJoCo.

``modes_section(run)`` gives the Markdown lines, ``figures(run)`` the PNGs by file name
(``FIGURE_TEXT``: their captions, keyed as ``pms.report.validation`` keys its own).  Both compute the
modes once per run (``modes_run``, kept while the run lives).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pms_analytic.model import tolerances as tol
from pms_analytic.statics.analysis import STATIC
from pms_analytic.model.options import Options, RotationalSet, StrutModel
from pms_analytic.linear.modes import COORDINATES, Modes, operating_modes

from pms import plots
from pms.report.layout import layout_figure
from pms.report.markdown import f1, f3, sci, table
from pms.checks.modes import ModesCheck, check_solved, mujoco_system, ringdowns

CONFIG: tuple[StrutModel, RotationalSet] = ("generic", "all")  #: the configuration whose modes the report shows

FIGURE_TEXT = {
    "modes_ked": "the kinetic energy distribution of the six modes (exact kinematics) at the static point and at "
                 "each load case, % (columns: mode and frequency)",
    "modes_shift": "how the six frequencies (exact kinematics) move from the static point to each load case: the "
                   "tangent stiffness of the curves at each operating deflection (the stiffening of the curves) and "
                   "the geometric stiffness of the load",
    "layout": "the layout in PCS (what `pms layout` draws) in a top, a side, a front and an isometric view, in mm: "
              "the powertrain frame at the CG, a schematic box, every mount named with its local axes, the struts "
              "and their bodies, the torque roll axis (TRA) and the elastic one (eTRA) at the static point drawn "
              "through the CG, and a table of the mount points",
}


@dataclass(frozen=True)
class ModesRun:
    """The modes of one model for the report.

    Attributes:
        points: 'static', then every load case.
        paper, exact: the analytic modes per point (static tangent stiffness, struts massless).
        check: MuJoCo against exact, struts massless.
        strut_check: MuJoCo against exact with the MJCF's strut mass on both sides (None
            without a strut).
        ringdowns: MuJoCo's ringdowns at the dead weight, one per mode.
        missing: why there are no modes ('' when there are).
    """

    points: tuple[str, ...]
    paper: tuple[Modes, ...]
    exact: tuple[Modes, ...]
    check: ModesCheck | None
    strut_check: ModesCheck | None
    ringdowns: tuple
    missing: str = ""

    @property
    def checked(self) -> ModesCheck:
        """``check`` (there is one unless ``missing`` says why not); ValueError otherwise."""
        if self.check is None:
            raise ValueError(f"no modes cross-check: {self.missing}")
        return self.check


_RUNS: dict[int, tuple[object, ModesRun]] = {}


def modes_run(run) -> ModesRun:
    """The modes of a ``pms.report.validation.ModelRun`` (computed once per run object)."""
    key = id(run)
    if key in _RUNS and _RUNS[key][0] is run:
        return _RUNS[key][1]
    cc = run.checks[CONFIG]
    points = (STATIC, *(c.name for c in cc.cases))
    if run.model.powertrain.inertia is None:
        out = ModesRun(points, (), (), None, None, (), "the model gives no powertrain.inertia")
    else:
        paper = tuple(operating_modes(cc.paper, points, dynamic=False))
        mj = mujoco_system(run.model, cc.exact.options)
        check = check_solved(cc.exact, mj)
        strut_check = check_solved(cc.exact, mj, mj.strut_mass) if run.model.struts else None
        out = ModesRun(points, paper, tuple(p.exact for p in check.points), check, strut_check, ringdowns(mj))
    _RUNS[key] = (run, out)
    return out


def ringdown_agrees(ringdown) -> bool:
    """A ringdown's frequency is within tolerances.RINGDOWN_REL of the linear one."""
    return abs(ringdown.relative_error) <= tol.RINGDOWN_REL


def failures(run) -> list[str]:
    """What the modes section of a ``pms.report.validation.ModelRun`` reports as failing (a
    DISAGREE verdict), one phrase each; empty when everything it checks agrees."""
    mr = modes_run(run)
    if mr.missing or mr.check is None:  # no modes (``missing`` says why): nothing checked
        return []
    out = [f"{run.stem}: modes at {p.name}: MuJoCo and the analytic exact kinematics disagree"
           for p in mr.check.points if p.agree is False]
    if mr.strut_check is not None:
        out += [f"{run.stem}: modes at {p.name} with the strut mass: MuJoCo and the analytic exact kinematics disagree"
                for p in mr.strut_check.points if p.agree is False]
    out += [f"{run.stem}: ringdown of mode {k + 1}: its frequency is not the linear one within {tol.RINGDOWN_REL:g}"
            for k, r in enumerate(mr.ringdowns) if not ringdown_agrees(r)]
    return out


def _verdict(agree: bool | None) -> str:
    return "ill-posed (not required)" if agree is None else ("agree" if agree else "**DISAGREE**")


def _frequency_rows(mr: ModesRun) -> list[list[str]]:
    rows = []
    for p, e, c in zip(mr.paper, mr.exact, mr.checked.points):
        angle = f"{f3(p.tra.angle_deg)} / {f3(e.tra.angle_deg)}" if e.tra is not None and p.tra is not None else "-"
        rows.append([c.name, *(f"{f3(a)} / {f3(b)} / {f3(m)}" for a, b, m in
                               zip(p.frequencies_Hz, e.frequencies_Hz, c.mujoco_hz)),
                     sci(max(c.relative)), sci(c.ked_difference), angle,
                     "yes" if e.stable else "**NO**", _verdict(c.agree)])
    return rows


def _ked_tables(mr: ModesRun) -> list[str]:
    lines = []
    for p, e, c in zip(mr.paper, mr.exact, mr.checked.points):
        lines += [f"KED at {c.name} (%; paper / exact / MuJoCo; dominant coordinate per mode, exact: "
                  + ", ".join(f"{j + 1} {e.dominant[j]}" for j in range(6)) + "):", ""]
        lines += table(["", *(f"mode {j + 1}" for j in range(6))],
                        [[coord, *(f"{f1(p.ked_percent[i, j])} / {f1(e.ked_percent[i, j])} / "
                                   f"{f1(c.mujoco_ked[i, j])}" for j in range(6))]
                         for i, coord in enumerate(COORDINATES)])
    return lines


def _strut_lines(mr: ModesRun) -> list[str]:
    sc = mr.strut_check
    if sc is None:
        return []
    rows, worst = [], 0.0
    for massless, c in zip(mr.exact, sc.points):
        assert c.exact_struts is not None  # the struts have a mass in this check
        change = 100.0 * (np.array(c.exact.frequencies_Hz) / np.array(massless.frequencies_Hz) - 1.0)
        worst = max(worst, float(np.abs(change).max()))
        rows.append([c.name, " ".join(f"{v:.3f}" for v in change), f"{max(c.exact_struts.strut_share_percent):.2f}",
                     " ".join(f"{v:.1f}" for v in c.exact_struts.frequencies_Hz), sci(c.max_relative),
                     _verdict(c.agree)])
    assert sc.strut_mass_kg is not None
    return ["#### Strut mass", "",
            f"Each strut a rod of {sc.strut_mass_kg * 1e3:.1f} g (the MJCF's default, 1e-3 of the powertrain mass; "
            "radius an eighth of its length, the inertia MuJoCo uses) on both sides, the full eigenproblem "
            "solved: the powertrain's six modes (the six with the most kinetic energy in the powertrain) against the "
            f"massless struts, and the struts' own modes. The strut's mass changes the powertrain modes by at most "
            f"{worst:.2f} % here; MuJoCo with the same mass agrees with the analytic exact kinematics to the "
            "relative difference shown (powertrain and strut modes).", ""] + \
        table(["point", "change of modes 1-6 (%)", "largest strut share of a mode's kinetic energy (%)",
                "strut modes, exact (Hz)", "MuJoCo vs exact, largest relative", "verdict"], rows)


def _ringdown_lines(mr: ModesRun) -> list[str]:
    rows = []
    for k, r in enumerate(mr.ringdowns):
        ok = ringdown_agrees(r)
        rows.append([str(k + 1), f"{r.linear_hz:.4f}", f"{r.measured_hz:.4f}", sci(abs(r.relative_error)),
                     sci(r.shift), f"{r.dt:.1e}", str(r.steps), "agree" if ok else "**DISAGREE**"])
    steps = ", ".join(sorted({f"{r.dt:.1e}" for r in mr.ringdowns}))
    return ["#### Ringdown at the dead weight (MuJoCo)", "",
            f"Each mode of MuJoCo's own linearisation (struts with their mass) started at rest with an amplitude of "
            f"{mr.ringdowns[0].amplitude:g} m or rad on its largest component, no damping, and stepped by MuJoCo "
            f"(time step {steps} s, chosen so that semi-implicit Euler's own shift, (2/h) asin(w h / 2) against w, "
            f"stays below 1e-5 relative); the frequency from the zero crossings of the modal coordinate over "
            f"{mr.ringdowns[0].crossings - 1} half periods. Required: within {tol.RINGDOWN_REL:g} of the linear "
            "frequency.", ""] + \
        table(["mode", "linear (Hz)", "ringdown (Hz)", "relative difference", "Euler shift at that step",
                "time step (s)", "steps", "verdict"], rows)


def modes_section(run) -> list[str]:
    """The Markdown lines of the modes section of one ``pms.report.validation.ModelRun``."""
    mr = modes_run(run)
    if mr.missing:
        return [f"No modes: {mr.missing}.", ""]
    c = mr.checked
    crank = run.model.powertrain.crank_axis
    lines = [
        "Generic strut model, rotational set I. The six rigid-body modes at the dead weight (static) and at each "
        "load case, from the static tangent stiffness at that operating point (the curves' slopes at the operating "
        "deflections; no dynamic_factor, which MuJoCo's forces do not have) and the powertrain's mass matrix, "
        "struts massless (condensed statically): **paper** kinematics (no geometric stiffness at the dead weight), "
        "**exact** kinematics (with the geometric stiffness of the preload and the load), and **MuJoCo**: at its "
        "own static answer (Newton on its inverse-dynamics residual), the central differences (step 1e-6) of its "
        "own generalized forces with mj_fullM, the strut dofs condensed, its body-frame rotations turned into "
        f"PCS axes. Required: MuJoCo within {tol.MODES_REL:g} of exact, relative, every frequency. "
        f"Largest relative difference over the points here: {sci(c.max_relative)}. The largest difference of the "
        f"powertrain's mass matrix in PCS axes (MuJoCo's, from its body-frame inertia, against R I R^T): "
        f"{sci(max(p.mass_difference for p in c.points))} relative." + _measured_note(run.model), "",
        "Frequencies (Hz; paper / exact / MuJoCo):", ""]
    lines += table(["point", *(f"mode {j + 1}" for j in range(6)), "MuJoCo vs exact, largest relative",
                     "KED difference, MuJoCo vs exact (points)",
                     "TRA-eTRA angle (deg), paper / exact" if crank is not None else "TRA (no crank axis)",
                     "stable", "verdict"], _frequency_rows(mr))
    lines += _ked_tables(mr)
    lines += _strut_lines(mr)
    lines += _ringdown_lines(mr)
    return lines


def _measured_note(model) -> str:
    """A sentence for a model with measured curves: what the difference left is."""
    mounts = [*model.mounts, *(m for s in model.struts for m in (s.mount1, s.mount2))]
    if not any(cv.measured for m in mounts for cv in (*m.translational, *m.rotational)):
        return ""
    return (" On the measured curves (a curve through noisy points) what is left is the truncation of MuJoCo's "
            "central difference on the curves' pieces: it falls as the square of the step (the analytic side's "
            "tangent is the curves' own slope).")


def layout_png(model) -> bytes:
    """The report's layout figure of ``model`` (``pms.report.layout``, as ``pms layout`` draws
    it): the configuration of the modes (CONFIG), exact kinematics, at the dead weight."""
    options = Options(kinematics="exact", strut=CONFIG[0], rotational=CONFIG[1])
    return layout_figure(model, options, title=f"Layout: {model.name}").data


def _placeholder(text: str) -> bytes:
    return plots.frequency_shifts([STATIC], np.zeros((1, 6)), text)


def figures(run) -> dict[str, bytes]:
    """The modes figures of one ``pms.report.validation.ModelRun`` by file name (keys of FIGURE_TEXT)."""
    mr = modes_run(run)
    label = run.model.name
    out = {f"{run.stem}_layout.png": layout_png(run.model)}
    if mr.missing:
        out[f"{run.stem}_modes_ked.png"] = _placeholder(f"No modes: {mr.missing}: {label}")
        out[f"{run.stem}_modes_shift.png"] = _placeholder(f"No modes: {mr.missing}: {label}")
        return out
    ked = np.array([m.ked_percent for m in mr.exact])
    freq = np.array([m.frequencies_Hz for m in mr.exact])
    out[f"{run.stem}_modes_ked.png"] = plots.ked_heatmaps(list(mr.points), ked, freq,
                                                          f"Kinetic energy distribution, exact kinematics: {label}")
    out[f"{run.stem}_modes_shift.png"] = plots.frequency_shifts(
        list(mr.points), freq, f"Frequencies from the static point to each load case, exact kinematics: {label}")
    return out
