"""The modes cross-check: the analytic exact-kinematics modes against MuJoCo's own linearisation.

At each operating point (the dead weight, then each load case) MuJoCo solves its own static
equilibrium (``pms_mujoco.statics.newton_static``; at the dead weight that is the reference
pose), and ``pms_mujoco.modal`` linearises its forces there and solves K phi = w^2 M phi.

What is compared is the configuration of the printed table, as far as MuJoCo can have it:

- kinematics: MuJoCo is exact (it has no small-angle form), so the analytic side is the exact
  kinematics.  When the printed table is the paper kinematics, the check's own table gives
  the exact-kinematics frequencies it compared, and how far the printed paper ones are from
  them (a statement of the difference, not a test: the two kinematics are different models);
- dynamic factor: a slope scaling at the operating point, which MuJoCo applies as well: its
  laws become F(x_ref) + s (F(x) - F(x_ref)) about its own operating deflections
  (``pms_mujoco.forces.scaled_slopes``) before it linearises, so both sides carry the
  mounts' ``dynamic_factor`` (or neither, ``dynamic=False``);
- strut mass: massless struts (the default) are condensed on both sides (MuJoCo's strut dofs
  condensed, their mass ignored); a strut whose ``mass`` the model gives keeps it on both
  sides, and a [[body]] (a subframe) always keeps its own; with a strut mass both sides keep
  the struts' mass and inertia (``model.strut_inertia``) and the struts' own modes are
  compared too.

Required: every frequency to ``tolerances.MODES_REL`` relative.  An exact equilibrium that is
ill-posed (no rotational stiffness at a strut) is reported, not required to agree; nor is a
point whose MuJoCo or analytic solve did not converge (that one fails).

``ringdowns`` rings each of MuJoCo's modes at one operating point (``pms_mujoco.modal.ringdown``):
the free oscillation's frequency must be within ``tolerances.RINGDOWN_REL`` of the linear one.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Any
from collections.abc import Sequence

import numpy as np

from pms_analytic.model import tolerances as tol
from pms_analytic.statics.analysis import STATIC, SolvedSystem, analyse
from pms_analytic.model.model import Model
from pms_analytic.linear.modes import (
    Modes,
    StrutModes,
    has_dynamic_factor,
    operating_body_modes,
    operating_modes,
    operating_modes_with_struts,
)
from pms_analytic.model.options import Options
from pms_analytic.model.output import num, text_table


@dataclass(frozen=True)
class PointCheck:
    """The modes of one operating point, analytic exact against MuJoCo.

    Attributes:
        name: 'static' or the load case.
        exact: the analytic modes (exact kinematics, static tangent stiffness).
        exact_struts: the analytic struts' own modes (None when massless).
        mujoco_hz: MuJoCo's six powertrain frequencies, ascending, Hz.
        mujoco_strut_hz: MuJoCo's strut modes, Hz (empty when massless).
        mujoco_ked: (6, 6) MuJoCo's KED, % (rows x y z rx ry rz in PCS axes, columns modes).
        relative: per powertrain mode |f_MuJoCo / f_exact - 1|.
        strut_relative: the same for the strut modes (with the struts massless: for the modes
            of the bodies that keep a mass, a subframe or a strut the model gives a mass;
            empty when there is none).
        ked_difference: largest |KED_MuJoCo - KED_exact|, percentage points.
        mass_difference: largest |M_MuJoCo - M_exact| of the powertrain's block in PCS axes
            (MuJoCo's, turned from its body-frame rotations: T M T^T), relative to its largest
            entry.
        mujoco_residual: max |Q| of MuJoCo's forces at its pose, N and N m.
        mujoco_converged: MuJoCo's static solve converged.
        ill_posed: the exact equilibrium is not unique (no agreement required).
        agree: every frequency within MODES_REL (None when ill-posed).
        exact_other_hz: with the struts massless, the analytic modes that are not the
            powertrain's six (a subframe's, a strut's the model gives a mass), Hz; empty
            otherwise (the strut modes are then ``exact_struts``).
    """

    name: str
    exact: Modes
    exact_struts: StrutModes | None
    mujoco_hz: tuple[float, ...]
    mujoco_strut_hz: tuple[float, ...]
    mujoco_ked: np.ndarray
    relative: tuple[float, ...]
    strut_relative: tuple[float, ...]
    ked_difference: float
    mass_difference: float
    mujoco_residual: float
    mujoco_converged: bool
    ill_posed: bool
    agree: bool | None
    exact_other_hz: tuple[float, ...] = ()

    @property
    def max_relative(self) -> float:
        """The largest relative frequency difference of the point (powertrain and struts)."""
        return max(self.relative + self.strut_relative)


@dataclass(frozen=True)
class ModesCheck:
    """A model's modes cross-check.

    Attributes:
        model: model name.
        mujoco_version: the MuJoCo that ran.
        options: strut model and rotational set (kinematics: exact).
        strut_mass_kg: the struts' mass on both sides, kg, or None (massless: condensed).
        mujoco_strut_mass_kg: the MJCF's strut body mass, kg (ignored when massless).
        points: one PointCheck per operating point, the dead weight first.
        dynamic: both sides carry the mounts' dynamic factors (False: static tangents).
        printed_kinematics: the kinematics of the printed table ('exact': the check compared
            the printed numbers themselves; 'paper': see ``printed_hz``).
        printed_hz: per point the printed (paper-kinematics) frequencies, Hz, when they are
            not the ones checked; empty when the printed ones were checked.
    """

    model: str
    mujoco_version: str
    options: Options
    strut_mass_kg: float | None
    mujoco_strut_mass_kg: float
    points: tuple[PointCheck, ...]
    dynamic: bool = False
    printed_kinematics: str = "exact"
    printed_hz: tuple[tuple[float, ...], ...] = ()

    @property
    def printed_checked(self) -> bool:
        """The printed frequencies are the ones MuJoCo checked."""
        return not self.printed_hz

    def printed_difference(self) -> tuple[float, str, int]:
        """(largest |f_printed / f_exact - 1|, its point, its mode 1..6) when the printed
        frequencies are not the checked ones; (0, '', 0) when they are."""
        best = (0.0, "", 0)
        for p, printed in zip(self.points, self.printed_hz):
            for j, (a, b) in enumerate(zip(printed, p.exact.frequencies_Hz)):
                r = abs(a / b - 1.0) if b else math.inf
                if r > best[0]:
                    best = (r, p.name, j + 1)
        return best

    @property
    def all_agree(self) -> bool:
        """Every point that must agree does."""
        return all(p.agree is not False for p in self.points)

    @property
    def max_relative(self) -> float:
        """The largest relative frequency difference over the points that must agree (0 if none)."""
        return max((p.max_relative for p in self.points if p.agree is not None), default=0.0)


def mujoco_system(model: Model, options: Options, strut_mass: float | None = None):
    """The compiled MuJoCo model (``build_system``) under ``options``, with ``strut_mass`` kg
    struts (None: the MJCF's default); its generator's warnings are not repeated here."""
    from pms_mujoco.system import build_system

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return build_system(model, strut=options.strut, rotational=options.rotational, strut_mass=strut_mass)


def slope_factors(system: SolvedSystem, mj) -> np.ndarray:
    """(nc, 6) the mounts' dynamic factors in the order of MuJoCo's connections ``mj``
    (matched by name): translational u v w, rotational u v w."""
    by_name = {c.name: c.mount.dynamic_factor for c in system.assembly.conns}
    return np.array([by_name[c.name] for c in mj.connections], dtype=float).reshape(len(mj.connections), 6)


def mujoco_point(mj, name: str, factors: np.ndarray | None = None):
    """MuJoCo's static answer and linearisation at the operating point ``name`` ('static':
    the dead weight): (MjStatic, MjLinearization); with ``factors`` (nc, 6) its laws' slopes
    scaled by them about its operating deflections (``forces.scaled_slopes``) first."""
    from pms_mujoco.forces import scaled_slopes
    from pms_mujoco.modal import linearize_at
    from pms_mujoco.statics import newton_static

    load = None if name == STATIC else name
    static = newton_static(mj, load)
    qpos = mj.qpos_from_poses(static.poses)
    lin_system = mj if factors is None or np.all(factors == 1.0) else scaled_slopes(mj, qpos, factors)
    return static, linearize_at(lin_system, qpos, load)


def _ked(shapes: np.ndarray, M: np.ndarray) -> np.ndarray:
    """KED (%) of the powertrain's coordinates: rows x..rz, columns modes; shapes (n, 6)
    as columns over the n dofs of M (n, n), as a share of each mode's whole kinetic energy."""
    Mphi = M @ shapes
    return 100.0 * (shapes * Mphi)[:6] / np.einsum("ij,ij->j", shapes, Mphi)[None, :]


def massless_strut_bodies(model: Model, mj) -> tuple[int, ...]:
    """The strut bodies of the MuJoCo system ``mj`` (indices into its moving bodies) whose strut
    the model leaves massless: the ones a massless reading condenses (a strut given a ``mass``
    keeps it on both sides, as the analytic modes do)."""
    given = {s.name for s in model.struts if s.mass is not None}
    return tuple(b for b in mj.strut_bodies if mj.body_labels[b] not in given)


def check_point(exact: SolvedSystem, mj, name: str, exact_modes: Modes, exact_struts: StrutModes | None,
                ill_posed: bool, converged: bool, factors: np.ndarray | None = None) -> PointCheck:
    """Compare ``exact_modes`` (and ``exact_struts``) of ``exact`` at ``name`` with MuJoCo's
    (``mj``: the compiled system; struts massless when ``exact_struts`` is None; ``factors``:
    the dynamic factors MuJoCo scales its slopes by, as ``exact_modes`` were computed)."""
    from pms_mujoco.modal import modes_of

    static, lin = mujoco_point(mj, name, factors)
    massless = exact_struts is None
    mm = modes_of(lin, massless=massless, condensed=massless_strut_bodies(exact.model, mj))
    pt, rest = mm.powertrain_modes(), mm.strut_modes()
    f_mj = mm.frequencies_hz[pt]
    rel = np.abs(f_mj / np.array(exact_modes.frequencies_Hz) - 1.0)
    s_mj = mm.frequencies_hz[rest]
    other: tuple[float, ...] = ()
    if exact_struts is None and len(s_mj):  # a subframe, a strut with the model's mass: their modes too
        every = operating_body_modes(exact, [None if name == STATIC else name], dynamic=factors is not None)[0]
        other = tuple(f for i, f in enumerate(every.frequencies_Hz) if i not in every.powertrain_modes)
    if exact_struts is not None and len(s_mj):
        s_rel = np.abs(s_mj / np.array(exact_struts.frequencies_Hz) - 1.0)
    elif other and len(other) == len(s_mj):
        s_rel = np.abs(s_mj / np.array(other) - 1.0)
    else:
        s_rel = np.full(len(s_mj), np.inf) if len(s_mj) else np.zeros(0)  # MuJoCo has modes the analytic side has not
    ked = _ked(mm.shapes[:, pt], mm.mass)
    a = lin.dof_adr[0]
    T = lin.to_world()
    m_mj = (T @ lin.mass @ T.T)[a:a + 6, a:a + 6]
    m_an = exact.mass_matrix(name)[:6, :6]
    ok = bool(converged and static.converged and np.all(np.isfinite(rel)) and np.all(np.isfinite(s_rel))
              and max(rel.max(), s_rel.max(initial=0.0)) <= tol.MODES_REL)
    return PointCheck(name, exact_modes, exact_struts, tuple(f_mj.tolist()), tuple(s_mj.tolist()), ked,
                      tuple(rel.tolist()), tuple(s_rel.tolist()), float(np.abs(ked - exact_modes.ked_percent).max()),
                      float(np.abs(m_mj - m_an).max() / np.abs(m_an).max()), float(static.max_residual),
                      bool(static.converged), ill_posed, None if ill_posed else ok, other)


def check_solved(exact: SolvedSystem, mj, strut_mass: float | None = None, *, dynamic: bool = False,
                 printed: Sequence[Modes] | None = None, printed_struts: Sequence[StrutModes] | None = None,
                 printed_kinematics: str = "exact") -> ModesCheck:
    """The modes cross-check of a solved exact-kinematics system against the compiled MuJoCo
    model ``mj`` of the same model and options, at the dead weight and every solved case;
    ``strut_mass`` kg on both sides (None: massless, MuJoCo's strut dofs condensed);
    ``dynamic``: the mounts' dynamic factors on both sides.  ``printed`` (and
    ``printed_struts``): the modes the command printed, when they are ``exact``'s with the
    same ``dynamic`` and ``strut_mass`` (they are then the ones compared, not computed again);
    ``printed_kinematics`` 'paper' with ``printed`` the paper-kinematics modes: the exact
    ones are computed and compared, and the printed ones kept to say how far they are."""
    import mujoco

    points = [STATIC] + [c.name for c in exact.cases]
    if printed is not None and printed_kinematics == "exact" and (strut_mass is None or printed_struts is not None):
        ex = list(printed)
        struts = list(printed_struts) if strut_mass is not None and printed_struts is not None else [None] * len(points)
    elif strut_mass is None:
        ex, struts = operating_modes(exact, points, dynamic=dynamic), [None] * len(points)
    else:
        ex, struts = operating_modes_with_struts(exact, points, strut_mass, dynamic=dynamic)
    factors = slope_factors(exact, mj) if dynamic else None
    ill = {c.name: c.ill_posed for c in exact.cases}
    conv = {c.name: c.converged for c in exact.cases}
    static_ill = bool(exact.kinematics.ill_posed)
    out = tuple(check_point(exact, mj, p, e, s, ill.get(p, static_ill), conv.get(p, exact.static.converged), factors)
                for p, e, s in zip(points, ex, struts))
    shown = (tuple(tuple(m.frequencies_Hz) for m in printed)
             if printed is not None and printed_kinematics != "exact" else ())
    return ModesCheck(exact.model.name, mujoco.__version__, exact.options, strut_mass, float(mj.strut_mass), out,
                      bool(dynamic), printed_kinematics, shown)


def modes_crosscheck(model: Model, cases: Sequence[str] | None = None, *, options: Options | None = None,
                     strut_mass: float | None = None, dynamic: bool = False,
                     printed: Sequence[Modes] | None = None) -> ModesCheck:
    """The modes of ``model`` at the dead weight and at its load cases (all, or those named):
    analytic exact kinematics against MuJoCo, under ``options`` (strut model, rotational set;
    its kinematics are exact here), with ``strut_mass`` kg struts on both sides (None:
    massless; MuJoCo's struts then keep the MJCF's default mass, condensed) and the dynamic
    factors on both sides (``dynamic``).  ``printed``: the paper-kinematics modes the command
    printed (their difference from the checked exact ones is reported)."""
    given = (options or Options()).kinematics
    options = (options or Options()).with_(kinematics="exact", method="newton")
    exact = analyse(model, cases, options=options)
    return check_solved(exact, mujoco_system(model, options, strut_mass), strut_mass, dynamic=dynamic,
                        printed=printed, printed_kinematics=given if printed is not None else "exact")


def ringdowns(mj, name: str = STATIC) -> tuple:
    """``pms_mujoco.modal.ringdown`` of each of MuJoCo's six powertrain modes (struts with the
    MJCF's mass) at the operating point ``name``: a tuple of ``Ringdown``."""
    from pms_mujoco.modal import modes_of, ringdown

    _, lin = mujoco_point(mj, name)
    mm = modes_of(lin, massless=False)
    return tuple(ringdown(mj, lin, mm, int(j)) for j in mm.powertrain_modes())


def check_printed(system: SolvedSystem, strut_mass: float | None, dynamic: bool, points: list[Modes],
                struts: list[StrutModes] | None) -> ModesCheck:
    """The modes check against MuJoCo of the printed configuration (``pms modes --crosscheck``):
    the same dynamic factors and strut mass; exact kinematics (the printed modes ``points``
    themselves when they are exact, else the exact ones, with the printed paper ones kept to
    say how far)."""
    dynamic = dynamic and has_dynamic_factor(system)
    if system.options.kinematics == "exact":
        return check_solved(system, mujoco_system(system.model, system.options, strut_mass), strut_mass,
                            dynamic=dynamic, printed=points, printed_struts=struts)
    return modes_crosscheck(system.model, [c.name for c in system.cases], options=system.options,
                            strut_mass=strut_mass, dynamic=dynamic, printed=points)


def check_dict(check: ModesCheck) -> dict[str, Any]:
    """The JSON form of a ``ModesCheck``."""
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
                                  "exact_strut_modes_Hz": (list(p.exact_struts.frequencies_Hz) if p.exact_struts
                                                           else list(p.exact_other_hz)),
                                  "mujoco_strut_modes_Hz": list(p.mujoco_strut_hz),
                                  "strut_relative_difference": list(p.strut_relative),
                                  "ked_difference_points": p.ked_difference,
                                  "mujoco_residual": p.mujoco_residual,
                                  "mujoco_converged": p.mujoco_converged} for p in check.points]}


def _mass_said(check: ModesCheck) -> str:
    """The struts' mass in the check, in words."""
    if check.strut_mass_kg is None:
        return "struts massless unless the model gives them a mass (MuJoCo's other strut dofs condensed)"
    return f"struts {check.strut_mass_kg:g} kg on both sides"


def check_said(check: ModesCheck) -> str:
    """In words, what the MuJoCo check compared (the line above the main table)."""
    dyn = "with the mounts' dynamic_factor on both sides" if check.dynamic else "static tangent stiffness"
    mass = _mass_said(check)
    if check.printed_checked:
        return f"MuJoCo check (at the end): these frequencies themselves (exact kinematics, {dyn}, {mass})"
    r, name, mode = check.printed_difference()
    return (f"MuJoCo check (at the end): not these {check.printed_kinematics}-kinematics frequencies but the exact-"
            f"kinematics ones ({dyn}, {mass}), listed there: MuJoCo has no small-angle form; these differ from the "
            f"checked exact ones by up to {100 * r:.3g} % (mode {mode}, {name})")


def check_text(check: ModesCheck) -> list[str]:
    """The MuJoCo check as text lines: per operating point and mode, the exact and MuJoCo
    frequencies and their relative difference (and the printed paper-kinematics frequency
    beside them when that is not the one checked), then the verdict."""
    mass = _mass_said(check)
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
    lines += text_table(head, rows)
    for p in check.points:
        if p.exact_struts is not None and p.mujoco_strut_hz:
            lines.append(f"{p.name}: strut modes, exact {', '.join(num(f, 1) for f in p.exact_struts.frequencies_Hz)} "
                         f"Hz; MuJoCo {', '.join(num(f, 1) for f in p.mujoco_strut_hz)} Hz; largest relative "
                         f"difference {max(p.strut_relative):.1e}")
        elif p.exact_other_hz or p.mujoco_strut_hz:
            lines.append(f"{p.name}: the other bodies' modes (a subframe's, the struts' with the model's mass), exact "
                         f"{', '.join(num(f, 1) for f in p.exact_other_hz)} Hz; MuJoCo "
                         f"{', '.join(num(f, 1) for f in p.mujoco_strut_hz)} Hz; largest relative difference "
                         f"{max(p.strut_relative, default=0.0):.1e}")
    n = sum(1 for p in check.points if p.agree is not None)
    counted = f"{len(check.points)} operating point{'' if len(check.points) == 1 else 's'}, {n} compared: "
    if not n:
        verdict = "NOTHING WAS CHECKED (ill-posed: the exact equilibrium is not unique)"
    else:
        verdict = (("all agree" if check.all_agree else "SOME DISAGREE")
                   + f" (largest relative difference {check.max_relative:.1e})")
    lines += ["", counted + verdict]
    if not check.printed_checked:
        r, name, mode = check.printed_difference()
        lines.append(f"The printed {check.printed_kinematics}-kinematics frequencies are not checked by MuJoCo; they "
                     f"differ from the checked exact ones by up to {100 * r:.3g} % (mode {mode}, {name}): the "
                     "difference of the two kinematics, not an error (pms modes --kinematics exact prints the "
                     "checked ones)")
    lines.append("")
    return lines
